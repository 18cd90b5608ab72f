// The whole dancer in the picture, on any screen and any avatar: raised hands and feet
// included, with a margin, while the dancer travels, without the view bobbing on beats.
//
// The dancer is a set of spheres: one at each joint the rig has (its world position), sized
// from the avatar's height (the head's reaches the top of the skull). The camera looks level
// at the followed point on the floor (follow-camera.js), from the azimuth facing.js turns it
// to, and stands far enough back that every sphere lies inside the picture less the margin,
// vertically and horizontally for the screen's aspect. The extent it frames is an envelope: it
// grows on the frame a limb needs more room (so nothing leaves the picture, ever) and shrinks
// back slowly (shrinkTau) toward the most room needed over the last `hold` seconds, so a
// beat's arm swing does not pump the zoom. It starts with room for raised hands.
// No three.js here: points are plain {x, y, z}, so Node tests can run it.

export const FRAMING = { margin: 0.06, shrinkTau: 4, hold: 3, raisedHands: 0.28, minDistance: 1.2 };

// Per joint, its sphere's radius as a share of the avatar's height: the body's half depth,
// a hand with its fingers, a foot.
const RADIUS = { head: 0.07, leftHand: 0.07, rightHand: 0.07, leftFoot: 0.05, rightFoot: 0.05, leftToes: 0.04, rightToes: 0.04 };
const BODY_RADIUS = 0.06;
export const radiusOf = (joint, height) => (RADIUS[joint] ?? BODY_RADIUS) * height;

export class Framer {
  // height: the avatar's standing height (m); headTop: how far the top of the skull lies above
  // the head joint at rest (m).
  constructor(height, headTop, options = {}) {
    this.o = { ...FRAMING, ...options };
    this.height = height;
    this.headTop = Math.max(0, headTop);
    // The envelope, relative to the followed point: top and bottom heights, half width, and
    // the nearest depth toward the camera.
    this.top = height * (1 + this.o.raisedHands);
    this.bottom = 0;
    this.half = 0.45 * height;
    this.front = 0.15 * height;
    this.buckets = Array.from({ length: Math.max(1, Math.ceil(this.o.hold)) }, () => new Array(4).fill(-Infinity));
    this.slot = 0;
    this.clock = 0;
    this.recent = new Array(4);
  }

  // points: [{ joint, x, y, z }] this frame; target: {x, z} the followed point; dt seconds;
  // azimuth: where the camera stands around the target (radians about +Y, 0 = on +Z looking
  // along -Z). Updates the envelope.
  update(points, target, dt, azimuth = 0) {
    const c = Math.cos(azimuth), s = Math.sin(azimuth);
    let top = -Infinity, bottom = Infinity, half = 0, front = 0;
    for (const p of points) {
      if (!Number.isFinite(p.x) || !Number.isFinite(p.y) || !Number.isFinite(p.z)) continue;
      const r = radiusOf(p.joint, this.height) + (p.joint === 'head' ? this.headTop : 0);
      top = Math.max(top, p.y + r);
      bottom = Math.min(bottom, p.y - (p.joint === 'head' ? radiusOf('head', this.height) : r));
      // In the camera's frame: across the picture, and toward the camera.
      const dx = p.x - target.x, dz = p.z - target.z;
      half = Math.max(half, Math.abs(dx * c - dz * s) + r);
      front = Math.max(front, dx * s + dz * c + r);
    }
    if (!Number.isFinite(top)) return;
    // The most room needed over the last `hold` seconds, in one-second buckets (no allocation).
    this.clock += Math.max(0, dt);
    const slot = Math.floor(this.clock) % this.buckets.length;
    if (slot !== this.slot) { this.buckets[slot].fill(-Infinity); this.slot = slot; }
    const b = this.buckets[slot];
    b[0] = Math.max(b[0], top), b[1] = Math.max(b[1], -Math.min(0, bottom)), b[2] = Math.max(b[2], half), b[3] = Math.max(b[3], front);
    const recent = this.recent.fill(-Infinity);
    for (const x of this.buckets) for (let i = 0; i < 4; ++i) recent[i] = Math.max(recent[i], x[i]);
    // Grow at once; shrink slowly toward that recent need (an arm raised on every beat keeps
    // the room it needs).
    const k = dt > 0 ? Math.exp(-dt / this.o.shrinkTau) : 1;
    const settle = (now, need, held) => (need > now ? need : held + (now - held) * k);
    this.top = settle(this.top, top, recent[0]);
    this.bottom = -settle(-this.bottom, -Math.min(0, bottom), recent[1]);
    this.half = settle(this.half, half, recent[2]);
    this.front = settle(this.front, front, recent[3]);
  }

