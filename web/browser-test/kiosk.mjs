// The page in a real browser (Debian's headless Chromium, WebGL2 through SwiftShader):
// starts `dancecraft serve` on a free port with a song looped as its audio, opens the page,
// and checks that the avatar loads, frames arrive, the dancer starts dancing and the
// avatar's bones move. Saves a screenshot.
// Usage: node browser-test/kiosk.mjs DANCECRAFT_BINARY SONG SCREENSHOT.png [--library FILE]
import { spawn } from 'node:child_process';
import { existsSync } from 'node:fs';
import { chromium } from 'playwright-core';

const [binary, song, screenshot, ...rest] = process.argv.slice(2);
if (!binary || !song || !screenshot) {
  console.error('usage: kiosk.mjs DANCECRAFT_BINARY SONG SCREENSHOT.png [--library FILE]');
  process.exit(2);
}
const browserPath = ['/usr/bin/chromium', '/usr/bin/chromium-browser'].find(existsSync);
if (!browserPath) { console.error('kiosk: no chromium (scripts/setup.sh installs it)'); process.exit(1); }

const fail = (why) => { console.error(`kiosk: FAIL: ${why}`); cleanup(); process.exit(1); };
const server = spawn(binary, ['serve', '--port', '0', '--audio', song, '--seconds', '120', ...rest], { stdio: ['ignore', 'inherit', 'pipe'] });
let browser = null;
function cleanup() { server.kill('SIGTERM'); browser?.close().catch(() => {}); }
setTimeout(() => fail('timed out after 100 s'), 100_000).unref();

const port = await new Promise((ok) => {
  let text = '';
  server.stderr.on('data', (d) => {
    process.stderr.write(d);
    text += d;
    const m = text.match(/http:\/\/[^:]+:(\d+)\//);
    if (m) ok(Number(m[1]));
  });
  server.on('exit', (code) => fail(`server exited with ${code}`));
});

browser = await chromium.launch({ executablePath: browserPath, args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'] });
const page = await browser.newPage({ viewport: { width: 720, height: 1080 } });
const errors = [];
page.on('pageerror', (e) => errors.push(e.message));
page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
await page.goto(`http://127.0.0.1:${port}/`);
await page.waitForFunction(() => window.dancecraft?.avatar && window.dancecraft.received > 30, null, { timeout: 60_000 })
  .catch(() => fail(`no avatar or frames: ${errors.join(' | ')}`));
const avatar = await page.evaluate(() => window.dancecraft.avatar);
await page.waitForFunction(() => document.body.dataset.activity === 'dance', null, { timeout: 30_000 })
  .catch(() => fail('the dancer never danced to the song'));
// Bones move while music plays: the upper arms' rotations over one second.
const arm = await page.evaluate(() => window.dancecraft.bone('upperarm_l') ? 'upperarm_l' : null);
const samples = [];
for (let i = 0; i < 10; ++i) {
  samples.push(await page.evaluate((b) => window.dancecraft.bone(b), arm));
  await page.waitForTimeout(100);
}
const moved = Math.max(...samples.map((q) => Math.hypot(...q.map((x, k) => x - samples[0][k]))));
if (!(moved > 0.02)) fail(`the arm did not move (${moved})`);
await page.waitForTimeout(500);
await page.screenshot({ path: screenshot });
// Not blank: the avatar's pixels differ from the background.
const distinct = await page.evaluate(() => {
  const c = document.getElementById('stage');
  const g = document.createElement('canvas');
  g.width = 64; g.height = 96;
  const x = g.getContext('2d');
  x.drawImage(c, 0, 0, 64, 96);
  const d = x.getImageData(0, 0, 64, 96).data;
  const seen = new Set();
  for (let i = 0; i < d.length; i += 4) seen.add((d[i] >> 4) << 8 | (d[i + 1] >> 4) << 4 | (d[i + 2] >> 4));
  return seen.size;
});
if (distinct < 20) fail(`the screenshot looks blank (${distinct} colours)`);
console.log(`kiosk: ok — avatar ${avatar}, dancing, arm moved ${moved.toFixed(3)}, ${distinct} colours, ${errors.length} page errors -> ${screenshot}`);
if (errors.length) console.log(errors.join('\n'));
cleanup();
process.exit(0);
