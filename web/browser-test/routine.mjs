// An authored routine end to end: `dancecraft serve --routines DIR` streams the tango from its
// 26 s mark, the server's song locator finds the song, and while the routine's range (30-48 s
// of the song, routines/tango-de-manzana.json) plays, the page's HUD names the routine, the
// server's status does too, and the avatar dances it. Once the range has passed the HUD drops
// the routine again. The screenshot shows the avatar during the routine.
// Usage: node browser-test/routine.mjs DANCECRAFT_BINARY SONG_FROM_26S ROUTINES_DIR SCREENSHOT.png [--library FILE]
import { Harness } from './harness.mjs';

const [binary, song, routines, screenshot, ...rest] = process.argv.slice(2);
if (!binary || !song || !routines || !screenshot) {
  console.error('usage: routine.mjs DANCECRAFT_BINARY SONG_FROM_26S ROUTINES_DIR SCREENSHOT.png [--library FILE]');
  process.exit(2);
}
const name = 'tango-de-manzana';
const h = new Harness('routine');
setTimeout(() => h.fail('timed out after 150 s'), 150_000).unref();
const started = Date.now();
const seconds = () => ((Date.now() - started) / 1000).toFixed(1);
const port = await h.serve(binary, ['--audio', song, '--routines', routines, ...rest]);
const page = await h.page(port);
const hudLine = () => page.evaluate(() => document.getElementById('hud-clip').textContent);
// The song from 26 s: located after about 4 s, entered at about 5.3 s (song 31.3 s), left at
// 22 s (song 48 s); the file loops, so the routine comes again 30 s later. The page itself
// takes seconds to load under SwiftShader, so the waits are generous; what matters is the
// order and what the page shows.
const waitForRoutine = () => page.waitForFunction((n) => document.getElementById('hud-clip').textContent === `routine · ${n}`,
  name, { timeout: 45_000 }).catch(async () => h.fail(`the HUD never named the routine (it says "${await hudLine()}")`));
// During the routine the framing is sampled every 100 ms until the HUD drops it: the tango
// travels, and the camera must keep the dancer in view. A page that came up late and saw only
// the end of a pass waits for the next one.
const framing = [];
let entered = null, moved = NaN, colours = 0, passes = 0;
while (framing.length < 50 && passes < 2) {
  await waitForRoutine();
  ++passes;
  if (entered === null) {
    entered = seconds();
    const status = await page.evaluate(async () => (await fetch('/api/status')).json());
    if (status.routine !== name) h.fail(`/api/status names "${status.routine}" during the routine`);
    moved = await Harness.motion(page);
    await page.screenshot({ path: screenshot });
    colours = await Harness.colours(page);
  }
  for (let t = 0; t < 40_000; t += 100) {
    const [line, f] = await page.evaluate(() => [document.getElementById('hud-clip').textContent, window.dancecraft.framing()]);
    if (!line.startsWith('routine')) break;
    if (f) framing.push(f);
    await page.waitForTimeout(100);
  }
}
if (!(moved > 0.03)) h.fail(`the body did not move during the routine (${moved} rad/s per bone)`);
if (colours < 20) h.fail(`the screenshot looks blank (${colours} colours)`);
if (framing.length < 50) h.fail(`only ${framing.length} framing samples during the routine`);
if ((await hudLine()).startsWith('routine')) h.fail('the routine never ended in the HUD');
const left = seconds();
const after = await page.evaluate(async () => (await fetch('/api/status')).json());
if (after.routine) h.fail(`/api/status still names "${after.routine}" after the range`);
// Off: the hips near or past the picture's edge, or no sound position at all.
const inside = (f) => Math.abs(f.x) <= 0.8 && Math.abs(f.y) <= 0.9 && Number.isFinite(f.offset);
const off = framing.filter((f) => !inside(f)).length / framing.length;
const worst = Math.max(...framing.map((f) => f.offset));
if (off > 0.02) h.fail(`the hips were near or past the picture's edge in ${(100 * off).toFixed(1)} % of the routine (camera ${worst.toFixed(2)} m behind at worst)`);
console.log(`routine: ok — "${name}" in the HUD from ${entered} s to ${left} s after the server started ` +
            `(the range is 18 s of song), body motion ${moved.toFixed(3)} rad/s per bone, hips off-centre in ${(100 * off).toFixed(1)} % ` +
            `of ${framing.length} samples (camera up to ${worst.toFixed(2)} m behind), then "${await hudLine()}", ` +
            `${colours} colours, ${h.errors.length} page errors -> ${screenshot}`);
if (h.errors.length) console.log(h.errors.join('\n'));
h.close();
process.exit(0);
