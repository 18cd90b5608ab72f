// Body shape: the torso as an elliptic cylinder about the hips-neck axis; a point inside it
// is found with its depth and the way out, and an arm hanging into a wide body is turned out
// of it about its shoulder, while an arm held clear is left alone.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Object3D, Quaternion, Vector3 } from 'three';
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

// Legs (issue 27): a stick figure standing on two legs, hip joints 0.2 apart, thighs and shins
// of 0.42 and 0.41 straight down; `pose(legs)` turns its bones (name: [axis, angle]).
function legFigure() {
  const root = new Object3D();
  const make = (name, parent, at) => { const o = new Object3D(); o.name = name; o.position.copy(at); parent.add(o); return o; };
  const hips = make('hips', root, new Vector3(0, 1, 0));
  const nodes = { hips, neck: make('neck', hips, new Vector3(0, 0.5, 0)) };
  for (const [side, x] of [['left', 0.1], ['right', -0.1]]) {
    nodes[`${side}UpperLeg`] = make(`${side}UpperLeg`, hips, new Vector3(x, -0.05, 0));
    nodes[`${side}LowerLeg`] = make(`${side}LowerLeg`, nodes[`${side}UpperLeg`], new Vector3(0, -0.42, 0));
    nodes[`${side}Foot`] = make(`${side}Foot`, nodes[`${side}LowerLeg`], new Vector3(0, -0.41, 0));
  }
  const pose = (turns = {}) => {
    for (const [k, o] of Object.entries(nodes)) {
      const t = turns[k];
      if (t) o.quaternion.setFromAxisAngle(t[0], t[1]); else o.quaternion.identity();
    }
    root.updateMatrixWorld(true);
  };
  const at = (n) => nodes[n].getWorldPosition(new Vector3());
  return { root, node: (n) => nodes[n] ?? null, pose, at };
}
const Z = new Vector3(0, 0, 1), X = new Vector3(1, 0, 0);
const legShape = { halfWidth: 0.15, halfDepth: 0.12, legGap: [[0.2, 0.2], [0.2, 0.2]],
  radius: { leftUpperLeg: 0.08, rightUpperLeg: 0.08, leftLowerLeg: 0.05, rightLowerLeg: 0.05 } };
// The left leg swung across (adducted 10 degrees): its ankle within 6 cm of the right one.
const crossed = { leftUpperLeg: [Z, -0.175] };

test('a leg swung across the other is turned back out about its hip; the planted foot stays', () => {
  const f = legFigure();
  const c = new BodyCollider(f.root, f.node, legShape);
  f.pose(); // standing: nothing to do
  c.apply();
  assert.equal(c.stats.legCorrected, 0);
  f.pose(crossed); // the left foot moved there, the right one stood still: the left is free
  const before = c.legDeepest().depth;
  assert.ok(before > 0.03, `depth ${before}`);
  const left = f.at('leftFoot'), right = f.at('rightFoot');
  c.apply();
  assert.equal(c.stats.legCorrected, 1);
  assert.ok(c.stats.legMaxBefore > 0.03 && c.stats.legMaxAfter < 0.002, `after ${c.stats.legMaxAfter}`);
  // The hips stayed, the left foot went back out (+x), the right foot barely moved.
  assert.ok(f.at('leftUpperLeg').distanceTo(new Vector3(0.1, 0.95, 0)) < 1e-9);
  assert.ok(f.at('rightUpperLeg').distanceTo(new Vector3(-0.1, 0.95, 0)) < 1e-9);
  assert.ok(f.at('leftFoot').x > left.x + 0.02, `left foot ${left.x} -> ${f.at('leftFoot').x}`);
  assert.ok(f.at('rightFoot').distanceTo(right) < 0.003, `right foot moved ${f.at('rightFoot').distanceTo(right)}`);
  assert.ok(c.stats.footMaxMoved < 0.003, `planted foot moved ${c.stats.footMaxMoved}`);
  assert.ok(c.stats.anyFootMaxMoved > 0.02);
});

test('both feet planted and level: the turn is shared by both legs, each about its own hip', () => {
  const f = legFigure();
  const c = new BodyCollider(f.root, f.node, legShape);
  // Both legs swung in by 6 degrees (knock-kneed): ankles 9 cm apart, at the same height.
  f.pose({ leftUpperLeg: [Z, -0.105], rightUpperLeg: [Z, 0.105] });
  const left = f.at('leftFoot'), right = f.at('rightFoot');
  c.apply(); // a first frame: no speeds yet, the feet are level
  assert.ok(c.stats.legMaxBefore > 0.005 && c.stats.legMaxAfter < 0.002, `${c.stats.legMaxBefore} -> ${c.stats.legMaxAfter}`);
  const dl = f.at('leftFoot').x - left.x, dr = right.x - f.at('rightFoot').x;
  assert.ok(dl > 0.002 && dr > 0.002 && Math.abs(dl - dr) < 0.3 * (dl + dr), `left +${dl}, right -${dr}`);
  assert.ok(f.at('leftUpperLeg').distanceTo(new Vector3(0.1, 0.95, 0)) < 1e-9);
});

