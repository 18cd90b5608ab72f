// `dancecraft dance SONG -o x.glb [--avatar A]` for the mannequin and each avatar given, then
// each GLB played in headless Chromium by three.js' own GLTFLoader and AnimationMixer (not our
// importer): the dance must be the file's first animation, change the pose,
// keep its height and its feet near where they were at rest, and the sheet of poses is written as a PNG,
// one row per avatar, one column per sampled moment.
// Usage: node browser-test/glb-sheet.mjs DANCECRAFT SONG OUT.png [--library FILE] [AVATAR...]
import { spawnSync } from 'node:child_process';
import { createServer } from 'node:http';
import { readFileSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve, extname } from 'node:path';
import { chromium } from 'playwright-core';
import { browserPath } from './harness.mjs';

const args = process.argv.slice(2);
const [binary, song, png] = args;
if (!binary || !song || !png) {
  console.error('usage: glb-sheet.mjs DANCECRAFT SONG OUT.png [--library FILE] [AVATAR...]');
  process.exit(2);
}
const rest = args.slice(3);
const opt = (name) => { const i = rest.indexOf(name); return i >= 0 ? rest.splice(i, 2)[1] : null; };
const library = opt('--library');
const avatars = [null, ...rest];  // null: the mannequin
const fail = (why) => { console.error(`glb-sheet: FAIL: ${why}`); process.exit(1); };
if (!browserPath) fail('no chromium (scripts/setup.sh installs it)');

// The dances.
const dir = mkdtempSync(join(tmpdir(), 'dancecraft-glb-'));
const files = avatars.map((a, i) => {
  const out = join(dir, `dance${i}.glb`);
  const cmd = ['dance', song, '-o', out, '--seed', '2', ...(library ? ['--library', library] : []), ...(a ? ['--avatar', a] : [])];
  const r = spawnSync(binary, cmd, { encoding: 'utf8' });
  if (r.status !== 0) fail(`dance ${a ?? 'mannequin'}: ${r.stderr.slice(-600)}`);
  return out;
});

