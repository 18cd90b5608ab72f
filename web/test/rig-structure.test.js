// The structural rig mapper on the shared avatars' bone lists (../shared/data/avatars/*.bones.txt:
// name, parent, rest position, and for the VRM files the humanoid bone the file itself names),
// and on skeletons built here.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, readdirSync, existsSync } from 'node:fs';
import { guessHumanoid, CANONICAL_JOINTS } from '../src/bone-map.js';
import { mapByStructure, mapRig } from '../src/rig-structure.js';

const dir = new URL('../../../shared/data/avatars/', import.meta.url);
const have = existsSync(dir);
const lists = have ? readdirSync(dir).filter((n) => n.endsWith('.bones.txt')) : [];

function read(file) {
  const rows = readFileSync(new URL(file, dir), 'utf8').split('\n').filter((l) => l && !l.startsWith('#')).map((l) => l.split('\t'));
  const index = new Map(rows.map((r, i) => [r[0], i]));
  const joints = rows.map((r) => ({ name: r[0], parent: r[1] === '-' ? -1 : index.get(r[1]), position: r[2].trim().split(/\s+/).map(Number) }));
  const vrm = Object.fromEntries(rows.filter((r) => r[3]).map((r) => [r[3].trim(), r[0]]));
  return { joints, vrm: Object.keys(vrm).length ? vrm : null };
}

// The joints a dance moves visibly: where the structure and the file's own map must agree.
const LIMBS = ['head', 'leftUpperArm', 'leftLowerArm', 'leftHand', 'rightUpperArm', 'rightLowerArm', 'rightHand',
  'leftUpperLeg', 'leftLowerLeg', 'leftFoot', 'rightUpperLeg', 'rightLowerLeg', 'rightFoot', 'leftShoulder', 'rightShoulder'];

test('all eighteen shared avatars map by structure alone, as their names or VRM maps say', { skip: !have }, () => {
  assert.equal(lists.length, 18);
  let compared = 0;
  for (const f of lists) {
    const { joints, vrm } = read(f);
    const { map } = mapByStructure(joints, f);
    assert.equal(new Set(Object.values(map)).size, Object.keys(map).length, `${f}: one bone per joint`);
    let truth = vrm;
    if (!truth) try { truth = guessHumanoid(joints.map((j) => j.name)).map; } catch { truth = null; }
    if (!truth) continue;  // CesiumMan: no names to check against (its own test below)
    for (const j of LIMBS) {
      // Quaternius' IK feet hang from the root, not from the legs: no chain leads to them.
      if (!(j in map) && /Foot$/.test(j) && f.startsWith('quaternius-')) continue;
      if (j in truth) { assert.equal(map[j], truth[j], `${f}: ${j}`); ++compared; }
    }
  }
  assert.ok(compared > 200, `${compared} joints compared`);
});

test('CesiumMan (COLLADA names, Z-up export) maps by structure, left on its left', { skip: !have }, () => {
  const { joints } = read('khronos-cesiumman.bones.txt');
  const { map, by } = mapRig(joints, 'CesiumMan');
  assert.equal(by, 'structure');
  assert.equal(map.hips, 'Skeleton_torso_joint_1');
  assert.equal(map.head, 'Skeleton_neck_joint_2');
  assert.equal(map.leftUpperArm, 'Skeleton_arm_joint_L__4_');
  assert.equal(map.rightHand, 'Skeleton_arm_joint_R__3_');
  assert.equal(map.leftLowerLeg, 'leg_joint_L_2');
  assert.equal(map.rightFoot, 'leg_joint_R_3');
  assert.equal(map.rightToes, 'leg_joint_R_5');
});

test('names win, and hips that carry no leg give way to the structure', { skip: !have }, () => {
  const rpm = read('rpm-brunette-tpose.bones.txt').joints;
  assert.deepEqual(mapRig(rpm).map, guessHumanoid(rpm.map((j) => j.name)).map);
  // Quaternius' CharacterArmature: "Hips" is the spine's root, the legs hang from "Body".
  const monk = mapRig(read('quaternius-rpg-monk.bones.txt').joints);
  assert.equal(monk.by, 'names');
  assert.equal(monk.map.hips, 'Body');
  assert.equal(monk.map.leftFoot, 'Foot.L');  // named, though no chain leads to it
  assert.equal(monk.map.leftHand, 'Fist.L');
});

