// GltfRig (src/retarget.js) on a small rig built here, modelled facing +X with Blender-style
// dotted names, as three.js' GLTFLoader hands it over: names stripped of their dots.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Bone, Group, PropertyBinding, Quaternion, Vector3 } from 'three';
import { GltfRig, forearmRoll } from '../src/retarget.js';
import { CANONICAL_JOINTS } from '../src/bone-map.js';

// name, parent, world position at rest (facing +X: the figure's left is -Z).
const RIG = [
  ['Hips', null, [0, 1.0, 0]], ['Spine', 'Hips', [0, 1.15, 0]], ['Chest', 'Spine', [0, 1.35, 0]],
  ['Neck', 'Chest', [0, 1.55, 0]], ['Head', 'Neck', [0, 1.65, 0]],
  ['UpperArm.L', 'Chest', [0, 1.5, -0.2]], ['LowerArm.L', 'UpperArm.L', [0, 1.5, -0.45]], ['Hand.L', 'LowerArm.L', [0, 1.5, -0.7]],
  ['UpperArm.R', 'Chest', [0, 1.5, 0.2]], ['LowerArm.R', 'UpperArm.R', [0, 1.5, 0.45]], ['Hand.R', 'LowerArm.R', [0, 1.5, 0.7]],
  ['UpperLeg.L', 'Hips', [0, 0.95, -0.1]], ['LowerLeg.L', 'UpperLeg.L', [0, 0.5, -0.1]], ['Foot.L', 'LowerLeg.L', [0, 0.07, -0.1]],
  ['UpperLeg.R', 'Hips', [0, 0.95, 0.1]], ['LowerLeg.R', 'UpperLeg.R', [0, 0.5, 0.1]], ['Foot.R', 'LowerLeg.R', [0, 0.07, 0.1]],
];

// The same figure in an A-pose: the arms hang 45 degrees, each hand with a tip bone along it.
function aPose() {
  const rig = RIG.map(([n, p, at]) => [n, p, [...at]]);
  for (const side of [-1, 1]) {
    const s = side < 0 ? 'L' : 'R';
    const arm = (d) => [0, 1.5 - d * Math.SQRT1_2, side * (0.2 + d * Math.SQRT1_2)];
    rig.find((r) => r[0] === `LowerArm.${s}`)[2] = arm(0.25);
    rig.find((r) => r[0] === `Hand.${s}`)[2] = arm(0.5);
    rig.push([`HandTip.${s}`, `Hand.${s}`, arm(0.6)]);
  }
  return rig;
}

function build(rig = RIG) {
  const root = new Group();
  const bones = new Map(), file = new Map();
  for (const [name, parent, at] of rig) {
    const b = new Bone();
    b.name = PropertyBinding.sanitizeNodeName(name); // "UpperArm.L" -> "UpperArmL", as GLTFLoader does
    file.set(b, name);
    const p = parent ? bones.get(parent) : root;
    const pw = parent ? rig.find((r) => r[0] === parent)[2] : [0, 0, 0];
    b.position.set(at[0] - pw[0], at[1] - pw[1], at[2] - pw[2]);
    p.add(b);
    bones.set(name, b);
  }
  root.updateMatrixWorld(true);
  return { root, bones, fileName: (o) => file.get(o) ?? o.name };
}

const rest = { rotations: new Float32Array(CANONICAL_JOINTS.length * 4).map((_, i) => (i % 4 === 3 ? 1 : 0)), root: [0, 0.95, 0] };

test('three.js names lose their dots: the rig is read by the names the file gave', () => {
  const { root } = build();
  assert.throws(() => new GltfRig(root, 'dotted.glb'), /dotted\.glb: not a humanoid rig/);
  const { root: again, fileName } = build();
  const rig = new GltfRig(again, 'dotted.glb', fileName);
  assert.equal(rig.node('leftUpperArm').name, 'UpperArmL');
});

test('a figure modelled facing +X dances facing +Z, chest and all', () => {
  const { root, bones, fileName } = build();
  const rig = new GltfRig(root, 'dotted.glb', fileName);
  rig.apply(rest);
  root.updateMatrixWorld(true);
  const at = (n) => bones.get(n).getWorldPosition(new Vector3());
  // The canonical rest pose faces +Z with its left on +X: the left hand and thigh go there.
  assert.ok(at('Hand.L').x > at('Hips').x + 0.3, `left hand at ${at('Hand.L').toArray()}`);
  assert.ok(at('UpperLeg.L').x > at('UpperLeg.R').x, 'left thigh on +X');
  // The chest turned with the hips: its modelled forward (+X) now points along +Z.
  for (const n of ['Hips', 'Chest', 'Head']) {
    const forward = new Vector3(1, 0, 0).applyQuaternion(bones.get(n).getWorldQuaternion(new Bone().quaternion));
    assert.ok(forward.z > 0.99, `${n} faces ${forward.toArray().map((v) => v.toFixed(2))}`);
  }
});

