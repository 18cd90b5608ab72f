// A performer faces the audience: the camera turns slowly around the dancer to where its chest
// faces, so the visitor sees the dancer's front rather than its back after the dance has
// drifted round. Turning the camera costs the motion nothing (no foot slides, no seam); the
// floor and lights turn with it, which on the kiosk's plain stage shows little.
//
// The chest's heading is smoothed (it swings on beats and in a spin), and the camera follows it
// only while it lies more than `deadZone` off the camera's axis, at most `maxRate` a second and
// with time constant `tau`: a spin or a glance to one side is not chased, a dancer that has
// turned its back is met within a few seconds, and the view never whips round.
// No three.js here, so Node tests can run it.

export const FACING = { deadZone: (25 * Math.PI) / 180, tau: 2.5, maxRate: (35 * Math.PI) / 180, smooth: 0.8 };

// The angle a - b wrapped into (-pi, pi].
export const wrap = (a) => Math.atan2(Math.sin(a), Math.cos(a));

// The chest's heading (radians about +Y, 0 = facing +Z, the camera's side at azimuth 0) from a
// canonical pose: the hips, spine and chest rotations composed, applied to +Z.
export function chestHeading(rotations) {
  // q = hips * spine * chest (x, y, z, w at joints 0, 1, 2).
  let [x, y, z, w] = [rotations[0], rotations[1], rotations[2], rotations[3]];
  for (const j of [1, 2]) {
    const bx = rotations[4 * j], by = rotations[4 * j + 1], bz = rotations[4 * j + 2], bw = rotations[4 * j + 3];
    [x, y, z, w] = [w * bx + x * bw + y * bz - z * by, w * by - x * bz + y * bw + z * bx, w * bz + x * by - y * bx + z * bw, w * bw - x * bx - y * by - z * bz];
  }
  // q applied to (0, 0, 1): its x and z.
  const fx = 2 * (x * z + w * y), fz = 1 - 2 * (x * x + y * y);
  return Math.atan2(fx, fz);
}

export class Facing {
  constructor(options = {}) {
    this.o = { ...FACING, ...options };
    this.azimuth = 0;  // where the camera stands around the dancer
    this.heading = null;  // the chest's smoothed heading
  }
  // heading: the chest's heading this frame (radians); dt seconds. Returns the camera's azimuth.
  update(heading, dt) {
    if (!Number.isFinite(heading) || !(dt > 0)) return this.azimuth;
    if (this.heading === null) this.heading = heading;
    // Smoothed on the circle: time constant `smooth`.
    this.heading = wrap(this.heading + wrap(heading - this.heading) * (1 - Math.exp(-dt / this.o.smooth)));
    const off = wrap(this.heading - this.azimuth);
    const beyond = Math.abs(off) - this.o.deadZone;
    if (beyond > 0) {
      const step = Math.min(beyond * (1 - Math.exp(-dt / this.o.tau)), this.o.maxRate * dt);
      this.azimuth = wrap(this.azimuth + Math.sign(off) * step);
    }
    return this.azimuth;
  }
  // How far the chest faces from the camera (radians, 0..pi).
  offAxis(heading) { return Math.abs(wrap(heading - this.azimuth)); }
}