// A page with three.js from node_modules and the GLBs, served from one origin.
const three = resolve('node_modules/three');
const page = `<!doctype html><html><body style="margin:0;background:#20242c">
<script type="importmap">{"imports":{"three":"/three/build/three.module.js","three/addons/":"/three/examples/jsm/"}}</script>
<script type="module" src="/sheet.js"></script></body></html>`;
const sheet = `
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';
const files = ${JSON.stringify(files.map((_, i) => `/glb/${i}`))};
const columns = 6;
const cell = 200, renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setSize(cell * columns, cell * files.length);
renderer.setScissorTest(true);
document.body.appendChild(renderer.domElement);
const report = [];
for (const [row, url] of files.entries()) {
  const gltf = await new GLTFLoader().setMeshoptDecoder(MeshoptDecoder).loadAsync(url);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(row % 2 ? 0x262b35 : 0x2c323d);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6); sun.position.set(1, 2, 3); scene.add(sun);
  scene.add(gltf.scene);
  const clip = gltf.animations[0];
  if (!clip) { report.push({ url, name: null, tracks: 0, duration: 0, restHeight: 1, restMinY: 0, samples: [] }); continue; }
  // Six moments from the dance's first second on (the music starts it from idle).
  const times = Array.from({ length: columns }, (_, k) => 0.8 + (k * Math.max(0, clip.duration - 1.2)) / (columns - 1));
  const mixer = new THREE.AnimationMixer(gltf.scene);
  mixer.clipAction(clip).play();
  const bones = [];
  gltf.scene.traverse((o) => { if (o.isBone) bones.push(o); });
  const at = (o) => o.getWorldPosition(new THREE.Vector3());
  // The rest pose's box (skinned vertices), before the mixer has set any pose.
  gltf.scene.updateMatrixWorld(true);
  const rest = new THREE.Box3().setFromObject(gltf.scene, true);
  const hips = bones.find((b) => /hips|pelvis/i.test(b.name)) ?? bones[0];
  // Frame the figure from its pose at the first sampled moment.
  mixer.setTime(times[0]); gltf.scene.updateMatrixWorld(true);
  const box = new THREE.Box3().setFromObject(gltf.scene, true);
  const size = box.getSize(new THREE.Vector3()), centre = box.getCenter(new THREE.Vector3());
  const camera = new THREE.PerspectiveCamera(30, 1, 0.01, 1000);
  const dist = (Math.max(size.y, size.x) * 1.25) / (2 * Math.tan((15 * Math.PI) / 180));
  const samples = [];
  for (const [col, t] of times.entries()) {
    mixer.setTime(t); gltf.scene.updateMatrixWorld(true);
    const h = at(hips);
    camera.position.set(h.x + dist * 0.25, centre.y + size.y * 0.05, h.z + dist);
    camera.lookAt(h.x, centre.y, h.z);
    const y = (files.length - 1 - row) * cell;
    renderer.setViewport(col * cell, y, cell, cell); renderer.setScissor(col * cell, y, cell, cell);
    renderer.render(scene, camera);
    const b = new THREE.Box3().setFromObject(gltf.scene, true);
    samples.push({ t, hips: h.toArray(), pose: bones.map((o) => at(o).sub(h).toArray()), minY: b.min.y, maxY: b.max.y });
  }
  report.push({ url, name: clip?.name, tracks: clip?.tracks.length ?? 0, duration: clip?.duration ?? 0,
    restHeight: rest.max.y - rest.min.y, restMinY: rest.min.y, samples });
}
window.report = report;
`;
const server = createServer((req, res) => {
  try {
    if (req.url === '/') return res.end(page);
    if (req.url === '/favicon.ico') { res.statusCode = 204; return res.end(); }
    if (req.url === '/sheet.js') { res.setHeader('Content-Type', 'text/javascript'); return res.end(sheet); }
    if (req.url.startsWith('/glb/')) return res.end(readFileSync(files[Number(req.url.slice(5))]));
    if (req.url.startsWith('/three/')) {
      const path = resolve(three, decodeURIComponent(req.url.slice(7)).replace(/\?.*$/, ''));
      if (!path.startsWith(three)) { res.statusCode = 403; return res.end(); }
      if (extname(path) === '.js') res.setHeader('Content-Type', 'text/javascript');
      return res.end(readFileSync(path));
    }
  } catch { /* a missing file */ }
  res.statusCode = 404; res.end();
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const browser = await chromium.launch({ executablePath: browserPath,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'] });
const errors = [];
const tab = await browser.newPage({ viewport: { width: 1200, height: 200 * files.length } });
tab.on('pageerror', (e) => errors.push(e.message));
tab.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
await tab.goto(`http://127.0.0.1:${server.address().port}/`);
const report = await tab.waitForFunction(() => window.report, null, { timeout: 120_000 })
  .then((h) => h.jsonValue()).catch(() => fail(`the page did not finish: ${errors.join(' | ')}`));
const canvas = await tab.$('canvas');
writeFileSync(png, await canvas.screenshot());
await browser.close();
server.close();
rmSync(dir, { recursive: true, force: true });

// What every row must show.
const dist3 = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
let failed = false;
for (const [i, r] of report.entries()) {
  const who = avatars[i] ?? 'mannequin';
  const s = r.samples;
  if (s.length === 0) { console.log(`glb-sheet: ${who}: no animation`); failed = true; continue; }
  const hipsPath = s.slice(1).reduce((sum, x, k) => sum + dist3(x.hips, s[k].hips), 0) / r.restHeight;
  // How much the pose changes from one sampled moment to the next: every bone's place
  // relative to the hips, averaged over the bones, in avatar heights.
  const posePath = s.slice(1).reduce((sum, x, k) =>
    sum + x.pose.reduce((a, p, i) => a + dist3(p, s[k].pose[i]), 0) / Math.max(1, x.pose.length), 0) / r.restHeight;
  const heights = s.map((x) => (x.maxY - x.minY) / r.restHeight);
  const floor = Math.max(...s.map((x) => Math.abs(x.minY - r.restMinY))) / r.restHeight;
  const problems = [];
  if (r.name !== 'dancecraft') problems.push(`first animation is ${r.name}`);
  if (!(r.duration > 3)) problems.push(`clip lasts ${r.duration.toFixed(2)} s`);
  if (!(posePath > 0.2)) problems.push(`the pose hardly changes (${posePath.toFixed(3)} heights)`);
  if (heights.some((h) => h < 0.6 || h > 1.4)) problems.push(`squashed or stretched: ${heights.map((h) => h.toFixed(2))}`);
  if (floor > 0.25) problems.push(`lowest point ${floor.toFixed(2)} heights from where it was at rest`);
  console.log(`glb-sheet: ${who}: ${r.tracks} tracks, ${r.duration.toFixed(2)} s, hips path ${hipsPath.toFixed(2)}` +
    ` and pose change ${posePath.toFixed(2)} heights over ${s.length} poses, height ${Math.min(...heights).toFixed(2)}` +
    `-${Math.max(...heights).toFixed(2)} of rest, lowest point within ${floor.toFixed(3)} heights of rest` +
    `${problems.length ? ' -- ' + problems.join('; ') : ''}`);
  failed ||= problems.length > 0;
}
if (errors.length) fail(`page errors: ${errors.join(' | ')}`);
if (failed) fail('a dance did not play as it should');
console.log(`glb-sheet: OK, ${png}`);