test('an A-posed hand keeps its line with the forearm in the T-pose', () => {
  const { root, bones, fileName } = build(aPose());
  new GltfRig(root, 'apose.glb', fileName).apply(rest);
  root.updateMatrixWorld(true);
  const at = (n) => bones.get(n).getWorldPosition(new Vector3());
  for (const s of ['L', 'R']) {
    const forearm = at(`Hand.${s}`).sub(at(`LowerArm.${s}`)).normalize();
    const hand = at(`HandTip.${s}`).sub(at(`Hand.${s}`)).normalize();
    assert.ok(Math.abs(forearm.y) < 0.01, `forearm ${s} is level in the T-pose: ${forearm.toArray()}`);
    assert.ok(hand.dot(forearm) > 0.999, `hand ${s} bends off the forearm: ${hand.toArray()}`);
  }
});

test('a chest standing for the upper chest too turns as the upper chest', () => {
  // RIG has no UpperChest: its arms hang from Chest. Turn the canonical upper chest alone.
  const { root, bones, fileName } = build();
  const pose = { rotations: Float32Array.from(rest.rotations), root: rest.root };
  new Quaternion().setFromAxisAngle(new Vector3(0, 1, 0), 0.6).toArray(pose.rotations, 4 * CANONICAL_JOINTS.indexOf('upperChest'));
  new GltfRig(root, 'dotted.glb', fileName).apply(pose);
  root.updateMatrixWorld(true);
  const at = (n) => bones.get(n).getWorldPosition(new Vector3());
  const across = at('UpperArm.L').sub(at('UpperArm.R')).normalize();
  const want = new Vector3(1, 0, 0).applyAxisAngle(new Vector3(0, 1, 0), 0.6);
  assert.ok(across.dot(want) > 0.999, `shoulders ${across.toArray()} against ${want.toArray()}`);
  // The hips and legs stay put.
  assert.ok(Math.abs(at('UpperLeg.L').sub(at('UpperLeg.R')).normalize().x - 1) < 1e-6);
});

test("a hand's roll about the forearm is shared with the forearm, the hand ending where the dance put it", () => {
  const { root, bones, fileName } = build();
  const rig = new GltfRig(root, 'dotted.glb', fileName);
  rig.apply(rest);
  root.updateMatrixWorld(true);
  const world = (n) => bones.get(n).getWorldQuaternion(new Quaternion());
  const restHand = world('Hand.L'), restForearm = world('LowerArm.L'), restRight = world('LowerArm.R'), restAt = bones.get('Hand.L').getWorldPosition(new Vector3());
  const roll = 80 * Math.PI / 180;
  const pose = { rotations: rest.rotations.slice(), root: rest.root };
  const j = CANONICAL_JOINTS.indexOf('leftHand');
  pose.rotations.set([Math.sin(roll / 2), 0, 0, Math.cos(roll / 2)], 4 * j); // roll about the forearm (canonical +X)
  rig.apply(pose);
  root.updateMatrixWorld(true);
  // Each turned about the arm's line (the left arm runs along +X once the figure faces +Z).
  const turn = (now, before) => now.clone().multiply(before.clone().invert());
  const angleAbout = (qt, axis) => 2 * Math.atan2(new Vector3(qt.x, qt.y, qt.z).dot(axis), qt.w);
  const axis = new Vector3(1, 0, 0);
  const hand = turn(world('Hand.L'), restHand), forearm = turn(world('LowerArm.L'), restForearm);
  assert.ok(Math.abs(angleAbout(hand, axis) - roll) < 1e-3, `hand rolled ${angleAbout(hand, axis)}`);
  assert.ok(Math.abs(angleAbout(forearm, axis) - roll / 2) < 1e-3, `forearm rolled ${angleAbout(forearm, axis)}`);
  assert.ok(Math.abs(hand.w ** 2 + (hand.x ** 2) - 1) < 1e-6 && Math.abs(forearm.w ** 2 + forearm.x ** 2 - 1) < 1e-6, 'about the arm only');
  assert.ok(bones.get('Hand.L').getWorldPosition(new Vector3()).distanceTo(restAt) < 1e-6, 'the wrist stays put');
  // The other arm, not rolled, is left alone.
  assert.ok(world('LowerArm.R').angleTo(restRight) < 1e-6, 'the right forearm rolled with no hand roll');
});

test('only the roll of a hand reaches the forearm, never its bend', () => {
  const out = new Quaternion();
  const bend = new Quaternion().setFromAxisAngle(new Vector3(0, 0, 1), 0.9);
  forearmRoll(bend, out);
  assert.ok(Math.abs(out.w - 1) < 1e-9, `a wrist bend gave ${out.toArray()}`);
  const both = new Quaternion().setFromAxisAngle(new Vector3(1, 0, 0), 1.2).multiply(bend);
  forearmRoll(both, out);
  assert.ok(Math.abs(2 * Math.atan2(out.x, out.w) - 0.6) < 1e-6, `roll then bend gave ${out.toArray()}`);
});
