// DanceCraft's page: a life-size avatar in a portrait kiosk frame, dancing to the pose frames
// the server streams over /ws, with a HUD and the controls for audio and avatar choice.
import * as THREE from 'three';
import { parsePoseFrame, FrameBuffer } from './pose-frame.js';
import { loadAvatar } from './avatar.js';
import { AudioLink } from './audio-input.js';
import { avatarUrlFromCode, CameraScanner, listenForScanner } from './qr-input.js';
import { DanceRecorder } from './dance-recorder.js';
import { StallIdle } from './stall-idle.js';
import { EdgeList, socketBase } from './edge-list.js';
import { dancerLine } from './hud-text.js';
import { followDancer } from './follow-camera.js';
import { checkLimbs } from './limb-check.js';
import { Framer, lifeSizeDistance, parseScreenSize, reachInView } from './framing.js';
import { Facing, chestHeading, wrap } from './facing.js';
import { CANONICAL_JOINTS } from './bone-map.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const $ = (id) => document.getElementById(id);
const wsBase = socketBase(location.origin);
// Which dancer this page shows and feeds: ?session=NAME (a kiosk's own, or a gathering's),
// "main" when absent. The server makes a named session on first use.
const session = new URLSearchParams(location.search).get('session') || 'main';
const sessionQuery = `?session=${encodeURIComponent(session)}`;
const message = (text) => { $('message').textContent = text; if (text) console.warn(text); };
// Progress ("loading …"): shown the same way, but no warning in the console.
const progress = (text) => { $('message').textContent = text; };

// --- scene: portrait framing, soft key light, a floor to stand on ---
const canvas = $('stage');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(devicePixelRatio, 2));
renderer.outputColorSpace = THREE.SRGBColorSpace;
const scene = new THREE.Scene();
scene.matrixWorldAutoUpdate = false;  // updated once a frame in the render loop, before the framing
scene.background = new THREE.Color(0x1b1e26);
const camera = new THREE.PerspectiveCamera(30, 1, 0.1, 50);
scene.add(new THREE.HemisphereLight(0xdde6ff, 0x30241c, 1.2));
const key = new THREE.DirectionalLight(0xffffff, 2.0);
key.position.set(1.5, 3, 2.5);
scene.add(key);
const rim = new THREE.DirectionalLight(0x88aaff, 0.8);
rim.position.set(-2, 2, -2);
scene.add(rim);
const floor = new THREE.Mesh(new THREE.CircleGeometry(3, 48), new THREE.MeshStandardMaterial({ color: 0x2a2f3a, roughness: 0.9 }));
floor.rotation.x = -Math.PI / 2;
scene.add(floor);

let avatar = null;
const recorder = new DanceRecorder();
// ?body=off shows the dance without the body-shape correction (for comparison); the GLB
// export follows the page.
const bodyShapeOn = new URLSearchParams(location.search).get('body') !== 'off';
recorder.bodyShape = bodyShapeOn;
let height = 1.7;
const target = new THREE.Vector3(0, 0, 0); // where the camera looks: follows the dancer, smoothed
function frame() {
  const w = innerWidth, h = innerHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
// The whole body in the picture, raised hands and feet included (framing.js), on any screen;
// life size on a kiosk given its screen (?screen=65in) where the whole body fits so; the view
// follows the dancer's travel (follow-camera.js: slowly near, catching up further off).
const screenInches = parseScreenSize(new URLSearchParams(location.search).get('screen'));
const fixedFraming = new URLSearchParams(location.search).get('framing') === 'fixed';
let framer = null, framePoints = [], headTop = 0;
// Frames drawn, frames with a sphere outside the picture, the farthest reach, and frames with
// the dancer's chest facing the camera within 60 degrees.
const view = { frames: 0, outside: 0, worst: 0, facing: 0 };
const facing = new Facing();
const scratch = new THREE.Vector3();
function aim(dt, pose) {
  followDancer(target, avatar?.rig.hipsWorld?.(), dt);
  const heading = pose ? chestHeading(pose.rotations) : NaN;
  const azimuth = fixedFraming ? 0 : facing.update(heading, dt);
  if (!framer) {
    camera.position.set(target.x, height * 0.5, target.z + 3);
    camera.lookAt(target.x, height * 0.5, target.z);
    return;
  }
  for (const p of framePoints) {  // world matrices are fresh: the loop updates the scene once a frame
    p.node.getWorldPosition(scratch);
    p.x = scratch.x, p.y = scratch.y, p.z = scratch.z;
  }
  if (fixedFraming) {
    // The framing before issue 27, kept as the benchmark's baseline (?framing=fixed): 1.2 times
    // the rest height, looking level at its middle.
    const fit = (height * 1.2) / (2 * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)));
    camera.position.set(target.x, height * 0.5, target.z + Math.max(fit * Math.max(1, 0.5 / camera.aspect), 2.0));
    camera.lookAt(target.x, height * 0.5, target.z);
  } else {
    framer.update(framePoints, target, dt, azimuth);
    const c = framer.camera(target, camera.fov, camera.aspect, azimuth);
    const life = screenInches ? lifeSizeDistance(screenInches, camera.aspect, camera.fov) : null;
    const d = life ? Math.max(c.distance, life) : c.distance;
    camera.position.set(target.x + d * Math.sin(azimuth), c.position.y, target.z + d * Math.cos(azimuth));
    camera.lookAt(c.look.x, c.look.y, c.look.z);
  }
  const reach = reachInView(framePoints, camera.position, camera.fov, camera.aspect, height, headTop, azimuth);
  ++view.frames;
  if (reach > 1) ++view.outside;
  view.worst = Math.max(view.worst, reach);
  if (Number.isFinite(heading) && Math.abs(wrap(heading - azimuth)) <= Math.PI / 3) ++view.facing;
}
addEventListener('resize', frame);

