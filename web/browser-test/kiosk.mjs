// The page in a real browser against `dancecraft serve` dancing to a song looped on the
// server: the avatar loads, frames arrive, the dancer dances, the avatar's bones move, and
// the screenshot is not blank.
// Usage: node browser-test/kiosk.mjs DANCECRAFT_BINARY SONG SCREENSHOT.png [--library FILE]
import { readFileSync } from 'node:fs';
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
const moved = await Harness.motion(page);
if (!(moved > 0.03)) h.fail(`the body did not move (${moved} rad/s per bone)`);
// Export: the download is a BVH of the canonical skeleton with the frames danced so far
// (the C++ test re-imports the same endpoint through the BVH parser).
const [download] = await Promise.all([page.waitForEvent('download'), page.click('#export')]);
const bvh = readFileSync(await download.path(), 'utf8');
const framesLine = bvh.match(/^Frames:\s*(\d+)/m);
const joints = (bvh.match(/^\s*(ROOT|JOINT)\s/gm) ?? []).length;
if (!bvh.startsWith('HIERARCHY') || !framesLine || Number(framesLine[1]) < 60 || joints !== 22)
  h.fail(`the export is not the dance so far (${joints} joints, ${framesLine?.[1]} frames)`);
const lastLine = bvh.trim().split('\n').pop().trim().split(/\s+/);
if (lastLine.length !== 6 + 3 * 21 || lastLine.some((x) => !Number.isFinite(Number(x))))
  h.fail(`the export's last frame has ${lastLine.length} bad values`);
await page.waitForTimeout(500);
await page.screenshot({ path: screenshot });
const colours = await Harness.colours(page);
if (colours < 20) h.fail(`the screenshot looks blank (${colours} colours)`);
console.log(`kiosk: ok — avatar ${avatar}, dancing, body motion ${moved.toFixed(3)} rad/s per bone, export ${framesLine[1]} frames, ${colours} colours, ` +
            `${h.errors.length} page errors -> ${screenshot}`);
if (h.errors.length) console.log(h.errors.join('\n'));
h.close();
process.exit(0);
