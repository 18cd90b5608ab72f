// web.avatars: every avatar of the server's list (all eighteen shared ones) loads in the page
// and dances as the canonical skeleton does. The page records 10 s of a dance; each avatar then
// replays those frames through its rig (web/src/limb-check.js): at rest its limbs must point
// where the canonical T-pose's do (no limb on the wrong side, mapped to the wrong bone or turned
// inside out), and over the frames they must follow the canonical limbs' directions and move.
// A contact sheet of all of them on one frame is written as a PNG. Also reported: the client's
// frame time with each avatar (p50, p99 of the page's work per frame) and the download sizes.
// Usage: node browser-test/avatars.mjs DANCECRAFT SONG SHEET.png [--library FILE] [--frames 300] [--only NAME,...] [--json]
import { writeFileSync } from 'node:fs';
import { PNG } from 'pngjs';
import { Harness } from './harness.mjs';

const args = process.argv.slice(2);
const [binary, song, sheetPath] = args;
const opt = (name, dflt) => { const i = args.indexOf(`--${name}`); return i >= 0 ? args[i + 1] : dflt; };
if (!binary || !song || !sheetPath) {
  console.error('usage: avatars.mjs DANCECRAFT SONG SHEET.png [--library FILE] [--frames 300] [--json]');
  process.exit(2);
}
const count = Number(opt('frames', 300));
const library = opt('library', null);
const json = args.includes('--json');
// Limits: at rest a mapped limb may differ from the T-pose by its own build (a hunched orc, a
// chibi's short arms), not by a wrong side or bone (90-180 degrees); dancing, the mean
// direction error stays small; and every avatar's limbs move.
const LIMITS = { rest_max_deg: 35, motion_mean_deg: 15, turn_per_frame_deg: 0.5, segments: 7 };

const h = new Harness('avatars');
setTimeout(() => h.fail('timed out'), 600_000).unref();
const { page } = await h.dancing(binary, song, library, count);
const only = opt('only', '').split(',').filter(Boolean);
const avatars = (await page.evaluate(() => fetch('/api/avatars').then((r) => r.json()))).filter((a) => !only.length || only.includes(a.name));
if (avatars.length === 0) h.fail('the server lists no avatars');

// The sheet: one cell per avatar, each drawn on the same frame.
const cell = { width: 200, height: 340 };
const timed = { width: 540, height: 960 };  // a 9:16 kiosk at half size: SwiftShader draws on the CPU
// The page's own download (HTML, script, style, worklet) as the browser fetched it.
const pageKib = await page.evaluate(() => [...performance.getEntriesByType('navigation'), ...performance.getEntriesByType('resource')]
  .filter((e) => new URL(e.name).origin === location.origin && !new URL(e.name).pathname.startsWith('/api/') && !/\.(glb|vrm)$/i.test(e.name))
  .reduce((n, e) => n + e.encodedBodySize, 0) / 1024);
await page.setViewportSize(cell);
// The avatar alone in each cell (controls and HUD hidden).
await page.addStyleTag({ content: 'body > *:not(#stage) { visibility: hidden !important; }' });
const cells = [];
const rows = [];
for (const a of avatars) {
  if (!(await Harness.choose(page, a))) { rows.push({ avatar: a.name, error: (await page.textContent('#message')).slice(0, 160) }); continue; }
  // The client's frame time with this avatar, at a kiosk-like size, and the avatar's download.
  await page.setViewportSize(timed);
  await page.evaluate(() => window.dancecraft.resetFrameTimes());
  await page.waitForTimeout(3000);
  const time = await page.evaluate(() => window.dancecraft.frameTimes());
  const bytes = await page.evaluate((url) => performance.getEntriesByType('resource')
    .filter((e) => e.name === new URL(url, location.href).href).reduce((n, e) => Math.max(n, e.encodedBodySize), 0), a.url);
  await page.setViewportSize(cell);
  const m = await page.evaluate(() => window.dancecraft.checkLimbs(window.benchFrames));
  rows.push({ avatar: a.name, frame_ms_p50: time.p50, frame_ms_p99: time.p99, timed_frames: time.frames, avatar_kib: bytes / 1024, ...m });
  await page.evaluate(() => window.dancecraft.hold(window.benchFrames[Math.floor(window.benchFrames.length / 2)]));
  await page.waitForTimeout(1200);
  cells.push(PNG.sync.read(await page.screenshot()));
  await page.evaluate(() => window.dancecraft.hold(null));
}
const errors = h.errors.slice();
h.close();

const columns = 6;
const sheet = new PNG({ width: columns * cell.width, height: Math.ceil(cells.length / columns) * cell.height });
cells.forEach((c, i) => PNG.bitblt(c, sheet, 0, 0, Math.min(c.width, cell.width), Math.min(c.height, cell.height),
  (i % columns) * cell.width, Math.floor(i / columns) * cell.height));
writeFileSync(sheetPath, PNG.sync.write(sheet));

if (json) console.log(JSON.stringify({ page_kib: pageKib, avatars: rows }, null, 2));
else {
  const f = (x, d = 1) => x.toFixed(d).padStart(7);
  console.log(`${'avatar'.padEnd(34)} segments  rest max / mean deg  dancing mean / p95 deg  turn deg/frame  frame ms p50 / p99   KiB  missing`);
  for (const r of rows) {
    if (r.error) { console.log(`${r.avatar.padEnd(34)} ${r.error}`); continue; }
    console.log(`${r.avatar.padEnd(34)} ${String(r.segments.length).padStart(8)} ${f(r.rest_max_deg)} / ${f(r.rest_mean_deg)}      ` +
      `${f(r.motion_mean_deg)} / ${f(r.motion_p95_deg)}   ${f(r.turn_per_frame_deg, 2)}      ${f(r.frame_ms_p50)} / ${f(r.frame_ms_p99)} ${f(r.avatar_kib, 0)}  ${r.missing.join(', ')}`);
  }
  console.log(`the page itself: ${pageKib.toFixed(0)} KiB (HTML, script, style, worklet); frame times at ${timed.width}x${timed.height} in headless Chromium (SwiftShader)`);
}
const bad = rows.filter((r) => r.error || r.segments.length < LIMITS.segments || r.rest_max_deg > LIMITS.rest_max_deg ||
  r.motion_mean_deg > LIMITS.motion_mean_deg || r.turn_per_frame_deg < LIMITS.turn_per_frame_deg);
if (bad.length || errors.length) {
  console.error(`avatars: FAIL — ${bad.map((r) => r.avatar).join(', ')}${errors.length ? `; page errors: ${errors.join(' | ')}` : ''}`);
  process.exit(1);
}
console.error(`avatars: ok — ${rows.length} avatars load and dance; worst rest ${Math.max(...rows.map((r) => r.rest_max_deg)).toFixed(1)} deg, ` +
  `worst dancing mean ${Math.max(...rows.map((r) => r.motion_mean_deg)).toFixed(1)} deg; sheet ${sheetPath}`);
process.exit(0);