async function useAvatar(url, name) {
  progress(`loading ${name} …`);
  try {
    const a = await loadAvatar(url, name);
    if (avatar) scene.remove(avatar.object);
    avatar = a;
    scene.add(a.object);
    const box = new THREE.Box3().setFromObject(a.object);
    height = Math.max(0.5, box.max.y - Math.min(0, box.min.y));
    // The spheres the framing keeps in the picture: every joint the rig has.
    framePoints = CANONICAL_JOINTS.filter((j) => a.rig.rawNode(j)).map((j) => ({ joint: j, node: a.rig.rawNode(j), x: 0, y: 0, z: 0 }));
    const headY = a.rig.rawNode('head')?.getWorldPosition(new THREE.Vector3()).y;
    headTop = Number.isFinite(headY) ? Math.max(0, box.max.y - headY) : 0.15 * height;
    framer = new Framer(height, headTop);
    frame();
    // Optional joints a rig lacks (an upper chest, collarbones, toes) are danced without: no warning.
    message('');
    if (a.rig.missing?.length) console.info(`${name}: no bones for ${a.rig.missing.join(', ')}`);
    document.body.dataset.avatar = name;
    showChoice(url, name);
  } catch (e) {
    message(e.message);
  }
}

// The avatar list shows the avatar on screen, however it was chosen: one of the server's, or
// an entry of its own for one from a URL, a QR code or a dropped file (chosen again from there).
function showChoice(url, name) {
  const select = $('avatar-list');
  const same = (v) => { try { return new URL(v, location.href).href === new URL(url, location.href).href; } catch { return false; } };
  let option = [...select.options].find((o) => same(o.value));
  if (!option) {
    option = [...select.options].find((o) => o.dataset.yours) ?? new Option();
    option.dataset.yours = '1';
    option.value = url;
    option.text = `${name.split('/').pop()} (yours)`;
    if (!option.parentNode) select.append(option);
  }
  select.value = option.value;
}

// On a phone the controls fold behind one button (style.css), so the dancer has the screen.
$('controls-toggle').onclick = () => {
  const open = document.body.classList.toggle('controls-open');
  $('controls-toggle').setAttribute('aria-expanded', String(open));
};

