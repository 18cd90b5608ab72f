// Avatar choice by QR code in a real browser: Chromium's fake camera shows a QR code (made
// here with the qrcode package, written as a Y4M video) holding the URL of one of the
// server's avatars; the page must switch to it. Then a USB scanner (keys typed 5 ms apart,
// then Enter) names another avatar, and a junk code is refused with a message while the
// avatar stays.
// Usage: node browser-test/qr.mjs DANCECRAFT_BINARY SCREENSHOT.png [--library FILE]
import { mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import QRCode from 'qrcode';
import { Harness } from './harness.mjs';

const [binary, screenshot, ...rest] = process.argv.slice(2);
if (!binary || !screenshot) {
  console.error('usage: qr.mjs DANCECRAFT_BINARY SCREENSHOT.png [--library FILE]');
  process.exit(2);
}

// One 640x480 frame (Chromium loops it): a black-on-white code, centred, full-range YUV 4:2:0.
function qrVideo(text, file) {
  const qr = QRCode.create(text, { errorCorrectionLevel: 'M' });
  const n = qr.modules.size, w = 640, h = 480, scale = Math.floor(400 / (n + 8));
  const x0 = Math.floor((w - n * scale) / 2), y0 = Math.floor((h - n * scale) / 2);
  const y = Buffer.alloc(w * h, 255);
  for (let r = 0; r < n; ++r)
    for (let c = 0; c < n; ++c)
      if (qr.modules.get(r, c))
        for (let dy = 0; dy < scale; ++dy) y.fill(0, (y0 + r * scale + dy) * w + x0 + c * scale, (y0 + r * scale + dy) * w + x0 + (c + 1) * scale);
  const chroma = Buffer.alloc((w / 2) * (h / 2) * 2, 128);
  writeFileSync(file, Buffer.concat([Buffer.from(`YUV4MPEG2 W${w} H${h} F10:1 Ip A1:1 C420jpeg\nFRAME\n`), y, chroma]));
}

const h = new Harness('qr');
setTimeout(() => h.fail('timed out after 120 s'), 120_000).unref();
const port = await h.serve(binary, ['--audio', 'browser', ...rest]);
const base = `http://127.0.0.1:${port}`;
const avatars = await (await fetch(`${base}/api/avatars`)).json();
if (avatars.length < 3) h.fail(`need three avatars, the server offers ${avatars.length}`);
// Two people's avatars (a VRM by camera, a GLB by scanner), else any two others.
const pick = (name, skip) => avatars.find((a) => a.name === name) ?? avatars.find((a) => !skip.includes(a.name));
const camA = pick('godette.vrm', ['m2m-quaternius-female.glb']);
const scanA = pick('valid-black-m1-casual.glb', ['m2m-quaternius-female.glb', camA.name]);
const [byCamera, byScanner] = [camA, scanA].map((a) => `${base}${a.url}`);
const video = join(mkdtempSync(join(tmpdir(), 'dancecraft-qr-')), 'qr.y4m');
qrVideo(byCamera, video);
const page = await h.page(port, ['--use-fake-ui-for-media-stream', '--use-fake-device-for-media-stream',
  `--use-file-for-fake-video-capture=${video}`]);
const first = await page.evaluate(() => document.body.dataset.avatar);
if (first === byCamera) h.fail('the page started on the avatar the code names: pick another');
await page.click('#qr');
const t0 = Date.now();
await page.waitForFunction((u) => document.body.dataset.avatar === u, byCamera, { timeout: 30_000 })
  .catch(async () => h.fail(`the camera's QR code did not switch the avatar (message: ${await page.textContent('#message')})`));
const cameraDelay = (Date.now() - t0) / 1000;
// The avatar list follows the choice.
const listed = () => page.evaluate(() => new URL(document.getElementById('avatar-list').value, location.href).href);
if ((await listed()) !== byCamera) h.fail(`the avatar list shows ${await listed()}, not the scanned ${byCamera}`);
await page.waitForFunction(() => window.dancecraft.avatar && window.dancecraft.received > 0, null, { timeout: 30_000 });
await page.waitForTimeout(500);
await page.screenshot({ path: screenshot });
const colours = await Harness.colours(page);
if (colours < 20) h.fail(`the screenshot looks blank (${colours} colours)`);
// The USB scanner: a burst of keys, then Enter, with no input field focused.
await page.evaluate(() => document.activeElement?.blur());
await page.keyboard.type(byScanner, { delay: 5 });
await page.keyboard.press('Enter');
await page.waitForFunction((u) => document.body.dataset.avatar === u, byScanner, { timeout: 30_000 })
  .catch(async () => h.fail(`the scanner's code did not switch the avatar (message: ${await page.textContent('#message')})`));
if ((await listed()) !== byScanner) h.fail(`the avatar list shows ${await listed()}, not the scanned ${byScanner}`);
// Junk from the scanner: a message naming it; the avatar stays.
await page.keyboard.type('WIFI:S:guest;T:WPA;P:letmein;;', { delay: 5 });
await page.keyboard.press('Enter');
await page.waitForFunction(() => /not an .*avatar URL/.test(document.getElementById('message').textContent), null, { timeout: 5_000 })
  .catch(async () => h.fail(`junk was not refused (message: ${await page.textContent('#message')})`));
const after = await page.evaluate(() => document.body.dataset.avatar);
if (after !== byScanner) h.fail(`junk changed the avatar to ${after}`);
// A person typing the same URL slowly in the page is not a scan.
await page.keyboard.type(byCamera, { delay: 120 });
await page.keyboard.press('Enter');
await page.waitForTimeout(1500);
if ((await page.evaluate(() => document.body.dataset.avatar)) !== byScanner) h.fail('slow typing was taken for a scan');
console.log(`qr: ok — camera code switched to ${byCamera.split('/').pop()} in ${cameraDelay.toFixed(1)} s, scanner to ` +
            `${byScanner.split('/').pop()}, junk refused, slow typing ignored; ${colours} colours, ${h.errors.length} page errors -> ${screenshot}`);
h.close();
process.exit(0);
