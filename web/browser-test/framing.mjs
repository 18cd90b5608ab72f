// web.framing: the whole dancer stays in the picture on a 9:16 kiosk (1080x1920), a 16:9
// screen (1920x1080) and a phone (390x844), for avatars from the bunny to the orc, while the
// server dances the tango. For each screen and avatar the page counts the frames it drew and
// those in which any joint's sphere (web/src/framing.js: the head's reaching the top of the
// skull, the hands with their fingers) left the picture, and those in which the dancer's chest
// faced the camera within 60 degrees (facing.js turns the camera to it); the test wants none
// outside. One screenshot a screen (at full size) is written to OUT_DIR (framing-kiosk.png,
// framing-landscape.png, framing-phone.png). On the phone the controls must be folded behind one
// button that opens them.
// Usage: node browser-test/framing.mjs DANCECRAFT SONG OUT_DIR [--library FILE] [--seconds 6]
//        [--avatars NAME,...] [--no-baseline] [--json]
// The framing before issue 27 (?framing=fixed) is measured after it on the same dance, side by
// side; only the shipped one must keep the dancer in.
import { Harness } from './harness.mjs';

const args = process.argv.slice(2);
const [binary, song, outDir] = args;
const opt = (name, dflt) => { const i = args.indexOf(`--${name}`); return i >= 0 ? args[i + 1] : dflt; };
if (!binary || !song || !outDir) {
  console.error('usage: framing.mjs DANCECRAFT SONG OUT_DIR [--library FILE] [--seconds 6] [--avatars NAME,...] [--json]');
  process.exit(2);
}
const library = opt('library', null);
const seconds = Number(opt('seconds', 6));
const json = args.includes('--json');
const names = opt('avatars', 'm2m-quaternius-female.glb,m2m-bunny.glb,quaternius-orc.glb,m2m-sophia.glb,orangejuice-male-base.glb,godette.vrm').split(',');
// The framing depends on the picture's aspect alone, so each screen is measured at that aspect
// on fewer pixels (SwiftShader draws 1080x1920 at a frame or two a second on two cores); the
// screenshots are taken at full size.
const screens = [['kiosk', 1080, 1920, 4], ['landscape', 1920, 1080, 4], ['phone', 390, 844, 1]];

const h = new Harness('framing');
setTimeout(() => h.fail('timed out'), 540_000).unref();
const { page, port } = await h.dancing(binary, song, library);
const list = await page.evaluate(() => fetch('/api/avatars').then((r) => r.json()));
const avatars = names.map((n) => list.find((a) => a.name === n)).filter(Boolean);
if (avatars.length === 0) h.fail('none of the avatars is on the server');

// Each screen and avatar: the shipped framing, then (--baseline, on by default) the one before
// issue 27 (?framing=fixed: 1.2 times the rest height), on the same dance.
async function measure(rows, framing) {
  for (const [screen, width, height, shrink] of screens) {
    await page.setViewportSize({ width: Math.round(width / shrink), height: Math.round(height / shrink) });
    for (const a of avatars) {
      if (!(await Harness.choose(page, a))) { rows.push({ framing, screen, avatar: a.name, error: (await page.textContent('#message')).slice(0, 160) }); continue; }
      await page.evaluate(() => window.dancecraft.resetView());
      await page.waitForTimeout(seconds * 1000);
      rows.push({ framing, screen, avatar: a.name, ...(await page.evaluate(() => window.dancecraft.view())) });
    }
  }
}
const rows = [], baseline = [];
await measure(rows, 'shipped');
// The first avatar on each screen at full size.
await Harness.choose(page, avatars[0]);
for (const [screen, width, height] of screens) {
  await page.setViewportSize({ width, height });
  await page.waitForTimeout(2500);
  await page.screenshot({ path: `${outDir}/framing-${screen}.png` });
}
// On the phone the controls fold behind one button, which opens them.
if (await page.isVisible('#avatar-list')) h.fail('on a phone the controls cover the dancer');
await page.click('#controls-toggle');
if (!(await page.isVisible('#avatar-list'))) h.fail('the controls button does not open the controls');
await page.click('#controls-toggle');
if (!args.includes('--no-baseline')) {
  await page.goto(`http://127.0.0.1:${port}/?framing=fixed`);
  await page.waitForFunction(() => window.dancecraft?.avatar && document.body.dataset.activity === 'dance', null, { timeout: 60_000 })
    .catch(() => h.fail('the baseline page never danced'));
  await measure(baseline, 'before');
}
const errors = h.errors.slice();
h.close();

if (json) console.log(JSON.stringify({ shipped: rows, before: baseline }, null, 2));
else {
  const cell = (r) => (!r ? '' : r.error ? r.error.slice(0, 40) : `${String(r.outside).padStart(5)} of ${String(r.frames).padEnd(5)} ${r.worst.toFixed(3)}`);
  console.log(`${'screen'.padEnd(10)} ${'avatar'.padEnd(30)} shipped: outside, reach   before: outside, reach`);
  rows.forEach((r, i) => console.log(`${r.screen.padEnd(10)} ${r.avatar.padEnd(30)} ${cell(r).padEnd(24)} ${cell(baseline[i])}`));
  const sum = (list, k) => list.reduce((s, r) => s + (r[k] ?? 0), 0);
  const share = (list) => `${sum(list, 'outside')} of ${sum(list, 'frames')} frames (${(100 * sum(list, 'outside') / Math.max(1, sum(list, 'frames'))).toFixed(1)} %)`;
  const faced = (list) => `${(100 * sum(list, 'facing') / Math.max(1, sum(list, 'frames'))).toFixed(1)} %`;
  console.log(`all: shipped ${share(rows)} outside the picture${baseline.length ? `; before ${share(baseline)}` : ''}`);
  console.log(`chest facing the camera within 60 degrees: shipped ${faced(rows)} of frames${baseline.length ? `; before ${faced(baseline)}` : ''}`);
}
const bad = rows.filter((r) => r.error || r.frames < 10 || r.outside > 0);
if (bad.length || errors.length) {
  console.error(`framing: FAIL — ${bad.map((r) => `${r.screen}/${r.avatar}`).join(', ')}${errors.length ? `; page errors: ${errors.join(' | ')}` : ''}`);
  process.exit(1);
}
const frames = rows.reduce((s, r) => s + r.frames, 0);
console.error(`framing: ok — ${rows.length} screen and avatar pairs, ${frames} frames, none with the dancer outside the picture; ` +
  `farthest reach ${Math.max(...rows.map((r) => r.worst)).toFixed(3)} of the half picture`);
process.exit(0);