// --- avatars: the server's list, a URL, or a dropped file ---
async function listAvatars() {
  const list = await (await fetch('/api/avatars')).json();
  const select = $('avatar-list');
  for (const a of list) select.append(new Option(a.name, a.url));
  const preferred = list.find((a) => a.name.startsWith('m2m-quaternius-female')) ?? list[0];
  if (preferred) { select.value = preferred.url; await useAvatar(preferred.url, preferred.name); }
  select.onchange = () => useAvatar(select.value, select.selectedOptions[0].text);
}
// A URL elsewhere is fetched by the server (/api/avatar: http(s) only, no private addresses,
// size and time bounds, glTF checked), which also spares the avatar's host a CORS setup.
async function avatarFromUrl(u) {
  let elsewhere = false;
  try { elsewhere = new URL(u, location.href).origin !== location.origin; } catch { return message(`not a URL: ${u}`); }
  if (!elsewhere) return useAvatar(u, u);
  progress(`fetching ${u} …`);
  const res = await fetch(`/api/avatar?url=${encodeURIComponent(u)}`);
  if (!res.ok) return message(await res.text());
  useAvatar(URL.createObjectURL(new Blob([await res.arrayBuffer()])), u);
}
$('avatar-url').addEventListener('change', (e) => {
  const u = e.target.value.trim();
  if (u) avatarFromUrl(u);
});
// A QR code holding the avatar's URL: from the camera, or typed by a USB scanner.
function avatarFromCode(text) {
  const r = avatarUrlFromCode(text, location.href);
  if (r.error) return message(r.error);
  avatarFromUrl(r.url);
}
const cameraScanner = new CameraScanner((code) => { $('qr').classList.remove('on'); avatarFromCode(code); });
$('qr').onclick = async () => {
  if (cameraScanner.running) { cameraScanner.stop(); $('qr').classList.remove('on'); return; }
  try {
    $('qr').classList.add('on');
    await cameraScanner.start();
  } catch (e) { message(`camera: ${e.message}`); $('qr').classList.remove('on'); }
};
listenForScanner((code) => { $('qr').classList.remove('on'); avatarFromCode(code); });
addEventListener('dragover', (e) => { e.preventDefault(); document.body.classList.add('drop'); });
addEventListener('dragleave', () => document.body.classList.remove('drop'));
addEventListener('drop', (e) => {
  e.preventDefault();
  document.body.classList.remove('drop');
  const f = e.dataTransfer.files[0];
  if (f) useAvatar(URL.createObjectURL(f), f.name);
});

// --- poses from the server, or from the gathering's edges ---
const frames = new FrameBuffer(0.05);
const stall = new StallIdle(); // frames stopped: ease to an idle of our own, never freeze
// Where frames come from: this page's server, or, when it is an edge that dies, another live
// edge of the gathering (GET /api/edges). Reconnecting with ?since= the last sequence seen
// gets the frames missed on the way from the new edge's recent ones.
const edges = new EdgeList(location.origin);
const link = { gaps: 0, longestSilence: 0, lastSequence: null }; // gaps: frames missed
let lastArrival = 0;
let hello = null;
let received = 0;
function connect() {
  const since = link.lastSequence === null ? '' : `&since=${link.lastSequence}`;
  const ws = new WebSocket(`${socketBase(edges.current)}/ws${sessionQuery}${since}`);
  ws.binaryType = 'arraybuffer';
  ws.onmessage = (e) => {
    if (typeof e.data === 'string') { hello = JSON.parse(e.data); return; }
    try {
      const f = parsePoseFrame(e.data);
      const now = performance.now() / 1000;
      const restarted = frames.restarts;
      if (!frames.push(f, now)) return; // late or repeated (a replay overlapping what we have)
      // Frames missed (a restarted stream starts its count again).
      if (link.lastSequence !== null && frames.restarts === restarted) link.gaps += f.sequence - link.lastSequence - 1;
      link.lastSequence = f.sequence;
      if (lastArrival > 0) link.longestSilence = Math.max(link.longestSilence, now - lastArrival);
      lastArrival = now;
      recorder.record(f);
      ++received;
    } catch (err) { message(err.message); }
  };
  // An edge whose machine is gone does not refuse: it never answers. Give up on it in time.
  const opening = setTimeout(() => ws.close(), 1500);
  ws.onclose = () => {
    clearTimeout(opening);
    const { delay } = edges.next();
    $('hud-link').textContent = 'reconnecting …';
    setTimeout(connect, delay);
  };
  ws.onopen = () => { clearTimeout(opening); edges.opened(); $('hud-link').textContent = ''; };
}
async function refreshEdges() {
  try { edges.update(await (await fetch(`${edges.current}/api/edges`)).json()); } catch { /* that edge may be gone */ }
}
refreshEdges();
setInterval(refreshEdges, 2000);

