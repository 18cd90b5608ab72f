// The server's pose frame (libs/server/include/dancecraft/server/pose_frame.hpp): 416 bytes,
// little endian. parsePoseFrame() reads one; FrameBuffer keeps the last few and answers the
// pose at a render time between two of them, so a 60 Hz display shows 30 fps poses smoothly
// and a late frame (older than one already shown) is dropped.
export const POSE_FRAME_BYTES = 416;
export const POSE_FRAME_VERSION = 1;
export const JOINTS = 22;
export const FACE = 6;
export const ACTIVITIES = ['idle', 'dance', 'transition'];
export const MUSIC_TYPES = ['none', 'slow', 'fast'];

export function parsePoseFrame(buffer) {
  if (!(buffer instanceof ArrayBuffer) || buffer.byteLength !== POSE_FRAME_BYTES)
    throw new Error(`pose frame: expected ${POSE_FRAME_BYTES} bytes, got ${buffer?.byteLength}`);
  const v = new DataView(buffer);
  const magic = String.fromCharCode(v.getUint8(0), v.getUint8(1), v.getUint8(2), v.getUint8(3));
  if (magic !== 'DCF1') throw new Error('pose frame: bad magic');
  if (v.getUint8(4) !== POSE_FRAME_VERSION) throw new Error(`pose frame: version ${v.getUint8(4)}`);
  if (v.getUint8(5) !== JOINTS || v.getUint8(6) !== FACE) throw new Error('pose frame: unexpected sizes');
  const flags = v.getUint8(7);
  const rotations = new Float32Array(JOINTS * 4);
  for (let i = 0; i < JOINTS * 4; ++i) rotations[i] = v.getFloat32(40 + 4 * i, true);
  const face = new Float32Array(FACE);
  for (let i = 0; i < FACE; ++i) face[i] = v.getFloat32(392 + 4 * i, true);
  return {
    sequence: v.getUint32(8, true),
    time: v.getFloat64(12, true),
    activity: ACTIVITIES[flags & 3] ?? 'idle',
    musicType: MUSIC_TYPES[(flags >> 2) & 3] ?? 'none',
    tempo: v.getFloat32(20, true),
    energy: v.getFloat32(24, true),
    root: [v.getFloat32(28, true), v.getFloat32(32, true), v.getFloat32(36, true)],
    rotations, // x, y, z, w per joint
    face,
  };
}

// Quaternion `o..o+3` of `out` = slerp(a, b, t) (arrays of x, y, z, w quadruples).
export function slerpInto(out, o, a, b, t) {
  let ax = a[o], ay = a[o + 1], az = a[o + 2], aw = a[o + 3];
  let bx = b[o], by = b[o + 1], bz = b[o + 2], bw = b[o + 3];
  let dot = ax * bx + ay * by + az * bz + aw * bw;
  if (dot < 0) { bx = -bx; by = -by; bz = -bz; bw = -bw; dot = -dot; }
  let ka = 1 - t, kb = t;
  if (dot < 0.9995) {
    const th = Math.acos(Math.min(1, dot)), s = Math.sin(th);
    ka = Math.sin((1 - t) * th) / s;
    kb = Math.sin(t * th) / s;
  }
  const x = ka * ax + kb * bx, y = ka * ay + kb * by, z = ka * az + kb * bz, w = ka * aw + kb * bw;
  const n = Math.hypot(x, y, z, w) || 1;
  out[o] = x / n; out[o + 1] = y / n; out[o + 2] = z / n; out[o + 3] = w / n;
}

export class FrameBuffer {
  // `delay`: how far behind the newest frame the render time runs, in seconds (one to two
  // frame intervals absorbs network jitter).
  constructor(delay = 0.05) {
    this.delay = delay;
    this.frames = [];
    this.dropped = 0;
    this.restarts = 0;
    this.offset = null; // stream time - local clock, from the newest frame
    this.out = { rotations: new Float32Array(JOINTS * 4), root: [0, 0, 0], face: new Float32Array(FACE) };
  }
  push(frame, now) {
    let last = this.frames[this.frames.length - 1];
    // A stream that starts over (a conductor that came back restarts its clock) is followed
    // at once; only frames a little older than the newest are late ones.
    if (last && frame.time < last.time - 1.0) {
      this.frames = [];
      this.offset = null;
      ++this.restarts;
      last = undefined;
    }
    if (last && frame.time <= last.time) { ++this.dropped; return false; } // late or repeated
    this.frames.push(frame);
    if (this.frames.length > 8) this.frames.shift();
    const offset = frame.time - now;
    // Follow the stream clock, but never jump backwards by jitter: keep the largest offset
    // seen lately, decayed slowly.
    this.offset = this.offset === null ? offset : Math.max(offset, this.offset - 0.001);
    return true;
  }
  // The interpolated pose at local time `now` (seconds), or null before the first frame.
  sample(now) {
    const f = this.frames;
    if (f.length === 0) return null;
    const t = now + this.offset - this.delay;
    let i = f.length - 1;
    while (i > 0 && f[i - 1].time > t) --i;
    const a = f[Math.max(0, i - 1)], b = f[i];
    const span = b.time - a.time;
    const u = span > 0 ? Math.min(1, Math.max(0, (t - a.time) / span)) : 1;
    for (let j = 0; j < JOINTS; ++j) slerpInto(this.out.rotations, 4 * j, a.rotations, b.rotations, u);
    for (let k = 0; k < 3; ++k) this.out.root[k] = a.root[k] + (b.root[k] - a.root[k]) * u;
    for (let k = 0; k < FACE; ++k) this.out.face[k] = a.face[k] + (b.face[k] - a.face[k]) * u;
    this.out.frame = b;
    return this.out;
  }
}
