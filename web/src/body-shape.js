// Body shape (issue 6): the avatar's own thickness keeps its arms out of its body. The dance
// is captured on slim performers; a wider avatar's hands would pass through its belly and its
// forearms through its sides. At load, the torso's cross-section (half width and half depth,
// an ellipse about the hips-neck axis) and each arm bone's radius are measured from the
// skinned mesh at rest. Every frame, after the pose is applied, points along each arm are
// tested against that ellipse widened by the arm's radius; an arm inside is turned about its
// shoulder until it is outside. Both depths, before and after, are kept for the HUD-less
// curious and the benchmark.
// Legs (issue 27): each thigh's and shin's radius is measured the same way. Every frame, after
// the arms, points along each leg are tested against the other leg's thigh and shin (capsules:
// the sum of both radii, held to the legs' gap standing), and the thighs against the torso's
// skirt (the ellipse continued down over the pelvis, SKIRT_TOP); a leg inside is turned about
// its hip, away from the other leg, mostly the leg whose foot is free (higher, moving), so
// that a planted foot slides as little as it can.
import { Quaternion, Vector3 } from 'three';

export const TORSO_JOINTS = ['hips', 'spine', 'chest', 'upperChest'];
export const ARM_CHAINS = [['leftUpperArm', 'leftLowerArm', 'leftHand'], ['rightUpperArm', 'rightLowerArm', 'rightHand']];
// Points along each arm bone that are tested (fractions from its start). The upper arm's first
// half is where it joins the body: not tested.
const UPPER_SAMPLES = [0.6, 0.8, 1.0];
const LOWER_SAMPLES = [0.25, 0.5, 0.75, 1.0];
export const LEG_CHAINS = [['leftUpperLeg', 'leftLowerLeg', 'leftFoot'], ['rightUpperLeg', 'rightLowerLeg', 'rightFoot']];
// Points along each leg bone that are tested: the thigh's outer half (its upper half is where
// the legs meet the body and each other), the whole shin down to the ankle.
const LEG_SAMPLES = [[0.5, 0.75, 1.0], [0.25, 0.5, 0.75, 1.0]];
// The torso's skirt, for the thighs: the torso's ellipse, continued down from the hips bone to
// the hip joints, up to SKIRT_TOP of the way to the neck (belly and pelvis). A thigh's tested
// points are there only when it is lifted near or above the horizontal: a knee raised into a
// wide belly.
const SKIRT_TOP = 0.5;
// Which foot is planted: the lower one (feet whose heights differ by less than LEVEL of the
// leg's length are level) and the one that moved less since the last frame (feet that both
// moved less than STILL of the leg's length are both still).
const LEVEL = 0.05;
const STILL = 0.006;
// The most a leg is turned about its hip in a frame (radians).
const MAX_TURN = 0.35;

// p / (1 - p), p held within [0.02, 0.98].
const odds = (p) => { const c = Math.min(0.98, Math.max(0.02, p)); return c / (1 - c); };

const percentile = (values, p) => {
  if (!values.length) return 0;
  const v = Float64Array.from(values).sort();
  return v[Math.min(v.length - 1, Math.floor(p * v.length))];
};

// The torso's frame from world positions: base (hips), axis to the neck, left across the legs
// (or shoulders), forward = left x up.
export function torsoFrame(hips, neck, leftSide, rightSide, out = {}) {
  out.base = (out.base ?? new Vector3()).copy(hips);
  out.axis = (out.axis ?? new Vector3()).subVectors(neck, hips);
  out.length = out.axis.length();
  out.axis.divideScalar(out.length || 1);
  out.left = (out.left ?? new Vector3()).subVectors(leftSide, rightSide);
  out.left.addScaledVector(out.axis, -out.left.dot(out.axis)).normalize();
  out.forward = (out.forward ?? new Vector3()).crossVectors(out.left, out.axis);
  return out;
}