// --- HUD ---
function hud(f) {
  $('hud-type').textContent = f.musicType === 'none' ? 'none' : `${f.musicType}-paced`;
  $('hud-tempo').textContent = f.tempo > 0 ? `${f.tempo.toFixed(0)} BPM` : '—';
  $('hud-energy').style.width = `${Math.round(Math.min(1, Math.max(0, f.energy)) * 100)}%`;
  $('hud-activity').textContent = f.activity;
  document.body.dataset.activity = f.activity;
}
setInterval(async () => {
  try {
    const s = await (await fetch(`${edges.current}/api/status${sessionQuery}`)).json();
    $('hud-clip').textContent = dancerLine(s);
    // Music and the export are the operator's (the kiosk itself, or a phone that opened the
    // operator's link); a viewer's buttons say so instead of failing.
    document.body.dataset.operator = s.operator ? 'yes' : 'no';
    const hint = s.operator ? '' : 'Only the operator plays music here: open the link (or QR code) the server printed';
    for (const id of ['mic', 'music-file', 'export']) if ($(id)) $(id).title = hint;
  } catch { /* the server may be restarting */ }
}, 1000);

// --- audio ---
const audioLink = new AudioLink(`${wsBase}/ws/audio${sessionQuery}`);
$('export').href = `/api/export.bvh${sessionQuery}`;
// The dance so far on this page's avatar, as a GLB (the BVH above is the canonical skeleton's).
$('export-glb').onclick = async () => {
  try {
    const glb = await recorder.exportGlb(avatar, hello?.face ?? null);
    const a = document.createElement('a');
    a.href = URL.createObjectURL(new Blob([glb], { type: 'model/gltf-binary' }));
    a.download = 'dancecraft.glb';
    a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
  } catch (e) { message(`export: ${e.message}`); }
};
if (session !== 'main') document.title = `DanceCraft · ${session}`;
$('mic').onclick = async () => {
  try {
    if ($('mic').classList.toggle('on')) await audioLink.microphone(); else audioLink.stop();
  } catch (e) {
    const who = document.body.dataset.operator === 'no' ? ' (only the operator plays music here)' : '';
    message(`microphone: ${e.message}${who}`);
    $('mic').classList.remove('on');
  }
};
$('music-file').onchange = async (e) => {
  const f = e.target.files[0];
  if (!f) return;
  const player = $('player');
  player.hidden = false;
  player.src = URL.createObjectURL(f);
  try { await audioLink.element(player); await player.play(); } catch (err) { message(`music: ${err.message}`); }
};

// One recorded frame held on screen, with or without the body-shape correction, instead of
// the stream (the body-shape benchmark's before/after pictures); null: the stream.
let held = null;

// --- the render loop: display rate, poses interpolated between server frames ---
// THREE.Timer (THREE.Clock is deprecated and warns on load); connected to the page's
// visibility, so a tab coming back does not see the hidden time as one long frame.
const clock = new THREE.Timer();
clock.connect(document);
let shown = null;
// The work of each frame (pose, body, camera, draw), the last 600 frames: the client's frame
// time (web.avatars reports p50 and p99 per avatar).
const workMs = new Float32Array(600);
let workFrames = 0;
renderer.setAnimationLoop(() => {
  const began = performance.now();
  clock.update();
  const dt = clock.getDelta();
  const now = performance.now() / 1000;
  const streamed = frames.sample(now);
  const pose = held ? held.frame : streamed ? stall.apply(streamed, lastArrival, now) : null;
  if (pose && avatar) {
    avatar.rig.apply(pose);
    if (held ? held.body : bodyShapeOn) avatar.body?.apply(); // arms out of the body (body-shape.js)
    if (hello?.face && pose.face) avatar.rig.face(pose.face, hello.face); // a frame without a face (an older recording) keeps the last
    if (stall.stalled) {
      document.body.dataset.activity = 'idle';
      $('hud-activity').textContent = 'waiting for the dancer';
      shown = null;
    } else if (!held && pose.frame !== shown) { shown = pose.frame; hud(shown); }  // a held recording has no HUD frame
  }
  avatar?.rig.update(dt);
  // The posed scene's world matrices, once: the framing reads the joints from them, and the
  // renderer (scene.matrixWorldAutoUpdate off) draws with them.
  scene.updateMatrixWorld();
  aim(dt, pose);
  renderer.render(scene, camera);
  workMs[workFrames++ % workMs.length] = performance.now() - began;
});

