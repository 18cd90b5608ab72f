// Body shape (issue 6): the avatar's own thickness keeps its arms out of its body. The dance
// is captured on slim performers; a wider avatar's hands would pass through its belly and its
// forearms through its sides. At load, the torso's cross-section (half width and half depth,
// an ellipse about the hips-neck axis) and each arm bone's radius are measured from the
// skinned mesh at rest. Every frame, after the pose is applied, points along each arm are
// tested against that ellipse widened by the arm's radius; an arm inside is turned about its
// shoulder until it is outside. Both depths, before and after, are kept for the HUD-less
// curious and the benchmark.
import { Quaternion, Vector3 } from 'three';

export const TORSO_JOINTS = ['hips', 'spine', 'chest', 'upperChest'];
export const ARM_CHAINS = [['leftUpperArm', 'leftLowerArm', 'leftHand'], ['rightUpperArm', 'rightLowerArm', 'rightHand']];
// Points along each arm bone that are tested (fractions from its start). The upper arm's first
// half is where it joins the body: not tested.
const UPPER_SAMPLES = [0.6, 0.8, 1.0];
const LOWER_SAMPLES = [0.25, 0.5, 0.75, 1.0];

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
  const r = radial.subVectors(p, frame.base);
  const a = r.dot(frame.axis);
  if (a < 0 || a > frame.length) return { depth: 0, push };
  r.addScaledVector(frame.axis, -a);
  const x = r.dot(frame.left), z = r.dot(frame.forward);
  const A = w + radius, B = d + radius;
  const e = Math.sqrt((x / A) ** 2 + (z / B) ** 2);
  if (e >= 1) return { depth: 0, push };
  if (e < 1e-6) { push.copy(frame.forward); return { depth: B, push }; }
  // Along the radial direction, the surface is at |r| / e.
  const len = r.length();
  push.copy(r).divideScalar(len);
  return { depth: len / e - len, push };
}

// The torso's and arms' sizes, from the skinned meshes of `root` at rest. `rawNode(name)`:
// the bone that skins the mesh for a canonical joint name (or null).
export function measureBody(root, rawNode) {
  root.updateMatrixWorld(true);
  const node = Object.fromEntries([...TORSO_JOINTS, 'neck', 'leftUpperLeg', 'rightUpperLeg', ...ARM_CHAINS.flat()]
    .map((n) => [n, rawNode(n)]));
  const pos = (n) => node[n]?.getWorldPosition(new Vector3());
  if (!node.hips || !node.neck || !node.leftUpperLeg || !node.rightUpperLeg) return null;
  const frame = torsoFrame(pos('hips'), pos('neck'), pos('leftUpperLeg'), pos('rightUpperLeg'));
  const jointOf = new Map(Object.entries(node).filter(([, b]) => b).map(([n, b]) => [b, n]));
  const torsoX = [], torsoZ = [];
  const limb = Object.fromEntries(ARM_CHAINS.flatMap(([u, l]) => [[u, []], [l, []]]));
  const segment = {};
  for (const [u, l, h] of ARM_CHAINS) {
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
  return { halfWidth, halfDepth: percentile(torsoZ, 0.8), radius, torsoVertices: torsoX.length };
}

// Keeps one avatar's arms out of its torso, frame by frame. `node(name)`: the node the rig
// poses for a canonical joint (its world position is the joint's); `shape`: measureBody()'s.
export class BodyCollider {
  constructor(root, node, shape, { widen = 1 } = {}) {
    this.root = root;
    this.shape = shape;
    this.widen = widen; // > 1: a wider body on the same skeleton (the benchmark's variants)
    this.n = Object.fromEntries([...TORSO_JOINTS, 'neck', 'leftUpperLeg', 'rightUpperLeg', ...ARM_CHAINS.flat()].map((k) => [k, node(k)]));
    this.frame = {};
    this.stats = { frames: 0, before: 0, after: 0, maxBefore: 0, maxAfter: 0, corrected: 0 };
    // Scratch values, reused every frame (nothing is allocated per frame here).
    this.tmp = { p: new Vector3(), s: new Vector3(), e: new Vector3(), h: new Vector3(), push: new Vector3(),
      q: new Quaternion(), w: new Quaternion(), pw: new Quaternion(), u: new Vector3(), t: new Vector3(),
      hips: new Vector3(), neck: new Vector3(), l: new Vector3(), r: new Vector3() };
    this.best = { depth: 0, side: 0, point: new Vector3(), push: new Vector3() };
  }

  // Tests points a..b at `fractions` for arm `side`, keeping the deepest in this.best.
  test(side, a, b, fractions, radius, w, d) {
    const t = this.tmp;
    for (const f of fractions) {
      t.p.lerpVectors(a, b, f);
      const { depth } = torsoDepth(t.p, this.frame, w, d, radius, t.push);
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
    const w = this.shape.halfWidth * this.widen, d = this.shape.halfDepth * this.widen;
    this.best.depth = 0;
    ARM_CHAINS.forEach(([u, l, h], side) => {
      if (!n[u] || !n[l] || !n[h]) return;
      n[u].getWorldPosition(t.s);
      n[l].getWorldPosition(t.e);
      n[h].getWorldPosition(t.h);
      this.test(side, t.s, t.e, UPPER_SAMPLES, this.shape.radius[u] ?? 0, w, d);
      this.test(side, t.e, t.h, LOWER_SAMPLES, this.shape.radius[l] ?? 0, w, d);
    });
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
  }
  resetStats() { this.stats = { frames: 0, before: 0, after: 0, maxBefore: 0, maxAfter: 0, corrected: 0 }; }
}
