// Body shape: the torso as an elliptic cylinder about the hips-neck axis; a point inside it
// is found with its depth and the way out, and an arm hanging into a wide body is turned out
// of it about its shoulder, while an arm held clear is left alone.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Object3D, Vector3 } from 'three';
import { torsoFrame, torsoDepth, BodyCollider } from '../src/body-shape.js';

const frame = () => torsoFrame(new Vector3(0, 1, 0), new Vector3(0, 1.5, 0), new Vector3(0.1, 0.9, 0), new Vector3(-0.1, 0.9, 0));

test('the torso frame: up the spine, left across the legs, forward = left x up', () => {
  const f = frame();
  assert.ok(f.axis.distanceTo(new Vector3(0, 1, 0)) < 1e-9);
  assert.ok(f.left.distanceTo(new Vector3(1, 0, 0)) < 1e-9);
  assert.ok(f.forward.distanceTo(new Vector3(0, 0, 1)) < 1e-9);
  assert.equal(f.length, 0.5);
});

test('depth inside the ellipse widened by the limb radius, zero outside or past its ends', () => {
  const f = frame();
  // Half width 0.2, half depth 0.1, limb radius 0.05: the side surface is at x = 0.25.
  const side = torsoDepth(new Vector3(0.2, 1.2, 0), f, 0.2, 0.1, 0.05);
  assert.ok(Math.abs(side.depth - 0.05) < 1e-9);
  assert.ok(side.push.distanceTo(new Vector3(1, 0, 0)) < 1e-9);
  const front = torsoDepth(new Vector3(0, 1.2, 0.1), f, 0.2, 0.1, 0.05);
  assert.ok(Math.abs(front.depth - 0.05) < 1e-9);
  assert.ok(front.push.distanceTo(new Vector3(0, 0, 1)) < 1e-9);
  assert.equal(torsoDepth(new Vector3(0.3, 1.2, 0), f, 0.2, 0.1, 0.05).depth, 0);
  assert.equal(torsoDepth(new Vector3(0, 0.9, 0), f, 0.2, 0.1, 0.05).depth, 0); // below the hips
  assert.equal(torsoDepth(new Vector3(0, 1.6, 0), f, 0.2, 0.1, 0.05).depth, 0); // above the neck
});

// A stick figure: hips, neck, legs, and a left arm from a shoulder at x = 0.18.
function figure(armDown) {
  const root = new Object3D();
  const make = (name, parent, at) => { const o = new Object3D(); o.name = name; o.position.copy(at); parent.add(o); return o; };
  const hips = make('hips', root, new Vector3(0, 1, 0));
  const neck = make('neck', hips, new Vector3(0, 0.5, 0));
  const l = make('leftUpperLeg', hips, new Vector3(0.1, -0.1, 0));
  const r = make('rightUpperLeg', hips, new Vector3(-0.1, -0.1, 0));
  const upper = make('leftUpperArm', hips, new Vector3(0.18, 0.45, 0));
  // At rest the arm points along +X (a T-pose); hanging down, it is turned -90 degrees about Z.
  if (armDown) upper.quaternion.setFromAxisAngle(new Vector3(0, 0, 1), -Math.PI / 2);
  const lower = make('leftLowerArm', upper, new Vector3(0.28, 0, 0));
  const hand = make('leftHand', lower, new Vector3(0.25, 0, 0));
  const nodes = { hips, neck, leftUpperLeg: l, rightUpperLeg: r, leftUpperArm: upper, leftLowerArm: lower, leftHand: hand };
  root.updateMatrixWorld(true);
  return { root, node: (n) => nodes[n] ?? null, hand };
}
const wide = { halfWidth: 0.2, halfDepth: 0.14, radius: { leftUpperArm: 0.05, leftLowerArm: 0.04 } };

test('an arm hanging into a wide body is turned out of it about the shoulder', () => {
  const f = figure(true);
  const c = new BodyCollider(f.root, f.node, wide);
  const before = c.deepest();
  assert.ok(before.depth > 0.05, `depth ${before.depth}`);
  c.apply();
  assert.ok(c.stats.maxBefore > 0.05);
  assert.ok(c.stats.maxAfter < 0.002, `after ${c.stats.maxAfter}`);
  assert.equal(c.stats.corrected, 1);
  // The hand moved outwards (+x), the shoulder stayed.
  const hand = f.hand.getWorldPosition(new Vector3());
  assert.ok(hand.x > 0.2 + 0.04 - 0.005, `hand at x = ${hand.x}`);
  assert.ok(f.node('leftUpperArm').getWorldPosition(new Vector3()).distanceTo(new Vector3(0.18, 1.45, 0)) < 1e-9);
});

test('an arm held clear of the body is left alone, and a slim body needs nothing', () => {
  const t = figure(false);
  const before = t.node('leftUpperArm').quaternion.clone();
  const c = new BodyCollider(t.root, t.node, wide);
  c.apply();
  assert.equal(c.stats.maxBefore, 0);
  assert.ok(t.node('leftUpperArm').quaternion.equals(before));
  const down = figure(true);
  const slim = new BodyCollider(down.root, down.node, { halfWidth: 0.1, halfDepth: 0.08, radius: { leftUpperArm: 0.03, leftLowerArm: 0.03 } });
  const q = down.node('leftUpperArm').quaternion.clone();
  slim.apply();
  assert.equal(slim.stats.corrected, 0);
  assert.ok(down.node('leftUpperArm').quaternion.equals(q));
  // A wider variant of the same body: the arm that fitted no longer does.
  const wider = new BodyCollider(down.root, down.node, { halfWidth: 0.1, halfDepth: 0.08, radius: { leftUpperArm: 0.03, leftLowerArm: 0.03 } }, { widen: 1.8 });
  wider.apply();
  assert.equal(wider.stats.corrected, 1);
});