// For the browser tests and the curious: what the page is doing.
// The exported GLB loaded back as another viewer's three.js would: its clip played on its own
// skeleton, and how far that moves the bones (largest quaternion change from its start).
async function reloadExport(bytes) {
  const gltf = await new GLTFLoader().parseAsync(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), '');
  const clip = gltf.animations[0];
  const bones = [];
  let skinned = 0;
  gltf.scene.traverse((o) => { if (o.isBone) bones.push(o); if (o.isSkinnedMesh) ++skinned; });
  if (!clip) return { tracks: 0, skinned, bones: bones.length };
  const mixer = new THREE.AnimationMixer(gltf.scene);
  mixer.clipAction(clip).play();
  const pose = () => bones.map((b) => b.quaternion.clone());
  mixer.setTime(0);
  const start = pose();
  let moved = 0;
  for (let k = 1; k <= 8; ++k) {
    mixer.setTime((clip.duration * k) / 8);
    pose().forEach((q, i) => { moved = Math.max(moved, q.angleTo(start[i])); });
  }
  return { tracks: clip.tracks.length, duration: clip.duration, skinned, bones: bones.length, moved };
}

// The body-shape figures (web/bench/body-shape.mjs): recorded frames (the last 300, or the
// caller's) through this avatar's rig and collider, once per torso width: depths before and
// after the correction, and the time per frame of the rig and the collider together.
function measureBodyShape(widths, list = recorder.frames.slice(-300)) {
  const body = avatar?.body;
  if (!body) return null;
  const keep = body.widen;
  try {
    const runs = widths.map((widen) => {
      body.widen = widen;
      body.resetStats();
      const t0 = performance.now();
        let worst = -1, deepest = -1;
      list.forEach((f, i) => {
        avatar.rig.apply(f);
        body.apply();
        if (body.stats.maxBefore > deepest) { deepest = body.stats.maxBefore; worst = i; }
      });
      return { widen, ms_per_frame: (performance.now() - t0) / Math.max(1, list.length), worst_frame: worst, ...body.stats };
    });
    return { shape: body.shape, frames: list.length, runs };
  } finally {
    // The page's own width again; the next frame drawn poses the avatar afresh.
    body.widen = keep;
    body.resetStats();
  }
}

window.dancecraft = { frames, session, recorder, stall, edges, link, reloadExport, measureBodyShape,
  checkLimbs: (list = recorder.frames.slice(-300)) => (avatar ? checkLimbs(avatar, list) : null),
  // The framing's record since the last reset: frames drawn, those with any part of the dancer
  // outside the picture, and the farthest reach (1 = the picture's edge).
  view: () => ({ ...view }),
  // Milliseconds of work per frame since the last reset (at most the last 600 frames).
  frameTimes: () => {
    const t = Array.from(workMs.subarray(0, Math.min(workFrames, workMs.length))).sort((a, b) => a - b);
    const at = (q) => t[Math.min(t.length - 1, Math.floor(q * t.length))] ?? NaN;
    return { frames: t.length, p50: at(0.5), p99: at(0.99) };
  },
  resetFrameTimes: () => { workFrames = 0; }, resetView: () => { view.frames = 0; view.outside = 0; view.worst = 0; view.facing = 0; },
  hold: (frame, body = true) => { held = frame ? { frame, body } : null; }, get received() { return received; }, get avatar() { return avatar?.name; },
  get body() { return avatar?.body ?? null; },
  // Where the dancer is in the picture: the hips in normalised device coordinates (-1..1 is on
  // screen) and how far they are from where the camera looks, on the floor.
  framing: () => {
    const hips = avatar?.rig.hipsWorld?.();
    if (!hips) return null;
    const p = hips.clone().project(camera);
    return { x: p.x, y: p.y, offset: Math.hypot(hips.x - target.x, hips.z - target.z) };
  },
  bone: (name) => { let found = null; avatar?.object.traverse((o) => { if (o.name === name) found = o; }); return found?.quaternion.toArray(); } };

frame();
connect();
listAvatars().catch((e) => message(`avatars: ${e.message}`));