// A T-posed stick figure facing `facing` (a unit vector on the floor), with or without toes
// and collarbones, names carrying no meaning.
function stick({ facing = [0, 0, 1], toes = true, collarbones = true, extra = [] } = {}) {
  const left = [facing[2], 0, -facing[0]];  // up x forward
  const at = (l, y, f = 0) => [left[0] * l + facing[0] * f, y, left[2] * l + facing[2] * f];
  const j = [];
  const add = (parent, position) => { j.push({ name: `b${j.length}`, parent, position }); return j.length - 1; };
  const hips = add(-1, at(0, 0.95));
  const spine = add(hips, at(0, 1.05));
  const chest = add(spine, at(0, 1.2));
  const upper = add(chest, at(0, 1.35));
  const neck = add(upper, at(0, 1.48));
  const head = add(neck, at(0, 1.58));
  add(head, at(0, 1.78));
  for (const s of [1, -1]) {
    let p = upper;
    if (collarbones) p = add(p, at(0.03 * s, 1.44));
    p = add(p, at(0.18 * s, 1.44));
    p = add(p, at(0.46 * s, 1.44));
    const wrist = add(p, at(0.71 * s, 1.44));
    for (let f = 0; f < 4; ++f) add(add(wrist, at(0.8 * s, 1.44, 0.02 * (f - 1.5))), at(0.88 * s, 1.44, 0.02 * (f - 1.5)));
    let q = add(hips, at(0.09 * s, 0.9));
    q = add(q, at(0.09 * s, 0.48));
    q = add(q, at(0.09 * s, 0.08));
    if (toes) add(q, at(0.09 * s, 0.02, 0.13));
  }
  for (const e of extra) add(e.parent, e.position);
  return j;
}

test('a stick figure in any facing maps by its shape alone', () => {
  for (const facing of [[0, 0, 1], [1, 0, 0], [0, 0, -1], [Math.SQRT1_2, 0, Math.SQRT1_2]])
    for (const collarbones of [true, false]) {
      const j = stick({ facing, collarbones });
      const { map } = mapByStructure(j);
      const name = (k) => `b${k}`;
      assert.equal(map.hips, name(0));
      assert.equal(map.head, name(5), `head, facing ${facing}`);
      const armStart = collarbones ? 8 : 7;  // after the head's end bone
      assert.equal(map.leftUpperArm, name(armStart), `left upper arm, facing ${facing}, collarbones ${collarbones}`);
      assert.equal(map.leftLowerArm, name(armStart + 1));
      assert.equal(map.leftHand, name(armStart + 2));
      if (collarbones) assert.equal(map.leftShoulder, name(7));
      const left = map.leftUpperLeg, leg = Number(left.slice(1));
      assert.ok(j[leg].position[0] * facing[2] - j[leg].position[2] * facing[0] > 0, `left leg on the left, facing ${facing}`);
      assert.equal(map.leftFoot, name(leg + 2));
      assert.equal(map.leftToes, name(leg + 3));
    }
});

test('with no toes the figure faces +Z, as glTF characters do', () => {
  const { map } = mapByStructure(stick({ toes: false }));
  const j = stick({ toes: false });
  const leg = j.findIndex((b) => b.name === map.leftUpperLeg);
  assert.ok(j[leg].position[0] > 0);
  assert.ok(map.leftFoot && !map.leftToes);
});

test('unskinned control bones are not candidates', () => {
  // A pole target hanging far out to one side would otherwise read as a third arm or a leg.
  const j = stick();
  j.push({ name: 'pole', parent: 0, position: [0.4, 0.5, 1.2], weighted: false });
  j.push({ name: 'ik', parent: 0, position: [0.9, 1.2, 0], weighted: false });
  const { map } = mapByStructure(j);
  assert.ok(!Object.values(map).includes('pole') && !Object.values(map).includes('ik'));
});

test('hostile or broken skeletons are refused with the source named, never a crash or a hang', () => {
  const bad = [
    [], null, 'hips', [{ name: 'a', parent: -1, position: [0, NaN, 0] }],
    [{ name: 'a', parent: 1, position: [0, 0, 0] }, { name: 'b', parent: 0, position: [0, 1, 0] }],  // a loop
    Array.from({ length: 20 }, (_, i) => ({ name: `c${i}`, parent: i - 1, position: [0, i * 0.1, 0] })),  // a rope
    Array.from({ length: 20 }, (_, i) => ({ name: `d${i}`, parent: -1, position: [i, 0, 0] })),  // no tree
  ];
  // A leg whose first joint is its lowest (the chain turns back up): no joint at its floor.
  const upturned = stick();
  const thigh = upturned.findIndex((b) => b.parent === 0 && b.position[1] < 0.92);
  upturned[thigh].position[1] = -0.2;
  bad.push(upturned);
  for (const b of bad) assert.throws(() => mapByStructure(b, 'hostile.glb'), /hostile\.glb: not a humanoid skeleton/);
  assert.throws(() => mapRig([{ name: 'Cube', parent: -1, position: [0, 0, 0] }], 'box.glb'), /box\.glb/);
  // Big, with a loop deep in it: answered quickly.
  const big = stick();
  for (let i = 0; i < 1900; ++i) big.push({ name: `x${i}`, parent: big.length - 1, position: [0, 2 + i * 1e-3, 0] });
  big[big.length - 1].parent = big.length - 10;
  const t0 = Date.now();
  try { mapByStructure(big, 'big.glb'); } catch (e) { assert.match(e.message, /big\.glb/); }
  assert.ok(Date.now() - t0 < 5000);
  const huge = stick();
  for (let i = 0; i < 2000; ++i) huge.push({ name: `y${i}`, parent: 0, position: [0, 1, 0] });
  assert.throws(() => mapByStructure(huge, 'huge.glb'), /huge\.glb: .*more than 2000/);
});