// How deep point p lies inside the torso (an elliptic cylinder about the frame's axis, half
// width w along left and half depth d along forward, each widened by `radius`, spanning the
// axis from base to neck), and the direction that leads out. Depth 0 outside.
const radial = new Vector3();
export function torsoDepth(p, frame, w, d, radius, push = new Vector3()) {
  ellipse.set([w, d, radius, 0, frame.length]);
  return { depth: ellipseDepth(p, frame, ellipse, push), push };
}
// The same, allocating nothing: the sizes in a Float64Array `e` (w, d, radius, and the span
// of the axis tested: from, to; the skirt's is another), the depth returned and in result[0].
const ellipse = new Float64Array(5);
const result = new Float64Array(1);
function ellipseDepth(p, frame, e, push) {
  result[0] = 0;
  const r = radial.subVectors(p, frame.base);
  const a = r.dot(frame.axis);
  if (a < e[3] || a > e[4]) return 0;
  r.addScaledVector(frame.axis, -a);
  const x = r.dot(frame.left), z = r.dot(frame.forward);
  const A = e[0] + e[2], B = e[1] + e[2];
  const k = Math.sqrt((x / A) ** 2 + (z / B) ** 2);
  if (k >= 1) return 0;
  if (k < 1e-6) { push.copy(frame.forward); result[0] = B; return B; }
  // Along the radial direction, the surface is at |r| / k.
  const len = r.length();
  push.copy(r).divideScalar(len);
  result[0] = len / k - len;
  return result[0];
}

// The point of segment a..b nearest p, into `out`.
const along = new Vector3();
export function closestOnSegment(p, a, b, out) {
  along.subVectors(b, a);
  const l2 = along.lengthSq();
  const t = l2 > 1e-12 ? Math.min(1, Math.max(0, out.subVectors(p, a).dot(along) / l2)) : 0;
  return out.copy(a).addScaledVector(along, t);
}
// The same in plain numbers, and p's distance to it into result[0]: called with objects only
// and answering in a Float64Array, so that V8 boxes no number where it does not inline it.
function nearestOnSegment(p, a, b, out) {
  const ux = b.x - a.x, uy = b.y - a.y, uz = b.z - a.z;
  const l2 = ux * ux + uy * uy + uz * uz;
  let t = l2 > 1e-12 ? ((p.x - a.x) * ux + (p.y - a.y) * uy + (p.z - a.z) * uz) / l2 : 0;
  t = t < 0 ? 0 : t > 1 ? 1 : t;
  const x = a.x + t * ux, y = a.y + t * uy, z = a.z + t * uz;
  out.x = x; out.y = y; out.z = z;
  result[0] = Math.sqrt((p.x - x) ** 2 + (p.y - y) ** 2 + (p.z - z) ** 2);
}

