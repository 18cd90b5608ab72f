// The GLB export's recorder: frames kept as they arrive (bounded, in time order), and baked
// through a rig onto the bones that skin the avatar.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Bone, BufferGeometry, Group, Mesh, MeshBasicMaterial, Quaternion, Skeleton, SkinnedMesh, Vector3 } from 'three';
import { DanceRecorder } from '../src/dance-recorder.js';

const frame = (time, angle, x = 0) => {
  const rotations = new Float32Array(22 * 4);
  for (let j = 0; j < 22; ++j) rotations[4 * j + 3] = 1;
  const q = new Quaternion().setFromAxisAngle(new Vector3(0, 0, 1), angle);
  q.toArray(rotations, 4);
  return { time, rotations, root: [x, 0.95, 0] };
};

test('keeps frames in time order, drops late ones and the oldest past the cap', () => {
  const r = new DanceRecorder(3);
  for (const t of [0, 1 / 30, 1 / 30, 0.01, 2 / 30, 3 / 30]) r.record(frame(t, 0));
  assert.deepEqual(r.frames.map((f) => Math.round(f.time * 30)), [1, 2, 3]);
  const f = frame(5, 0.5);
  r.record(f);
  f.rotations[4] = 99; // the recorder copied the frame, so a reused buffer cannot change it
  assert.notEqual(r.frames[2].rotations[4], 99);
});

test('bakes the recorded poses through the rig onto the skin bones, one key per frame', () => {
  const hips = new Bone(); hips.name = 'hips';
  const arm = new Bone(); arm.name = 'arm';
  hips.add(arm);
  const mesh = new SkinnedMesh(new BufferGeometry(), new MeshBasicMaterial());
  mesh.add(hips);
  mesh.bind(new Skeleton([hips, arm]));
  const object = new Group();
  object.add(mesh);
  // A rig like retarget.js's: joint 1's rotation on the arm, the root on the hips.
  const rig = { apply(p) { arm.quaternion.fromArray(p.rotations, 4); hips.position.fromArray(p.root); }, update() {} };
  const r = new DanceRecorder();
  r.record(frame(10, 0, 0));
  r.record(frame(10 + 1 / 30, 0.4, 0.1));
  r.record(frame(10 + 2 / 30, 0.8, 0.2));
  const clip = r.bake({ object, rig });
  assert.equal(clip.tracks.length, 3); // two rotations, one root position
  const armTrack = clip.tracks.find((t) => t.name === `${arm.uuid}.quaternion`);
  assert.deepEqual(Array.from(armTrack.times, (t) => Math.round(t * 30)), [0, 1, 2]);
  const last = new Quaternion().fromArray(armTrack.values, 8);
  assert.ok(Math.abs(last.angleTo(new Quaternion()) - 0.8) < 1e-5);
  const rootTrack = clip.tracks.find((t) => t.name === `${hips.uuid}.position`);
  assert.ok(Math.abs(rootTrack.values[6] - 0.2) < 1e-6);
  assert.ok(Math.abs(clip.duration - 2 / 30) < 1e-5);
  assert.rejects(new DanceRecorder().exportGlb({ object, rig }), /nothing danced yet/);
});

test('bakes the face: the morph weights the rig sets for each frame, on the meshes they moved', () => {
  const hips = new Bone(); hips.name = 'hips';
  const mesh = new SkinnedMesh(new BufferGeometry(), new MeshBasicMaterial());
  mesh.add(hips);
  mesh.bind(new Skeleton([hips]));
  const head = new Mesh(new BufferGeometry(), new MeshBasicMaterial());
  head.morphTargetInfluences = [0, 0, 0];
  const still = new Mesh(new BufferGeometry(), new MeshBasicMaterial());
  still.morphTargetInfluences = [0.3]; // a corrective shape nothing drives
  const object = new Group();
  object.add(mesh, head, still);
  // A rig whose face() puts "blink" on target 2 and "happy" on target 0, as the real rigs do.
  const rig = { apply() {}, update() {}, face(w, names) { names.forEach((n, i) => { if (n === 'blink') head.morphTargetInfluences[2] = w[i]; if (n === 'happy') head.morphTargetInfluences[0] = w[i]; }); } };
  const r = new DanceRecorder();
  const withFace = (t, happy, blink) => ({ ...frame(t, 0), face: Float32Array.from([happy, 0, blink]) });
  r.record(withFace(0, 0.2, 0));
  r.record(withFace(1 / 30, 0.4, 1));
  r.record(withFace(2 / 30, 0.6, 0));
  const clip = r.bake({ object, rig }, 'dancecraft', ['happy', 'sad', 'blink']);
  const track = clip.tracks.find((t) => t.name === `${head.uuid}.morphTargetInfluences`);
  assert.ok(track, 'the head mesh has a weights track');
  assert.deepEqual(Array.from(track.values, (v) => Math.round(v * 10) / 10), [0.2, 0, 0, 0.4, 0, 1, 0.6, 0, 0]);
  assert.ok(!clip.tracks.some((t) => t.name.startsWith(still.uuid)), 'a mesh whose weights never move gets no track');
  // Without the names (an old server), no face tracks.
  assert.ok(!r.bake({ object, rig }).tracks.some((t) => t.name.endsWith('morphTargetInfluences')));
});
