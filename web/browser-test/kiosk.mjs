// The page in a real browser against `dancecraft serve` dancing to a song looped on the
// server: the avatar loads, frames arrive, the dancer dances, the avatar's bones move, the
// BVH and GLB exports hold the dance, the screenshot is not blank, and the console held no
// warning while the page loaded.
// Usage: node browser-test/kiosk.mjs DANCECRAFT_BINARY SONG SCREENSHOT.png [--library FILE]
import { readFileSync } from 'node:fs';
import { Harness } from './harness.mjs';

const [binary, song, screenshot, ...rest] = process.argv.slice(2);
if (!binary || !song || !screenshot) {
  console.error('usage: kiosk.mjs DANCECRAFT_BINARY SONG SCREENSHOT.png [--library FILE]');
  process.exit(2);
}
// The GLB's JSON chunk and the spread of its first rotation channel's keys.
function checkGlb(buf, requireFace = false) {
  if (buf.length < 20 || buf.toString('ascii', 0, 4) !== 'glTF' || buf.readUInt32LE(4) !== 2) return { error: 'not a glTF 2 binary' };
  const jsonLength = buf.readUInt32LE(12);
  const gltf = JSON.parse(buf.toString('utf8', 20, 20 + jsonLength));
  const binStart = 20 + jsonLength + 8;
  const anim = gltf.animations?.[0];
  if (!gltf.skins?.length || !gltf.meshes?.length) return { error: 'no skinned mesh' };
  if (!anim || anim.channels.length < 10) return { error: `animation has ${anim?.channels.length ?? 0} channels` };
  const rot = anim.channels.filter((c) => c.target.path === 'rotation');
  const keys = gltf.accessors[anim.samplers[rot[0].sampler].input].count;
  if (keys < 60) return { error: `${keys} keyframes` };
  // The largest change of any rotation component over the clip, across the rotation channels.
  let spread = 0;
  for (const c of rot) {
    const acc = gltf.accessors[anim.samplers[c.sampler].output];
    const view = gltf.bufferViews[acc.bufferView];
    const base = binStart + (view.byteOffset ?? 0) + (acc.byteOffset ?? 0);
    const first = [0, 1, 2, 3].map((k) => buf.readFloatLE(base + 4 * k));
    for (let i = 1; i < acc.count; ++i)
      for (let k = 0; k < 4; ++k) spread = Math.max(spread, Math.abs(buf.readFloatLE(base + 16 * i + 4 * k) - first[k]));
  }
  if (!(spread > 0.05)) return { error: `the animation does not move (largest key change ${spread})` };
  // The face: weights channels on the meshes with morph targets the rig drives (required for
// an avatar whose expressions move: a mesh whose weights never change gets no channel).
  const faceChannels = anim.channels.filter((c) => c.target.path === 'weights').length;
  const morphs = gltf.meshes.some((m) => m.primitives.some((p) => p.targets?.length));
  if (requireFace && morphs && faceChannels === 0) return { error: 'the avatar has morph targets but the export moves none (no face)' };
  return { channels: anim.channels.length, keys, spread, bytes: buf.length, faceChannels };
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
// GLB export: the viewer's own avatar (mesh, skin) with the dance so far as an animation
// whose keys move: parsed here from the binary glTF.
const [glbDownload] = await Promise.all([page.waitForEvent('download'), page.click('#export-glb')]);
const glb = readFileSync(await glbDownload.path());
const glbReport = checkGlb(glb);
if (glbReport.error) h.fail(`GLB export: ${glbReport.error}`);
// ... and loaded back through three.js' GLTFLoader, its clip played on its own skeleton.
const reloaded = await page.evaluate(async (b64) => {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
  return window.dancecraft.reloadExport(bytes);
}, glb.toString('base64'));
if (!(reloaded.skinned >= 1 && reloaded.tracks >= 10 && reloaded.duration >= 2 && reloaded.moved > 0.05))
  h.fail(`the exported GLB does not load back as a dance: ${JSON.stringify(reloaded)}`);
// The face goes into the export too: a VRM with expressions (godette) gets weights channels.
let faceLine = '';
const vrm = await page.evaluate(() => [...document.querySelectorAll('#avatar-list option')].find((o) => o.text === 'godette.vrm')?.value);
if (vrm) {
  const before = await page.evaluate(() => [document.querySelector('#avatar-list').value, window.dancecraft.avatar]);
  await page.selectOption('#avatar-list', vrm);
  await page.waitForFunction(() => window.dancecraft.avatar === 'godette.vrm', null, { timeout: 30_000 })
    .catch(() => h.fail('godette.vrm did not load'));
  const [vrmDownload] = await Promise.all([page.waitForEvent('download'), page.click('#export-glb')]);
  const vrmReport = checkGlb(readFileSync(await vrmDownload.path()), true);
  if (vrmReport.error) h.fail(`GLB export on godette.vrm: ${vrmReport.error}`);
  faceLine = `, godette.vrm GLB ${vrmReport.faceChannels} face channels`;
  await page.selectOption('#avatar-list', before[0]);
  await page.waitForFunction((name) => window.dancecraft.avatar === name, before[1], { timeout: 30_000 })
    .catch(() => h.fail(`${before[1]} did not load again`));
}
await page.waitForTimeout(500);
await page.screenshot({ path: screenshot });
const colours = await Harness.colours(page);
if (colours < 20) h.fail(`the screenshot looks blank (${colours} colours)`);
// A clean console on load (three.js' deprecations, our own progress lines as warnings).
if (h.loadWarnings.length) h.fail(`console warnings on load: ${h.loadWarnings.join(' | ')}`);
console.log(`kiosk: ok — avatar ${avatar}, dancing, body motion ${moved.toFixed(3)} rad/s per bone, export ${framesLine[1]} frames, GLB ${glbReport.channels} channels (${glbReport.faceChannels} of the face) x ${glbReport.keys} keys ` +
            `(${(glbReport.bytes / 1024).toFixed(0)} KiB; loaded back: ${reloaded.tracks} tracks, ${reloaded.duration.toFixed(1)} s, ` +
            `bones turn up to ${reloaded.moved.toFixed(2)} rad)${faceLine}, ${colours} colours, ` +
            `${h.errors.length} page errors -> ${screenshot}`);
if (h.errors.length) console.log(h.errors.join('\n'));
h.close();
process.exit(0);