  // Where the camera stands and looks, for a vertical field of view fovDeg and aspect
  // (width / height): { position: {x, y, z}, look: {x, y, z} }.
  camera(target, fovDeg, aspect, azimuth = 0) {
    const t = Math.tan((fovDeg * Math.PI) / 360) * (1 - this.o.margin);
    const halfHeight = (this.top - this.bottom) / 2, centre = (this.top + this.bottom) / 2;
    // A sphere nearer the camera than the followed point looks bigger: stand back by its depth too.
    const distance = Math.max(this.o.minDistance, halfHeight / t + this.front, this.half / (t * aspect) + this.front);
    return { position: { x: target.x + distance * Math.sin(azimuth), y: centre, z: target.z + distance * Math.cos(azimuth) },
      look: { x: target.x, y: centre, z: target.z }, distance };
  }
}

// Life size on a kiosk screen (?screen=65in): the camera distance at which the world shows at
// its real size, on the dancer's plane, on a screen of that diagonal showing the page at the
// viewport's aspect (width / height; a portrait kiosk's long side stands upright). The page
// takes the larger of it and the framing's distance: an avatar too big for the screen with
// its hands raised is shown whole, smaller than life. null for a diagonal that is not a
// positive number.
export function lifeSizeDistance(diagonalInches, viewportAspect, fovDeg) {
  if (!(diagonalInches > 0) || !(viewportAspect > 0) || !Number.isFinite(diagonalInches)) return null;
  const screenHeight = (diagonalInches * 0.0254) / Math.hypot(1, viewportAspect);
  return screenHeight / (2 * Math.tan((fovDeg * Math.PI) / 360));
}

// "65in", "165cm" or "1.65m" (a ?screen= value) as inches; null for anything else.
export function parseScreenSize(text) {
  const m = /^\s*(\d{1,4}(?:\.\d{1,3})?)\s*(in|cm|m)?\s*$/.exec(String(text ?? ''));
  if (!m) return null;
  const v = Number(m[1]) / ({ in: 1, cm: 2.54, m: 0.0254 }[m[2] ?? 'in']);
  return v >= 5 && v <= 400 ? v : null;
}

// How far the dancer's spheres reach in the picture of a level camera at `position` looking
// toward azimuth + pi (as Framer.camera places it): the largest |normalised device coordinate| of any
// sphere's edge, so 1 is the picture's edge and anything above it has left the picture.
export function reachInView(points, position, fovDeg, aspect, height, headTop = 0, azimuth = 0) {
  const t = Math.tan((fovDeg * Math.PI) / 360);
  const c = Math.cos(azimuth), s = Math.sin(azimuth);
  let worst = 0;
  for (const p of points) {
    const dx = p.x - position.x, dz = p.z - position.z;
    const d = -(dx * s + dz * c);  // depth along the view
    if (!(d > 0)) return Infinity;  // at or behind the camera
    const r = radiusOf(p.joint, height);
    const up = p.joint === 'head' ? r + headTop : r;
    const y = Math.max((p.y + up - position.y) / (d * t), (position.y - p.y + r) / (d * t));
    const x = (Math.abs(dx * c - dz * s) + r) / (d * t * aspect);
    worst = Math.max(worst, x, y);
  }
  return worst;
}