// The torso's and arms' sizes, from the skinned meshes of `root` at rest. `rawNode(name)`:
// the bone that skins the mesh for a canonical joint name (or null).
export function measureBody(root, rawNode) {
  root.updateMatrixWorld(true);
  const node = Object.fromEntries([...TORSO_JOINTS, 'neck', ...ARM_CHAINS.flat(), ...LEG_CHAINS.flat()]
    .map((n) => [n, rawNode(n)]));
  const pos = (n) => node[n]?.getWorldPosition(new Vector3());
  if (!node.hips || !node.neck || !node.leftUpperLeg || !node.rightUpperLeg) return null;
  const frame = torsoFrame(pos('hips'), pos('neck'), pos('leftUpperLeg'), pos('rightUpperLeg'));
  const jointOf = new Map(Object.entries(node).filter(([, b]) => b).map(([n, b]) => [b, n]));
  const torsoX = [], torsoZ = [];
  const limb = Object.fromEntries([...ARM_CHAINS, ...LEG_CHAINS].flatMap(([u, l]) => [[u, []], [l, []]]));
  const segment = {};
  for (const [u, l, h] of [...ARM_CHAINS, ...LEG_CHAINS]) {
    if (node[u] && node[l]) segment[u] = [pos(u), pos(l)];
    if (node[l] && node[h]) segment[l] = [pos(l), pos(h)];
  }
  const v = new Vector3(), r = new Vector3(), ab = new Vector3();
  root.traverse((mesh) => {
    if (!mesh.isSkinnedMesh || !mesh.geometry?.attributes?.position || !mesh.geometry.attributes.skinIndex) return;
    const { position, skinIndex, skinWeight } = mesh.geometry.attributes;
    const step = Math.max(1, Math.ceil(position.count / 20000));
    for (let i = 0; i < position.count; i += step) {
      let best = 0, bone = -1;
      for (let k = 0; k < skinIndex.itemSize; ++k) {
        const wk = skinWeight.getComponent(i, k);
        if (wk > best) { best = wk; bone = skinIndex.getComponent(i, k); }
      }
      const name = jointOf.get(mesh.skeleton?.bones[bone]);
      if (!name || best < 0.5) continue;
      mesh.getVertexPosition(i, v);
      v.applyMatrix4(mesh.matrixWorld);
      if (TORSO_JOINTS.includes(name)) {
        r.subVectors(v, frame.base);
        const a = r.dot(frame.axis);
        if (a < 0.15 * frame.length || a > 0.85 * frame.length) continue; // not where the hips and neck flare
        r.addScaledVector(frame.axis, -a);
        torsoX.push(Math.abs(r.dot(frame.left)));
        torsoZ.push(Math.abs(r.dot(frame.forward)));
      } else if (segment[name]) {
        const [s, e] = segment[name];
        ab.subVectors(e, s);
        const t = Math.min(1, Math.max(0, r.subVectors(v, s).dot(ab) / Math.max(1e-9, ab.lengthSq())));
        limb[name].push(r.copy(s).addScaledVector(ab, t).distanceTo(v));
      }
    }
  });
  if (torsoX.length < 20) return null; // no skinned torso to measure
  const radius = Object.fromEntries(Object.entries(limb).map(([n, d]) => [n, percentile(d, 0.6)]));
  // The arms hang from the torso's sides: a torso measured wider than its shoulders (a round
  // body, like a bunny's) is held to the shoulders' width, or no arm could ever be outside it.
  let halfWidth = percentile(torsoX, 0.8);
  for (const [u] of ARM_CHAINS) {
    if (!node[u]) continue;
    const side = Math.abs(r.subVectors(pos(u), frame.base).dot(frame.left));
    halfWidth = Math.min(halfWidth, Math.max(0.5 * halfWidth, side));
  }
  return { halfWidth, halfDepth: percentile(torsoZ, 0.8), radius, torsoVertices: torsoX.length, legGap: legGap(segment) };
}

// The legs' gap at rest, for each pair of bones (thigh 0, shin 1; the point's bone, then the
// other leg's): the nearest their tested points come to the other leg's bone, in the file's
// rest pose or with both legs straight down from the hips as the dance stands them (apart by
// the hip joints' distance). Standing, the legs may touch (thick thighs, feet together): what
// touches standing is the body's own, and no leg is pushed further apart than it stands.
// Null without both legs.
function legGap(segment) {
  if (!segment[LEG_CHAINS[0][0]] || !segment[LEG_CHAINS[1][0]]) return null;
  const hips = segment[LEG_CHAINS[0][0]][0].distanceTo(segment[LEG_CHAINS[1][0]][0]);
  const gap = [[hips, hips], [hips, hips]];
  const p = new Vector3(), q = new Vector3();
  for (let side = 0; side < 2; ++side) {
    for (let i = 0; i < 2; ++i) {
      const own = segment[LEG_CHAINS[side][i]];
      if (!own) return null;
      for (const f of LEG_SAMPLES[i]) {
        p.lerpVectors(own[0], own[1], f);
        for (let j = 0; j < 2; ++j) {
          const other = segment[LEG_CHAINS[1 - side][j]];
          if (!other) return null;
          gap[i][j] = Math.min(gap[i][j], closestOnSegment(p, other[0], other[1], q).distanceTo(p));
        }
      }
    }
  }
  return gap;
}

