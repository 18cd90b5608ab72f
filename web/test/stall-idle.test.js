// When frames stop, the shown pose eases from the last streamed pose to an idle of its own and
// keeps moving (never frozen); when frames return it is the stream's again. A stream that
// starts over (a conductor that came back) is followed at once.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { StallIdle, idlePose } from '../src/stall-idle.js';
import { FrameBuffer, JOINTS } from '../src/pose-frame.js';

const streamed = (angle) => {
  const rotations = new Float32Array(JOINTS * 4);
  for (let j = 0; j < JOINTS; ++j) rotations[4 * j + 3] = 1;
  rotations[4 * 7 + 2] = Math.sin(angle / 2); // leftUpperArm about Z
  rotations[4 * 7 + 3] = Math.cos(angle / 2);
  return { rotations, root: [0.4, 1.0, -0.2], face: new Float32Array(6), frame: { time: 1 } };
};
const angleOf = (r, j) => 2 * Math.acos(Math.min(1, Math.abs(r[4 * j + 3])));

test('the stream passes through while frames arrive, then eases to a breathing idle', () => {
  const s = new StallIdle({ after: 0.5, blend: 1.0 });
  const live = streamed(0.3);
  assert.equal(s.apply(live, 10.0, 10.2), live, 'frames are fresh: the stream itself');
  assert.equal(s.stalled, false);
  const half = s.apply(live, 10.0, 11.0); // 0.5 s into the 1 s blend
  assert.ok(s.stalled);
  const a = angleOf(half.rotations, 7);
  assert.ok(a > 0.3 && a < 72 * Math.PI / 180, `half way between the stream and the idle (${a})`);
  const idle = s.apply(live, 10.0, 12.0);
  assert.ok(Math.abs(angleOf(idle.rotations, 7) - 72 * Math.PI / 180) < 0.03, 'arms down once settled');
  assert.deepEqual([idle.root[0], idle.root[2]], [0.4, -0.2], 'stays where it stopped');
  assert.ok(Math.abs(idle.root[1] - 0.95) < 1e-6, 'standing height');
  const chestA = Array.from(s.apply(live, 10.0, 13.0).rotations.slice(8, 12));
  const chestB = Array.from(s.apply(live, 10.0, 15.0).rotations.slice(8, 12));
  assert.notDeepEqual(chestA, chestB, 'the idle breathes: not frozen');
  const back = streamed(0.1);
  assert.equal(s.apply(back, 20.0, 20.01), back, 'frames again: the stream again');
  assert.equal(s.stalled, false);
});

test('the idle pose keeps every quaternion unit length', () => {
  for (const t of [0, 1.3, 7.7]) {
    const r = idlePose(t).rotations;
    for (let j = 0; j < JOINTS; ++j)
      assert.ok(Math.abs(Math.hypot(r[4 * j], r[4 * j + 1], r[4 * j + 2], r[4 * j + 3]) - 1) < 1e-6);
  }
});

test('a stream that starts over is followed, a slightly late frame is dropped', () => {
  const b = new FrameBuffer(0.05);
  const f = (time) => ({ ...streamed(0), time, sequence: Math.round(time * 30) });
  assert.ok(b.push(f(100.0), 1));
  assert.ok(b.push(f(100.1), 1.1));
  assert.equal(b.push(f(100.05), 1.15), false, 'late by 50 ms: dropped');
  assert.ok(b.push(f(0.0), 1.2), 'a restarted conductor (time from 0) is taken');
  assert.equal(b.restarts, 1);
  assert.ok(b.push(f(0.0333), 1.23));
});
