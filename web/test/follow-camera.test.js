// The kiosk camera keeps a travelling dancer in the picture and does not bob on beats.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { followDancer, FOLLOW } from '../src/follow-camera.js';

const dt = 1 / 60;

test('a dancer travelling 1 m/s sideways is never more than maxLag ahead of the camera', () => {
  const target = { x: 0, z: 0 };
  let worst = 0;
  for (let t = 0; t < 4; t += dt) {
    const hips = { x: 1.0 * t, z: 0.3 * t };
    followDancer(target, hips, dt);
    worst = Math.max(worst, Math.hypot(hips.x - target.x, hips.z - target.z));
  }
  assert.ok(worst <= FOLLOW.maxLag + 1e-9, `lag ${worst}`);
  // The old fixed 1.5 s lag would have trailed by 1.5 m at this speed.
  assert.ok(worst > 0.2, `it follows rather than sticks to the hips (${worst})`);
});

test('hips swaying 8 cm on 2 beats a second barely move the camera', () => {
  const target = { x: 0, z: 0 };
  let lo = Infinity, hi = -Infinity;
  for (let t = 0; t < 6; t += dt) {
    followDancer(target, { x: 0.08 * Math.sin(2 * Math.PI * 2 * t), z: 0 }, dt);
    if (t > 2) lo = Math.min(lo, target.x), hi = Math.max(hi, target.x);
  }
  assert.ok(hi - lo < 0.02, `camera swings ${(hi - lo).toFixed(3)} m`);
});

test('a dancer who stops is reached, and bad input leaves the camera where it is', () => {
  const target = { x: 0, z: 0 };
  for (let t = 0; t < 8; t += dt) followDancer(target, { x: 0.3, z: -0.2 }, dt);
  assert.ok(Math.hypot(target.x - 0.3, target.z + 0.2) < 0.01);
  for (const hips of [null, { x: NaN, z: 0 }, { x: 1, z: Infinity }]) followDancer(target, hips, dt);
  followDancer(target, { x: 5, z: 5 }, 0);
  followDancer(target, { x: 5, z: 5 }, NaN);
  assert.ok(Math.hypot(target.x - 0.3, target.z + 0.2) < 0.01);
});