const newStats = () => ({ frames: 0, before: 0, after: 0, maxBefore: 0, maxAfter: 0, corrected: 0,
  // legs: depth before and after (leg in leg, or thigh in the skirt), frames with a leg inside
  // (legSkirt: of them, a thigh in the skirt), how far the correction moved the planted foot
  // (summed over the corrected frames, and the most) and any foot, the largest turn (radians)
  legCorrected: 0, legSkirt: 0, legBefore: 0, legAfter: 0, legMaxBefore: 0, legMaxAfter: 0,
  footMoved: 0, footMaxMoved: 0, anyFootMaxMoved: 0, legMaxTurn: 0 });

// Keeps one avatar's arms out of its torso and its legs out of each other, frame by frame.
// `node(name)`: the node the rig poses for a canonical joint (its world position is the
// joint's); `shape`: measureBody()'s; `follow`: called after a leg is turned, for rigs whose
// feet hang elsewhere than under the shin (GltfRig.follow()).
export class BodyCollider {
  constructor(root, node, shape, { widen = 1, follow = null } = {}) {
    this.root = root;
    this.shape = shape;
    this.widen = widen; // > 1: a wider body on the same skeleton (the benchmark's variants; legs thicker too)
    this.follow = follow;
    this.n = Object.fromEntries([...TORSO_JOINTS, 'neck', ...ARM_CHAINS.flat(), ...LEG_CHAINS.flat()].map((k) => [k, node(k)]));
    this.legs = !!shape?.legGap && LEG_CHAINS.flat().every((k) => this.n[k]);
    // The limbs' radii (2 * side + bone) and the legs' gaps (2 * bone + other bone) as plain
    // numbers: read by name every frame, each would be a number V8 boxes anew.
    this.legRadius = Float64Array.from(LEG_CHAINS.flatMap(([u, l]) => [shape?.radius?.[u] ?? 0, shape?.radius?.[l] ?? 0]));
    this.armRadius = Float64Array.from(ARM_CHAINS.flatMap(([u, l]) => [shape?.radius?.[u] ?? 0, shape?.radius?.[l] ?? 0]));
    this.legGap = Float64Array.from(this.legs ? shape.legGap.flat() : [0, 0, 0, 0]);
    this.frame = {};
    this.stats = newStats();
    // Scratch values, reused every frame (nothing is allocated per frame here).
    this.tmp = { p: new Vector3(), s: new Vector3(), e: new Vector3(), h: new Vector3(), push: new Vector3(),
      q: new Quaternion(), w: new Quaternion(), pw: new Quaternion(), u: new Vector3(), t: new Vector3(),
      hips: new Vector3(), neck: new Vector3(), l: new Vector3(), r: new Vector3() };
    this.best = { depth: 0, side: 0, point: new Vector3(), push: new Vector3() };
    this.ellipse = new Float64Array(5); // ellipseDepth()'s sizes
    // Legs: joints (hip, knee, ankle) of each leg, the deepest leg point and the other leg's
    // point it is nearest (not used for a thigh in the skirt), the feet before the correction
    // and in the last frame, the axes and angles of the turns.
    this.joint = LEG_CHAINS.map(() => [new Vector3(), new Vector3(), new Vector3()]);
    this.legHit = { depth: 0, side: 0, skirt: false, skirtDepth: 0, point: new Vector3(), other: new Vector3(), push: new Vector3() };
    this.feet = [new Vector3(), new Vector3()];
    this.lastFeet = [new Vector3(), new Vector3()]; // last frame's, before the correction
    this.speed = new Float64Array(2);
    this.seen = false;
    this.axis = [new Vector3(), new Vector3()];
    this.turned = new Float64Array(2);
    this.angle = new Float64Array(2);
    this.legLength = new Float64Array(2);
    this.lt = { p: new Vector3(), q: new Vector3(), push: new Vector3(), h: new Vector3(), u: new Vector3(), t: new Vector3(),
      q1: new Quaternion(), w: new Quaternion(), pw: new Quaternion() };
  }

