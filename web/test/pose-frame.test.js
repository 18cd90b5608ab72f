// The pose frame parser against the documented layout, and the interpolation buffer.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { parsePoseFrame, FrameBuffer, POSE_FRAME_BYTES } from '../src/pose-frame.js';

function frame({ seq = 7, time = 1.5, root = [0.1, 0.95, -2], angle = 0 } = {}) {
  const b = new ArrayBuffer(POSE_FRAME_BYTES);
  const v = new DataView(b);
  'DCF1'.split('').forEach((c, i) => v.setUint8(i, c.charCodeAt(0)));
  v.setUint8(4, 1); v.setUint8(5, 22); v.setUint8(6, 6); v.setUint8(7, 1 | (2 << 2));
  v.setUint32(8, seq, true); v.setFloat64(12, time, true);
  v.setFloat32(20, 120, true); v.setFloat32(24, 0.5, true);
  root.forEach((x, i) => v.setFloat32(28 + 4 * i, x, true));
  for (let j = 0; j < 22; ++j) { // a rotation about Y by `angle`
    v.setFloat32(40 + 16 * j + 4, Math.sin(angle / 2), true);
    v.setFloat32(40 + 16 * j + 12, Math.cos(angle / 2), true);
  }
  v.setFloat32(392 + 20, 1, true); // blink
  return b;
}

test('parses the documented layout', () => {
  const f = parsePoseFrame(frame());
  assert.equal(f.sequence, 7);
  assert.equal(f.time, 1.5);
  assert.equal(f.activity, 'dance');
  assert.equal(f.musicType, 'fast');
  assert.equal(f.tempo, 120);
  assert.ok(Math.abs(f.root[1] - 0.95) < 1e-6);
  assert.equal(f.rotations[3], 1);
  assert.equal(f.face[5], 1);
});

test('refuses what is not a frame', () => {
  assert.throws(() => parsePoseFrame(new ArrayBuffer(10)), /416 bytes/);
  const b = frame(); new DataView(b).setUint8(0, 88);
  assert.throws(() => parsePoseFrame(b), /magic/);
});

test('interpolates between frames and drops late ones', () => {
  const buf = new FrameBuffer(0);
  buf.push(parsePoseFrame(frame({ seq: 1, time: 1.0, root: [0, 1, 0], angle: 0 })), 10.0);
  buf.push(parsePoseFrame(frame({ seq: 2, time: 1.1, root: [1, 1, 0], angle: 1 })), 10.1);
  assert.equal(buf.push(parsePoseFrame(frame({ seq: 0, time: 0.9 })), 10.1), false);
  assert.equal(buf.dropped, 1);
  const p = buf.sample(10.05); // halfway
  assert.ok(Math.abs(p.root[0] - 0.5) < 1e-6, p.root[0]);
  const halfAngle = 2 * Math.atan2(p.rotations[1], p.rotations[3]);
  assert.ok(Math.abs(halfAngle - 0.5) < 1e-5, halfAngle);
  assert.ok(Math.abs(buf.sample(20).root[0] - 1) < 1e-6); // holds the newest
});
