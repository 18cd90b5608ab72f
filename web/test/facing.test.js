// The camera turns to meet a dancer that has turned its back, slowly, and does not chase a
// spin or a glance.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Facing, FACING, chestHeading, wrap } from '../src/facing.js';

const yaw = (a) => [0, Math.sin(a / 2), 0, Math.cos(a / 2)];
// A pose's rotations with the hips turned `hips` and the chest `chest` about +Y.
function pose(hips, chest = 0) {
  const r = new Float32Array(22 * 4);
  for (let j = 0; j < 22; ++j) r[4 * j + 3] = 1;
  r.set(yaw(hips), 0);
  r.set(yaw(chest), 8);
  return r;
}
const dt = 1 / 30;

test('the chest heading composes the hips, spine and chest turns', () => {
  assert.ok(Math.abs(chestHeading(pose(0))) < 1e-6);
  assert.ok(Math.abs(chestHeading(pose(Math.PI / 2)) - Math.PI / 2) < 1e-6);
  assert.ok(Math.abs(chestHeading(pose(0.5, 0.3)) - 0.8) < 1e-6);
  assert.ok(Math.abs(Math.abs(chestHeading(pose(Math.PI))) - Math.PI) < 1e-6);
  // A bow (about X) leaves the heading alone.
  const bow = pose(0);
  bow.set([Math.sin(0.3), 0, 0, Math.cos(0.3)], 0);
  assert.ok(Math.abs(chestHeading(bow)) < 1e-6);
});

test('a dancer that turns its back is met within a few seconds, never at more than maxRate', () => {
  const f = new Facing();
  let last = f.azimuth, fastest = 0, metAt = null;
  for (let t = 0; t < 15; t += dt) {
    const a = f.update(Math.PI - 0.1, dt);
    fastest = Math.max(fastest, Math.abs(wrap(a - last)) / dt);
    last = a;
    if (metAt === null && f.offAxis(Math.PI - 0.1) <= Math.PI / 3) metAt = t;
  }
  assert.ok(metAt !== null && metAt < 6, `faced within 60 degrees after ${metAt} s`);
  assert.ok(f.offAxis(Math.PI - 0.1) <= FACING.deadZone + 0.02, 'and ends within the dead zone');
  assert.ok(fastest <= FACING.maxRate + 1e-9, `turned at ${fastest} rad/s`);
});

test('a spin, a glance to one side and the sway of a beat are not chased', () => {
  const spin = new Facing();
  for (let t = 0; t < 3; t += dt) spin.update(t < 1 ? wrap(2 * Math.PI * t) : 0, dt);
  assert.ok(Math.abs(spin.azimuth) < 0.35, `a 1 s spin turned the camera ${spin.azimuth} rad`);
  const glance = new Facing();
  for (let t = 0; t < 10; t += dt) glance.update(t % 4 < 1 ? 0.6 : 0, dt);
  assert.ok(Math.abs(glance.azimuth) < 0.1, `glances turned it ${glance.azimuth} rad`);
  const sway = new Facing();
  for (let t = 0; t < 10; t += dt) sway.update(0.5 * Math.sin(2 * Math.PI * 2 * t), dt);
  assert.ok(Math.abs(sway.azimuth) < 0.05, `sway turned it ${sway.azimuth} rad`);
});

test('headings across +-pi are followed the short way, and junk is ignored', () => {
  const f = new Facing();
  for (let t = 0; t < 20; t += dt) f.update(wrap(Math.PI + 0.2 + 0.4 * Math.sin(t)), dt);
  assert.ok(f.offAxis(Math.PI + 0.2) < FACING.deadZone + 0.5);
  const a = f.azimuth;
  assert.equal(f.update(NaN, dt), a);
  assert.equal(f.update(1, 0), a);
});