  // Tests points a..b at `fractions` for arm `side`, keeping the deepest in this.best; the
  // torso's and the bone's sizes in this.ellipse.
  test(side, a, b, fractions) {
    const t = this.tmp, e = this.ellipse;
    for (let i = 0; i < fractions.length; ++i) {
      t.p.lerpVectors(a, b, fractions[i]);
      ellipseDepth(t.p, this.frame, e, t.push);
      const depth = result[0];
      if (depth > this.best.depth) {
        this.best.depth = depth;
        this.best.side = side;
        this.best.point.copy(t.p);
        this.best.push.copy(t.push);
      }
    }
  }

  // The deepest point of either arm inside the torso: { depth, side, point, push } (reused).
  deepest() {
    const n = this.n, t = this.tmp;
    torsoFrame(n.hips.getWorldPosition(t.hips), n.neck.getWorldPosition(t.neck), n.leftUpperLeg.getWorldPosition(t.l),
      n.rightUpperLeg.getWorldPosition(t.r), this.frame);
    const e = this.ellipse;
    e[0] = this.shape.halfWidth * this.widen; e[1] = this.shape.halfDepth * this.widen; e[3] = 0; e[4] = this.frame.length;
    this.best.depth = 0;
    for (let side = 0; side < ARM_CHAINS.length; ++side) { // (no closure, no iterator: nothing allocated)
      const u = ARM_CHAINS[side][0], l = ARM_CHAINS[side][1], h = ARM_CHAINS[side][2];
      if (!n[u] || !n[l] || !n[h]) continue;
      n[u].getWorldPosition(t.s);
      n[l].getWorldPosition(t.e);
      n[h].getWorldPosition(t.h);
      e[2] = this.armRadius[2 * side];
      this.test(side, t.s, t.e, UPPER_SAMPLES);
      e[2] = this.armRadius[2 * side + 1];
      this.test(side, t.e, t.h, LOWER_SAMPLES);
    }
    return this.best;
  }

  // Turns an arm about its shoulder so that `point` moves `depth` along `push`.
  turnArm(side, point, push, depth) {
    const t = this.tmp, bone = this.n[ARM_CHAINS[side][0]];
    bone.getWorldPosition(t.s);
    t.u.subVectors(point, t.s);
    t.t.copy(point).addScaledVector(push, depth * 1.05).sub(t.s);
    if (t.u.lengthSq() < 1e-10 || t.t.lengthSq() < 1e-10) return;
    t.q.setFromUnitVectors(t.u.normalize(), t.t.normalize()); // world rotation about the shoulder
    bone.getWorldQuaternion(t.w);
    if (bone.parent) bone.parent.getWorldQuaternion(t.pw); else t.pw.identity();
    bone.quaternion.copy(t.pw.invert().multiply(t.q.multiply(t.w)));
    bone.updateMatrixWorld(true);
  }