test('legs apart are left alone; a thin pair of legs crossing less than its radii is too', () => {
  const f = legFigure();
  const c = new BodyCollider(f.root, f.node, legShape);
  f.pose({ leftUpperLeg: [Z, 0.2], rightUpperLeg: [Z, -0.1], leftLowerLeg: [X, 0.3] });
  const q = f.node('leftUpperLeg').quaternion.clone(), r = f.node('rightUpperLeg').quaternion.clone();
  c.apply();
  assert.equal(c.stats.legCorrected, 0);
  assert.equal(c.stats.legMaxBefore, 0);
  assert.ok(f.node('leftUpperLeg').quaternion.equals(q) && f.node('rightUpperLeg').quaternion.equals(r));
  const thin = new BodyCollider(f.root, f.node, { ...legShape, radius: { leftUpperLeg: 0.02, rightUpperLeg: 0.02, leftLowerLeg: 0.02, rightLowerLeg: 0.02 } });
  f.pose(crossed);
  thin.apply();
  assert.equal(thin.stats.legCorrected, 0);
  // The same legs, standing straight, with radii wider than the hips: held to the gap standing.
  const thick = new BodyCollider(f.root, f.node, { ...legShape, radius: { leftUpperLeg: 0.15, rightUpperLeg: 0.15, leftLowerLeg: 0.12, rightLowerLeg: 0.12 } });
  f.pose();
  thick.apply();
  assert.equal(thick.stats.legCorrected, 0);
});

test('a knee raised into a wide belly (the skirt) is lowered out of it about the hip', () => {
  const f = legFigure();
  const c = new BodyCollider(f.root, f.node, { ...legShape, halfWidth: 0.2, halfDepth: 0.2 });
  // The left thigh lifted forward, 10 degrees above the horizontal.
  f.pose({ leftUpperLeg: [X, -1.745] });
  const knee = f.at('leftLowerLeg');
  c.apply();
  assert.equal(c.stats.legSkirt, 1);
  assert.ok(c.stats.legMaxBefore > 0.02 && c.stats.legMaxAfter < 0.002, `${c.stats.legMaxBefore} -> ${c.stats.legMaxAfter}`);
  const now = f.at('leftLowerLeg');
  assert.ok(now.y < knee.y - 0.02 && now.z > 0.35, `knee ${knee.toArray()} -> ${now.toArray()}`);
  assert.ok(f.at('leftUpperLeg').distanceTo(new Vector3(0.1, 0.95, 0)) < 1e-9);
  // Standing, the same belly leaves the legs alone.
  f.pose();
  c.resetStats();
  c.apply();
  assert.equal(c.stats.legCorrected, 0);
});

// V8 allocates what it must: a number passed to or returned from a call it did not inline
// is boxed, a few bytes each (three.js' matrix decomposition when a limb is turned). What the
// collider must not do is make objects (vectors, arrays, closures, iterators) per frame or per
// tested point: 300 frames after a collection, no other collection, and a bound per frame
// that one object per tested point would break (arms and legs: 22 points, 40+ bytes each).
test('nothing is allocated per frame: no objects, only the numbers V8 boxes', async () => {
  const v8 = await import('node:v8');
  const vm = await import('node:vm');
  v8.setFlagsFromString('--expose-gc');
  const gc = vm.runInNewContext('gc');
  const f = legFigure();
  const arm = figure(true);
  f.node('hips').add(arm.node('leftUpperArm')); // the arm figure's arm on the leg figure's hips
  const node = (n) => f.node(n) ?? arm.node(n);
  const c = new BodyCollider(f.root, node, { ...legShape, halfWidth: 0.2, halfDepth: 0.14,
    radius: { ...legShape.radius, leftUpperArm: 0.05, leftLowerArm: 0.04 } });
  const crossing = new Quaternion().setFromAxisAngle(Z, -0.175), hanging = new Quaternion().setFromAxisAngle(Z, -Math.PI / 2);
  const none = new Quaternion();
  let legs = crossing, hand = hanging;
  const frame = () => {
    f.node('leftUpperLeg').quaternion.copy(legs);
    f.node('rightUpperLeg').quaternion.identity();
    arm.node('leftUpperArm').quaternion.copy(hand);
    c.apply();
  };
  const perFrame = (n) => {
    const newSpace = () => v8.getHeapSpaceStatistics().find((s) => s.space_name === 'new_space').space_used_size;
    gc();
    const profiler = new v8.GCProfiler();
    profiler.start();
    const before = newSpace();
    for (let i = 0; i < n; ++i) frame();
    const after = newSpace();
    assert.equal(profiler.stop().statistics.length, 0, 'a garbage collection ran: much was allocated');
    return (after - before) / n;
  };
  for (let i = 0; i < 5000; ++i) frame(); // optimized by now
  assert.ok(c.stats.corrected === c.stats.frames && c.stats.legCorrected === c.stats.frames);
  const corrected = perFrame(300);
  assert.ok(corrected < 2048, `${corrected.toFixed(0)} bytes a corrected frame`);
  legs = none; hand = none; // standing, the arm held out: nothing to correct (most frames)
  for (let i = 0; i < 5000; ++i) frame();
  const clear = perFrame(300);
  assert.ok(clear < 256, `${clear.toFixed(0)} bytes a frame with nothing to correct`);
});
