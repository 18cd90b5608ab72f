// When the frames stop (a gathering's conductor died, an edge is being replaced, the network
// stalls), the avatar must not freeze. After `after` seconds without a new frame, the shown
// pose eases over `blend` seconds from the last streamed pose to a standing idle of its own
// (arms down, breathing, a slow weight shift), and eases back as soon as frames return.
import { JOINTS, slerpInto } from './pose-frame.js';
import { CANONICAL_JOINTS } from './bone-map.js';

const J = Object.fromEntries(CANONICAL_JOINTS.map((n, i) => [n, i]));
const setAxisAngle = (r, j, x, y, z, a) => {
  const s = Math.sin(a / 2);
  r[4 * j] = x * s; r[4 * j + 1] = y * s; r[4 * j + 2] = z * s; r[4 * j + 3] = Math.cos(a / 2);
};
const smoothstep = (u) => { const c = Math.min(1, Math.max(0, u)); return c * c * (3 - 2 * c); };

// The idle pose at time t (s): canonical T-pose rest with the upper arms lowered 72 degrees
// (about Z: left arm +X toward -Y, right arm -X toward -Y), a 0.25 Hz breath in the chest and a
// 0.12 Hz weight shift of the hips.
export function idlePose(t, out = { rotations: new Float32Array(JOINTS * 4), root: [0, 0.95, 0] }) {
  const r = out.rotations;
  for (let j = 0; j < JOINTS; ++j) setAxisAngle(r, j, 0, 0, 1, 0);
  const down = (72 * Math.PI) / 180;
  setAxisAngle(r, J.leftUpperArm, 0, 0, 1, -down);
  setAxisAngle(r, J.rightUpperArm, 0, 0, 1, down);
  setAxisAngle(r, J.chest, 1, 0, 0, 0.03 * Math.sin(2 * Math.PI * 0.25 * t));
  setAxisAngle(r, J.hips, 0, 0, 1, 0.015 * Math.sin(2 * Math.PI * 0.12 * t));
  return out;
}

export class StallIdle {
  constructor({ after = 0.5, blend = 1.0 } = {}) {
    this.after = after;
    this.blend = blend;
    // The last streamed pose, copied into buffers kept for the page's life (no allocation
    // per displayed frame).
    this.last = { rotations: new Float32Array(JOINTS * 4), root: [0, 0.95, 0] };
    this.haveLast = false;
    this.idle = idlePose(0);
    this.out = { rotations: new Float32Array(JOINTS * 4), root: [0, 0.95, 0], face: new Float32Array(6), frame: null };
    this.weight = 0; // 0: the stream, 1: the idle
  }

  // `pose`: what the frame buffer gives now (or null); `lastArrival`: local time (s) of the
  // newest frame; `now`: local time (s). Returns the pose to show.
  apply(pose, lastArrival, now) {
    const stalled = pose === null ? 1 : smoothstep((now - lastArrival - this.after) / this.blend);
    if (pose && stalled === 0) {
      this.last.rotations.set(pose.rotations);
      for (let k = 0; k < 3; ++k) this.last.root[k] = pose.root[k];
      this.haveLast = true;
      this.weight = 0;
      return pose;
    }
    const from = this.haveLast ? this.last : pose;
    if (!from) return null;
    this.weight = stalled;
    idlePose(now, this.idle);
    for (let j = 0; j < JOINTS; ++j) slerpInto(this.out.rotations, 4 * j, from.rotations, this.idle.rotations, stalled);
    // The dancer stays where it stopped on the floor and settles to standing height.
    this.out.root[0] = from.root[0];
    this.out.root[2] = from.root[2];
    this.out.root[1] = from.root[1] + (this.idle.root[1] - from.root[1]) * stalled;
    this.out.face.fill(0);
    this.out.frame = pose?.frame ?? null;
    return this.out;
  }

  get stalled() { return this.weight > 0; }
}
