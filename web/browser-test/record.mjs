// A short screen recording of the kiosk page dancing (the README's picture): `dancecraft serve`
// dances to a song, the page shows it on a 9:16 kiosk, and the frames go through Debian's
// ffmpeg into an animated GIF (one palette, palettegen/paletteuse) and a VP9 WebM.
// SwiftShader draws a frame in 100-500 ms, so the video is not filmed live: the page first
// tapes the dance as it comes (every pose frame, the HUD's values, the server's status line),
// then its render loop is taken over and each video frame is drawn from that tape: the pose
// held (window.dancecraft.hold), the HUD set, the page's clock (performance.now, which the
// loop's timer reads) moved on by exactly 1/fps, one animation frame run, a screenshot. The
// camera, the framing and the HUD thus move at the dance's own speed, however slow the machine.
// (Playwright's own clock stalls Chromium's screenshots of this page.)
// Usage (from web/): node browser-test/record.mjs [--out FILE.gif] [--webm FILE.webm|none]
//   [--seconds 8] [--fps 12] [--width 432 --height 768] [--scale WIDTH/1080] [--lead 3]
//   [--avatar m2m-quaternius-female.glb] [--seed 1] [--library FILE] [--dancecraft BINARY]
//   [--song FILE] [--ffmpeg /usr/bin/ffmpeg] [--frames-dir DIR] [--check]
// Defaults: docs/images/kiosk-dancing.gif and .webm, the tango, build/library.dclib. --width
// and --height: the video's size in pixels; --scale: pixels per CSS pixel, so the page lays out
// as a (width/scale)x(height/scale) screen (by default 1080x1920, a kiosk, drawn smaller).
// --lead: seconds of the tape drawn before the first kept frame, so the camera has settled.
// --check (web.recording): the files are read back (GIF header, ffprobe) and must hold every
// frame at the video's size and rate.
import { spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync, statSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { Harness } from './harness.mjs';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const args = process.argv.slice(2);
const opt = (name, dflt) => { const i = args.indexOf(`--${name}`); return i >= 0 ? args[i + 1] : dflt; };
const data = process.env.DANCECRAFT_DATA || resolve(root, '../shared/data');
const binary = opt('dancecraft', join(root, 'build/tools/dancecraft/dancecraft'));
const song = opt('song', join(data, 'audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg'));
const library = opt('library', [join(root, 'build/library.dclib'), join(root, 'build/web-test-library.dclib')].find(existsSync));
const out = resolve(opt('out', join(root, 'docs/images/kiosk-dancing.gif')));
const webm = opt('webm', out.replace(/\.gif$/i, '') + '.webm');
const seconds = Number(opt('seconds', 8));
const fps = Number(opt('fps', 12));
const width = Number(opt('width', 432)), height = Number(opt('height', 768));
const scale = Number(opt('scale', width / 1080));
const avatarName = opt('avatar', 'm2m-quaternius-female.glb');
const seed = opt('seed', '1');
// Tape drawn before the first video frame, not kept: the camera settles on the dance (it
// starts with room for raised hands) and the first frame does not jump.
const lead = Number(opt('lead', 3));
const ffmpeg = opt('ffmpeg', ['/usr/bin/ffmpeg', '/usr/local/bin/ffmpeg'].find(existsSync));
const ffprobe = ffmpeg && join(dirname(ffmpeg), 'ffprobe');
const check = args.includes('--check');
if (args.includes('--help') || !(seconds > 0 && fps > 0 && width > 0 && height > 0 && scale > 0 && lead >= 0)) {
  console.error('usage: record.mjs [--out FILE.gif] [--webm FILE.webm|none] [--seconds 8] [--fps 12] [--width 432 --height 768] ' +
    '[--scale S] [--lead 3] [--avatar NAME] [--seed N] [--library FILE] [--dancecraft BINARY] [--song FILE] [--ffmpeg FILE] ' +
    '[--frames-dir DIR] [--check]');
  process.exit(2);
}
if (!ffmpeg || !existsSync(ffmpeg)) { console.error('record: no ffmpeg (scripts/setup.sh installs it)'); process.exit(1); }
if (!existsSync(binary)) { console.error(`record: no ${binary} (build first)`); process.exit(1); }
const log = (text) => console.log(`record: ${text}`);
const started = Date.now();

const h = new Harness('record');
// Any error ends the server and the browser too (the server's output holds a pipe open).
process.on('uncaughtException', (e) => h.fail(e.message.split('\n')[0]));
setTimeout(() => h.fail('timed out'), (120 + (seconds + lead) * 25) * 1000).unref();
const port = await h.serve(binary, ['--audio', song, '--seed', seed, ...(library ? ['--library', library] : [])], 600);
// The page at the video's size.
const viewport = { width: Math.round(width / scale), height: Math.round(height / scale) };
const page = await h.page(port, [], '', { viewport, deviceScaleFactor: scale });
const avatar = (await page.evaluate(() => fetch('/api/avatars').then((r) => r.json()))).find((a) => a.name === avatarName);
if (!avatar) h.fail(`no avatar ${avatarName} on the server`);
if (await page.evaluate(() => window.dancecraft.avatar) !== avatarName && !(await Harness.choose(page, avatar))) h.fail(`${avatarName} did not load: ${await page.textContent('#message')}`);
await page.waitForFunction(() => document.body.dataset.activity === 'dance', null, { timeout: 40_000 })
  .catch(() => h.fail('the dancer never danced'));
log(`${avatarName} dances on a ${viewport.width}x${viewport.height} page drawn at ${width}x${height}; taping ${lead + seconds} s of the dance`);

// The tape: the pose frames from now on (the page's recorder keeps every one that came), the
// HUD's values of those the page still held at each look (it keeps the last few), and the
// server's status; each with the newest frame's time then.
await page.evaluate(() => {
  const d = window.dancecraft;
  const tape = window.recordTape = { from: d.recorder.frames.length, frames: [], hud: [], status: [] };
  const newest = () => d.recorder.frames[d.recorder.frames.length - 1]?.time ?? -Infinity;
  tape.timer = setInterval(() => {
    for (const f of d.frames.frames) {
      if (f.time > (tape.hud[tape.hud.length - 1]?.time ?? -Infinity))
        tape.hud.push({ time: f.time, musicType: f.musicType, tempo: f.tempo, energy: f.energy, activity: f.activity });
    }
  }, 50);
  tape.poll = setInterval(async () => {
    const s = await (await fetch(`/api/status?session=${encodeURIComponent(d.session)}`)).json();
    tape.status.push({ time: newest(), status: s });
  }, 250);
});
const span = () => page.evaluate(() => {
  const f = window.dancecraft.recorder.frames.slice(window.recordTape.from);
  return f.length ? f[f.length - 1].time - f[0].time : 0;
});
for (let next = 2; (await span()) < lead + seconds + 0.2;) {
  await page.waitForTimeout(250);
  if ((await span()) >= next) { log(`taped ${next} s`); next += 2; }
}
const { status, poses, gaps } = await page.evaluate(() => {
  const tape = window.recordTape;
  clearInterval(tape.timer);
  clearInterval(tape.poll);
  tape.frames = window.dancecraft.recorder.frames.slice(tape.from);
  let gaps = 0;
  for (let i = 1; i < tape.frames.length; ++i) if (tape.frames[i].time - tape.frames[i - 1].time > 0.05) ++gaps;
  return { status: tape.status, poses: tape.frames.length, gaps };
});
log(`taped ${poses} pose frames (${gaps} gaps), ${status.length} status lines`);

// The page's clock stops and its render loop waits: from here on both move only by whole
// video frames (the loop's next animation frame is kept, and run by this script). Each video
// frame: the taped pose nearest its time held, with its HUD, the clock moved on by 1/fps and
// one animation frame run.
await page.evaluate(() => {
  const r = window.recordReplay = { now: performance.now(), pending: [] };
  performance.now = () => r.now;
  window.requestAnimationFrame = (cb) => { r.pending.push(cb); return 0; };
  const { frames: f, hud } = window.recordTape;
  const $ = (id) => document.getElementById(id);
  let i = 0, j = 0;
  r.show = (t, ms) => {
    const at = f[0].time + t;
    while (i + 1 < f.length && Math.abs(f[i + 1].time - at) <= Math.abs(f[i].time - at)) ++i;
    const x = f[i];
    while (j + 1 < hud.length && hud[j + 1].time <= x.time) ++j;
    const y = hud[j];
    window.dancecraft.hold(x);
    $('hud-type').textContent = y.musicType === 'none' ? 'none' : `${y.musicType}-paced`;
    $('hud-tempo').textContent = y.tempo > 0 ? `${y.tempo.toFixed(0)} BPM` : '—';
    $('hud-energy').style.width = `${Math.round(Math.min(1, Math.max(0, y.energy)) * 100)}%`;
    $('hud-activity').textContent = y.activity;
    document.body.dataset.activity = y.activity;
    r.now += ms;
    for (const cb of r.pending.splice(0)) cb(r.now);
    return x.time;
  };
});
await page.waitForFunction(() => window.recordReplay.pending.length > 0, null, { polling: 50, timeout: 10_000 })
  .catch(() => h.fail('the render loop did not stop'));
let shownTime = -Infinity;
// The server's status line (the HUD's last) as it was at the frame on screen.
await page.route('**/api/status*', (r) => {
  const s = status.filter((e) => e.time <= shownTime).pop() ?? status[0];
  return r.fulfill({ json: s?.status ?? {} });
});
const frames = opt('frames-dir', null) ? resolve(opt('frames-dir')) : mkdtempSync(join(tmpdir(), 'dancecraft-record-'));
mkdirSync(frames, { recursive: true });
const total = Math.round(seconds * fps), warm = Math.round(lead * fps);
log(`drawing ${warm} frames of lead, then ${total} video frames`);
let t0 = Date.now();
for (let k = -warm; k < total; ++k) {
  shownTime = await page.evaluate(([t, ms]) => window.recordReplay.show(t, ms), [(k + warm) / fps, 1000 / fps]);
  if (k < 0) continue;
  if (k === 0) t0 = Date.now();
  await page.screenshot({ path: join(frames, `frame-${String(k).padStart(4, '0')}.png`) });
  if ((k + 1) % fps === 0 || k + 1 === total) {
    const rate = (k + 1) / ((Date.now() - t0) / 1000);
    log(`frame ${k + 1} of ${total} (${((k + 1) / fps).toFixed(1)} s of video, ${rate.toFixed(1)} frames a second)`);
  }
}
const errors = h.errors.slice(), warnings = h.warnings.slice();
h.close();
if (errors.length || warnings.length) {
  console.error(`record: FAIL — the page's console: ${[...errors, ...warnings].join(' | ')}`);
  process.exit(1);
}

// Encoding: one palette for the whole clip (the scene's few colours dither well), frames
// stored as the rectangles that changed.
function encode(file, filters, codec) {
  mkdirSync(dirname(file), { recursive: true });
  const r = spawnSync(ffmpeg, ['-hide_banner', '-loglevel', 'error', '-y', '-framerate', String(fps),
    '-i', join(frames, 'frame-%04d.png'), ...filters, ...codec, file], { stdio: ['ignore', 'inherit', 'inherit'] });
  if (r.status !== 0) { console.error(`record: FAIL — ffmpeg exited with ${r.status} on ${file}`); process.exit(1); }
  log(`${file}: ${(statSync(file).size / 1024).toFixed(0)} KiB, ${total} frames, ${(total / fps).toFixed(1)} s at ${fps} fps`);
}
encode(out, ['-filter_complex', 'split[a][b];[a]palettegen=max_colors=128:stats_mode=diff[p];[b][p]paletteuse=dither=bayer:bayer_scale=5:diff_mode=rectangle'],
  ['-loop', '0', '-f', 'gif']);
if (webm !== 'none') encode(resolve(webm), [], ['-c:v', 'libvpx-vp9', '-b:v', '0', '-crf', '38', '-pix_fmt', 'yuv420p', '-row-mt', '1', '-an']);
// The dancer moves: the first and the last frame differ.
const still = readFileSync(join(frames, 'frame-0000.png')).equals(readFileSync(join(frames, `frame-${String(total - 1).padStart(4, '0')}.png`)));
if (!opt('frames-dir', null)) rmSync(frames, { recursive: true, force: true });

// --check (web.recording): the GIF is a looping GIF89a of the video's size, and ffprobe reads
// back every frame of it and of the WebM, at the video's size and rate.
if (check) {
  const bad = still ? ['the first and the last frame are the same picture'] : [];
  const gif = readFileSync(out);
  if (gif.toString('ascii', 0, 6) !== 'GIF89a') bad.push(`${out} is not a GIF89a`);
  else if (gif.readUInt16LE(6) !== width || gif.readUInt16LE(8) !== height) bad.push(`${out} is ${gif.readUInt16LE(6)}x${gif.readUInt16LE(8)}`);
  if (!gif.includes('NETSCAPE2.0')) bad.push(`${out} does not loop`);
  for (const file of [out, ...(webm !== 'none' ? [resolve(webm)] : [])]) {
    const r = spawnSync(ffprobe, ['-v', 'error', '-count_frames', '-select_streams', 'v:0', '-show_entries',
      'stream=codec_name,width,height,nb_read_frames,avg_frame_rate:format=duration', '-of', 'json', file], { encoding: 'utf8' });
    const probe = r.status === 0 ? JSON.parse(r.stdout) : {};
    const v = probe.streams?.[0];
    if (!v) { bad.push(`ffprobe cannot read ${file}: ${r.stderr?.trim()}`); continue; }
    const [num, den] = v.avg_frame_rate.split('/').map(Number);
    log(`${file}: ${v.codec_name} ${v.width}x${v.height}, ${v.nb_read_frames} frames at ${(num / den).toFixed(1)} fps, ${Number(probe.format?.duration).toFixed(2)} s`);
    if (v.width !== width || v.height !== height) bad.push(`${file} is ${v.width}x${v.height}`);
    if (Number(v.nb_read_frames) !== total) bad.push(`${file} has ${v.nb_read_frames} frames, not ${total}`);
    if (!(Math.abs(num / den - fps) < 0.05)) bad.push(`${file} plays at ${v.avg_frame_rate} fps`);
  }
  if (bad.length) { console.error(`record: FAIL — ${bad.join('; ')}`); process.exit(1); }
}
log(`done in ${((Date.now() - started) / 1000).toFixed(0)} s`);
process.exit(0);