  // The deepest point of either leg inside the other leg or (a thigh) inside the skirt:
  // this.legHit { depth, side, skirt, skirtDepth, point, other, push } (reused; skirtDepth:
  // the deepest thigh point in the skirt). push: the way out for leg `side`, from the other
  // leg's nearest point `other` to `point` (or out of the skirt).
  legDeepest() {
    const n = this.n, t = this.lt, hit = this.legHit, shape = this.shape, k = this.widen;
    for (let side = 0; side < 2; ++side) for (let j = 0; j < 3; ++j) n[LEG_CHAINS[side][j]].getWorldPosition(this.joint[side][j]);
    torsoFrame(n.hips.getWorldPosition(t.h), n.neck.getWorldPosition(t.u), this.joint[0][0], this.joint[1][0], this.frame);
    // The skirt reaches down to the lower hip joint.
    const from = Math.min(0, t.u.subVectors(this.joint[0][0], this.frame.base).dot(this.frame.axis),
      t.t.subVectors(this.joint[1][0], this.frame.base).dot(this.frame.axis));
    const e = this.ellipse;
    e[0] = shape.halfWidth * k; e[1] = shape.halfDepth * k; e[3] = from; e[4] = SKIRT_TOP * this.frame.length;
    hit.depth = 0;
    hit.skirtDepth = 0;
    for (let side = 0; side < 2; ++side) {
      const own = this.joint[side], other = this.joint[1 - side];
      for (let i = 0; i < 2; ++i) {
        const r = this.legRadius[2 * side + i] * k;
        for (let m = 0; m < LEG_SAMPLES[i].length; ++m) {
          t.p.lerpVectors(own[i], own[i + 1], LEG_SAMPLES[i][m]);
          for (let j = 0; j < 2; ++j) {
            const reach = Math.min(r + this.legRadius[2 * (1 - side) + j] * k, this.legGap[2 * i + j]);
            nearestOnSegment(t.p, other[j], other[j + 1], t.q);
            const dist = result[0];
            if (reach - dist <= hit.depth) continue;
            hit.depth = reach - dist;
            hit.side = side;
            hit.skirt = false;
            hit.point.copy(t.p);
            hit.other.copy(t.q);
            // Through each other's axis: away from the other hip.
            if (dist > 1e-6) hit.push.subVectors(t.p, t.q).divideScalar(dist);
            else hit.push.subVectors(own[0], other[0]).normalize();
          }
          if (i > 0) continue;
          e[2] = r;
          ellipseDepth(t.p, this.frame, e, t.push);
          let depth = result[0];
          if (depth <= 0) continue;
          // The skirt is open below, where the legs leave it: a knee raised into the belly is
          // lowered (the belly stops the hip's bending) when that is the shorter way out.
          const up = t.u.subVectors(t.p, this.frame.base).dot(this.frame.axis) - from;
          if (up < depth) { depth = up; t.push.copy(this.frame.axis).negate(); }
          hit.skirtDepth = Math.max(hit.skirtDepth, depth);
          if (depth <= hit.depth) continue;
          hit.depth = depth;
          hit.side = side;
          hit.skirt = true;
          hit.point.copy(t.p);
          hit.push.copy(t.push);
        }
      }
    }
    return hit;
  }

  // How far a turn of leg `side` about its hip moves `point` along `dir`, per radian (into
  // result[0]), and the axis of that turn (into this.axis[side]): the part of dir across the
  // bone, times the point's distance from the hip.
  lever(side, point, dir) {
    const t = this.lt, axis = this.axis[side];
    result[0] = 0;
    this.n[LEG_CHAINS[side][0]].getWorldPosition(t.h);
    t.u.subVectors(point, t.h);
    const len = t.u.length();
    if (len < 1e-6) return;
    t.u.divideScalar(len);
    t.t.copy(dir).addScaledVector(t.u, -dir.dot(t.u)); // what of dir a turn can give
    const across = t.t.length();
    if (across < 1e-6) return;
    axis.crossVectors(t.u, t.t).divideScalar(across);
    result[0] = across * len;
  }

  // Turns leg `side` by this.angle[side] about this.axis[side] (lever()'s) through its hip.
  // (Numbers pass through Float64Arrays here and above: V8 boxes those passed to a call it
  // does not inline, and nothing is to be allocated per frame.)
  turnLeg(side) {
    const t = this.lt, bone = this.n[LEG_CHAINS[side][0]], angle = this.angle[side];
    this.turned[side] += angle;
    t.q1.setFromAxisAngle(this.axis[side], angle); // world rotation about the hip
    bone.getWorldQuaternion(t.w);
    if (bone.parent) bone.parent.getWorldQuaternion(t.pw); else t.pw.identity();
    bone.quaternion.copy(t.pw.invert().multiply(t.q1.multiply(t.w)));
    bone.updateMatrixWorld(true);
    this.follow?.();
  }

