// The kiosk as a visitor uses it: Chromium's fake microphone plays a WAV (music, then
// silence); the page is told to listen; its audio goes to `dancecraft serve --audio browser`
// over /ws/audio. The avatar must dance while the music plays (its bones moving) and go back
// to idle in the silence (their motion back to the idle's level). The page runs as a kiosk
// with its own session (/?session=kiosk-1): its audio drives its dancer, not main's.
// Usage: node browser-test/microphone.mjs DANCECRAFT_BINARY MIC.wav SCREENSHOT.png [--library FILE]
import { Harness } from './harness.mjs';

const [binary, wav, screenshot, ...rest] = process.argv.slice(2);
if (!binary || !wav || !screenshot) {
  console.error('usage: microphone.mjs DANCECRAFT_BINARY MIC.wav SCREENSHOT.png [--library FILE]');
  process.exit(2);
}
const h = new Harness('microphone');
setTimeout(() => h.fail('timed out after 150 s'), 150_000).unref();
const port = await h.serve(binary, ['--audio', 'browser', ...rest]);
const page = await h.page(port, ['--use-fake-ui-for-media-stream', '--use-fake-device-for-media-stream',
  `--use-file-for-fake-audio-capture=${wav}%noloop`], '?session=kiosk-1');
if ((await page.evaluate(() => window.dancecraft.session)) !== 'kiosk-1') h.fail('the page did not take ?session=');
const idleBefore = await Harness.motion(page, 3000, 'idle', 3);
await page.click('#mic');
const t0 = Date.now();
await page.waitForFunction(() => document.body.dataset.activity === 'dance', null, { timeout: 30_000 })
  .catch(() => h.fail(`never danced to the microphone: ${h.errors.join(' | ')}`));
const startDelay = (Date.now() - t0) / 1000;
const dancing = await Harness.motion(page);
await page.screenshot({ path: screenshot });
const status = async (name) => (await fetch(`http://127.0.0.1:${port}/api/status?session=${name}`)).json();
const [own, main] = [await status('kiosk-1'), await status('main')];
if (!(own.audio.samples_in > 0 && own.viewers === 1 && own.activity !== 'idle'))
  h.fail(`the kiosk's own session did not get its audio: ${JSON.stringify(own.audio)}, ${own.viewers} viewers`);
if (main.audio.samples_in !== 0 || main.viewers !== 0) h.fail(`main heard the kiosk: ${JSON.stringify(main.audio)}`);
await page.waitForFunction(() => document.body.dataset.activity === 'idle', null, { timeout: 45_000 })
  .catch(() => h.fail('did not go back to idle in the silence'));
const stopAt = (Date.now() - t0) / 1000;
await page.waitForTimeout(1500);
// Both idle readings over idle frames only, without their three largest steps: a short idle
// segment may end here, the transition to the next idle can move as much as dancing, and a
// live seam can show as one large step (Harness.motion). Idle material itself still varies
// (0.06-0.11 rad/s per bone read this way after this song, depending on which idle segment
// the seed's picks reach).
const settled = await Harness.motion(page, 3000, 'idle', 3);
if (!(dancing > 0.1)) h.fail(`the body hardly moved while dancing (${dancing})`);
// Settled: back to the motion of idle material (which breathes and shifts its weight), not
// necessarily below the dance, whose slow passages can be calmer than an idle's weight shift.
if (!(settled <= Math.max(2 * idleBefore, dancing / 2)))
  h.fail(`the body did not settle in silence (${settled} vs ${idleBefore} idle before, ${dancing} dancing)`);
console.log(`microphone: ok — own session kiosk-1 (main untouched), danced ${startDelay.toFixed(1)} s after listening began, idle again at ${stopAt.toFixed(1)} s; ` +
            `body motion (rad/s per bone) idle ${idleBefore.toFixed(3)}, dancing ${dancing.toFixed(3)}, settled ${settled.toFixed(3)}; ` +
            `${h.errors.length} page errors`);
h.close();
process.exit(0);
