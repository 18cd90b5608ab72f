// The page in a real browser against `dancecraft serve` dancing to a song looped on the
// server: the avatar loads, frames arrive, the dancer dances, the avatar's bones move, and
// the screenshot is not blank.
// Usage: node browser-test/kiosk.mjs DANCECRAFT_BINARY SONG SCREENSHOT.png [--library FILE]
import { Harness } from './harness.mjs';

const [binary, song, screenshot, ...rest] = process.argv.slice(2);
if (!binary || !song || !screenshot) {
  console.error('usage: kiosk.mjs DANCECRAFT_BINARY SONG SCREENSHOT.png [--library FILE]');
  process.exit(2);
}
const h = new Harness('kiosk');
setTimeout(() => h.fail('timed out after 100 s'), 100_000).unref();
const port = await h.serve(binary, ['--audio', song, ...rest]);
const page = await h.page(port);
const avatar = await page.evaluate(() => window.dancecraft.avatar);
await page.waitForFunction(() => document.body.dataset.activity === 'dance', null, { timeout: 30_000 })
  .catch(() => h.fail('the dancer never danced to the song'));
const moved = await Harness.motion(page, 'upperarm_l');
if (!(moved > 0.02)) h.fail(`the arm did not move (${moved})`);
await page.waitForTimeout(500);
await page.screenshot({ path: screenshot });
const colours = await Harness.colours(page);
if (colours < 20) h.fail(`the screenshot looks blank (${colours} colours)`);
console.log(`kiosk: ok — avatar ${avatar}, dancing, arm moved ${moved.toFixed(3)}, ${colours} colours, ` +
            `${h.errors.length} page errors -> ${screenshot}`);
if (h.errors.length) console.log(h.errors.join('\n'));
h.close();
process.exit(0);