  // The legs apart and the thighs out of the skirt: the deepest point first, up to 8 times.
  // Leg in leg: the separation is shared between the legs to move their feet least: the
  // higher foot's leg takes it (its foot is in the air), both legs when both feet are about
  // level (both planted), each in proportion to the square of its leverage (separation per
  // distance its foot moves: a contact near a hip is for the other leg to clear). Each leg
  // turns at most MAX_TURN a frame. Returns the depth before; after is this.legHit.depth.
  fixLegs() {
    let hit = this.legDeepest();
    const before = hit.depth;
    const s = this.stats, j = this.joint, f = this.feet, t = this.lt, v = this.speed, last = this.lastFeet;
    // The feet before the correction, and how far each went since the last frame.
    for (let k = 0; k < 2; ++k) {
      f[k].copy(j[k][2]);
      v[k] = this.seen ? f[k].distanceTo(last[k]) : 0;
      last[k].copy(f[k]);
    }
    this.seen = true;
    if (before <= 1e-4) return before;
    if (hit.skirtDepth > 1e-4) ++s.legSkirt;
    this.turned[0] = this.turned[1] = 0;
    const leg = this.legLength;
    leg[0] = j[0][0].distanceTo(j[0][2]);
    leg[1] = j[1][0].distanceTo(j[1][2]);
    for (let i = 0; i < 8 && hit.depth > 1e-4; ++i) {
      const a = hit.side, b = 1 - a, depth = hit.depth;
      this.lever(a, hit.point, hit.push);
      const ga = result[0] / leg[a];
      let gb = 0, share = 1;
      if (!hit.skirt) {
        t.push.copy(hit.push).negate();
        this.lever(b, hit.other, t.push);
        gb = result[0] / leg[b];
        // How free leg a's foot is (1: in the air, 0: planted, the other one free): higher
        // than the other foot, and faster.
        const x = odds(0.5 + (j[a][2].y - j[b][2].y) / (2 * LEVEL * leg[a])) * odds(v[a] + v[b] > 1e-9 ? v[a] / (v[a] + v[b]) : 0.5);
        const free = Math.min(0.98, Math.max(0.02, x / (1 + x)));
        const wa = free * ga * ga, wb = (1 - free) * gb * gb;
        share = wa + wb > 0 ? wa / (wa + wb) : 0.5;
      }
      let moved = false;
      for (let k = 0; k < 2; ++k) {
        const side = k ? b : a, part = k ? 1 - share : share, g = k ? gb : ga;
        if (part <= 0 || g <= 0) continue;
        const angle = Math.min((1.05 * part * depth) / (g * leg[side]), MAX_TURN - this.turned[side]);
        if (angle <= 1e-6) continue;
        this.angle[side] = angle;
        this.turnLeg(side);
        moved = true;
      }
      if (!moved) break;
      hit = this.legDeepest();
    }
    // How far the feet went: the planted one (the one that moved less since the last frame;
    // both when both were still).
    const d0 = f[0].distanceTo(j[0][2]), d1 = f[1].distanceTo(j[1][2]);
    const planted = Math.max(v[0], v[1]) < STILL * leg[0] ? Math.max(d0, d1) : v[0] < v[1] ? d0 : d1;
    s.footMoved += planted;
    s.footMaxMoved = Math.max(s.footMaxMoved, planted);
    s.anyFootMaxMoved = Math.max(s.anyFootMaxMoved, d0, d1);
    s.legMaxTurn = Math.max(s.legMaxTurn, this.turned[0], this.turned[1]);
    return before;
  }

  // After the rig has applied a frame's pose: measure, correct, measure again.
  apply() {
    if (!this.shape) return;
    this.root.updateMatrixWorld(true);
    let hit = this.deepest();
    const before = hit.depth;
    for (let i = 0; i < 8 && hit.depth > 1e-4; ++i) {
      this.turnArm(hit.side, hit.point, hit.push, hit.depth);
      hit = this.deepest();
    }
    const s = this.stats;
    ++s.frames;
    s.before += before;
    s.after += hit.depth;
    s.maxBefore = Math.max(s.maxBefore, before);
    s.maxAfter = Math.max(s.maxAfter, hit.depth);
    if (before > 1e-4) ++s.corrected;
    if (!this.legs) return;
    const legBefore = this.fixLegs(), legAfter = legBefore > 1e-4 ? this.legHit.depth : legBefore;
    if (legBefore > 1e-4) ++s.legCorrected;
    s.legBefore += legBefore;
    s.legAfter += legAfter;
    s.legMaxBefore = Math.max(s.legMaxBefore, legBefore);
    s.legMaxAfter = Math.max(s.legMaxAfter, legAfter);
  }
  resetStats() { this.stats = newStats(); }
}
