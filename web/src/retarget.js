// Poses on the canonical skeleton (VRM humanoid joints, T-pose rest with identity rotations,
// Y up, facing +Z, hips 0.95 m high) onto an avatar.
//  - VRM: its normalized humanoid bones share that convention, so a local rotation is set as
//    is (mirrored about the vertical for VRM 0.x, which faces -Z and is turned by rotateVRM0).
//  - Other GLB rigs: each mapped bone's world rotation becomes G * A * R, with G the canonical
//    joint's world rotation, R the bone's rest world rotation and A the turn of the whole body
//    (the hips' frame) followed by the swing of the bone's rest direction onto the canonical
//    one (so A-pose, arms-down and +X-facing rigs dance like T-posed ones facing +Z); the
//    local rotation follows from the parent's new world rotation.
import { Quaternion, Vector3, Matrix4, Box3 } from 'three';
import { CANONICAL_JOINTS, CANONICAL_PARENTS } from './bone-map.js';
import { mapRig } from './rig-structure.js';

export const CANONICAL_HIPS_HEIGHT = 0.95;
const CHILD = { hips: 'spine', spine: 'chest', chest: 'upperChest', upperChest: 'neck', neck: 'head',
  leftShoulder: 'leftUpperArm', leftUpperArm: 'leftLowerArm', leftLowerArm: 'leftHand',
  rightShoulder: 'rightUpperArm', rightUpperArm: 'rightLowerArm', rightLowerArm: 'rightHand',
  leftUpperLeg: 'leftLowerLeg', leftLowerLeg: 'leftFoot', leftFoot: 'leftToes',
  rightUpperLeg: 'rightLowerLeg', rightLowerLeg: 'rightFoot', rightFoot: 'rightToes' };

// Rest offsets of the canonical joints in their parents (libs/motion/src/canonical.cpp), for
// the rest direction between a joint and one further down its chain.
export const OFFSET = {
  hips: [0, 0.95, 0], spine: [0, 0.1, 0], chest: [0, 0.12, 0], upperChest: [0, 0.12, 0], neck: [0, 0.13, 0], head: [0, 0.1, 0],
  leftShoulder: [0.03, 0.09, 0], leftUpperArm: [0.15, 0, 0], leftLowerArm: [0.28, 0, 0], leftHand: [0.25, 0, 0],
  rightShoulder: [-0.03, 0.09, 0], rightUpperArm: [-0.15, 0, 0], rightLowerArm: [-0.28, 0, 0], rightHand: [-0.25, 0, 0],
  leftUpperLeg: [0.09, -0.05, 0], leftLowerLeg: [0, -0.42, 0], leftFoot: [0, -0.41, 0], leftToes: [0, -0.05, 0.13],
  rightUpperLeg: [-0.09, -0.05, 0], rightLowerLeg: [0, -0.42, 0], rightFoot: [0, -0.41, 0], rightToes: [0, -0.05, 0.13],
};
const canonicalAt = (name) => {
  const v = new Vector3();
  for (let j = CANONICAL_JOINTS.indexOf(name); j >= 0; j = CANONICAL_PARENTS[j]) v.add(new Vector3(...OFFSET[CANONICAL_JOINTS[j]]));
  return v;
};
// Below this distance two joints are one point (Godette's spine sits on its hips).
const SAME_POINT = 1e-4;

const q = (r, j) => new Quaternion(r[4 * j], r[4 * j + 1], r[4 * j + 2], r[4 * j + 3]);

// The forearm's share of the hand's roll. The library carries pronation as the hand's roll
// about the forearm (docs/motion.md, twist); left all at the wrist, the skin there pinches, as
// a twisted sleeve would. Half of it goes to the forearm, whose own bone only rolls (its hinge
// and the hand's world rotation stay where the dance put them).
export const FOREARM_ROLL_SHARE = 0.5;
const FOREARMS = ['leftLowerArm', 'rightLowerArm'].map((n) => [CANONICAL_JOINTS.indexOf(n), CANONICAL_JOINTS.indexOf(n) + 1]);

// Writes into `out` the forearm's share of hand rotation `hand` (a local rotation under the
// forearm, whose bone runs along X), a roll about X; returns `out`.
export function forearmRoll(hand, out, share = FOREARM_ROLL_SHARE) {
  const w = hand.w, x = hand.x, n = Math.hypot(w, x);
  if (n < 1e-6) return out.set(0, 0, 0, 1); // a half-turn swing: no roll to speak of
  const half = share * Math.atan2(x / n, w / n); // the twist's angle is twice this over share
  return out.set(Math.sin(half), 0, 0, Math.cos(half));
}

export class VrmRig {
  constructor(vrm) {
    this.vrm = vrm;
    this.mirror = vrm.meta?.metaVersion === '0';
    this.bones = CANONICAL_JOINTS.map((n) => vrm.humanoid.getNormalizedBoneNode(n));
    const hips = this.bones[0];
    this.hipsRest = hips.position.clone();
    this.scale = this.hipsRest.y / CANONICAL_HIPS_HEIGHT;
    this.tmp = new Quaternion();
    this.roll = new Quaternion();
  }
  apply(pose) {
    const r = pose.rotations;
    for (let j = 0; j < this.bones.length; ++j) {
      const b = this.bones[j];
      if (!b) continue;
      const s = this.mirror ? -1 : 1;
      b.quaternion.set(s * r[4 * j], r[4 * j + 1], s * r[4 * j + 2], r[4 * j + 3]);
    }
    // The forearm takes its share of the hand's roll, the hand gives it back: the hand ends
    // where it was. Mirroring (VRM 0.x) keeps X, the roll's axis, so it commutes.
    for (const [lower, hand] of FOREARMS) {
      const l = this.bones[lower], h = this.bones[hand];
      if (!l || !h) continue;
      forearmRoll(h.quaternion, this.roll);
      l.quaternion.multiply(this.roll);
      h.quaternion.premultiply(this.roll.invert());
    }
    const s = this.mirror ? -1 : 1;
    this.bones[0].position.set(s * pose.root[0] * this.scale, pose.root[1] * this.scale, s * pose.root[2] * this.scale);
  }
  face(weights, names) {
    const em = this.vrm.expressionManager;
    if (!em) return;
    names.forEach((n, i) => { if (em.getExpression(n)) em.setValue(n, weights[i]); });
  }
  update(dt) { this.vrm.update(dt); }
  hipsWorld() { return this.vrm.humanoid.getRawBoneNode('hips')?.getWorldPosition(new Vector3()); }
  // The node apply() poses for a canonical joint, and the bone that skins the mesh for it.
  node(name) { return this.vrm.humanoid.getNormalizedBoneNode(name) ?? null; }
  rawNode(name) { return this.vrm.humanoid.getRawBoneNode(name) ?? null; }
}

// The skeleton as rig-structure.js reads it: each named bone's nearest named bone above it, its
// rest world position, and whether any vertex of the avatar's skinned meshes (or a rigid mesh
// it carries) follows it: IK targets and control bones move nothing.
function skeletonOf(root, byName) {
  const weighted = new Set();
  let skinned = false;
  root.traverse((o) => {
    if (o.isMesh && !o.isSkinnedMesh) {
      // A rigid part carried by a bone (the monk's head mesh, the VRM robot's boxes) counts too.
      let p = o.parent;
      while (p && !(p.isBone || p.type === 'Bone')) p = p.parent;
      if (p) weighted.add(p);
      return;
    }
    if (!o.isSkinnedMesh || !o.skeleton) return;
    const index = o.geometry?.attributes?.skinIndex, weight = o.geometry?.attributes?.skinWeight;
    if (!index || !weight) return;
    skinned = true;
    const bones = o.skeleton.bones;
    for (let v = 0; v < index.count; ++v)
      for (let k = 0; k < Math.min(4, index.itemSize); ++k)
        if (weight.getComponent(v, k) > 0) weighted.add(bones[index.getComponent(v, k)]);
  });
  const bones = [...byName.values()];
  const at = new Map(bones.map((b, i) => [b, i]));
  return [...byName.entries()].map(([name, b]) => {
    let p = b.parent;
    while (p && !at.has(p)) p = p.parent;
    const w = b.getWorldPosition(new Vector3());
    // With no skinned mesh at all (a skeleton, rigid parts on bones) every bone counts.
    return { name, parent: p ? at.get(p) : -1, position: [w.x, w.y, w.z], weighted: !skinned || weighted.has(b) };
  });
}

export class GltfRig {
  // `fileName(bone)`: the bone's name as the file spells it (three.js strips '.' and ':' from
  // object names); the object's own name by default.
  constructor(root, source, fileName = (o) => o.name) {
    root.updateMatrixWorld(true);
    const bones = [];
    root.traverse((o) => { if (o.isBone || o.type === 'Bone') bones.push(o); });
    const byName = new Map();
    for (const b of bones) if (!byName.has(fileName(b))) byName.set(fileName(b), b); // first of a repeated name, as the exporter does
    const { map, missing, by } = mapRig(skeletonOf(root, byName), source);
    this.missing = missing;
    this.mappedBy = by;  // 'names' or 'structure'
    if (by === 'structure') console.info(`${source}: bone names unknown, mapped by the skeleton's shape`);
    this.joint = new Map(); // bone -> canonical joint index
    this.byName = new Map(); // canonical joint name -> bone
    const world = (o) => o.getWorldQuaternion(new Quaternion());
    const pos = (o) => o.getWorldPosition(new Vector3());
    this.entries = [];
    // The body's turn first (the hips' frame), then each bone's swing onto its canonical
    // direction: a swing alone would leave a chest modelled facing -Z or +X facing that way
    // while the legs turned to +Z. (libs/motion/src/gltf_export.cpp does the same.)
    // Each bone's direction is measured to the next mapped joint down its chain that is not at
    // its own place; a bone with none (hands, head, toes) keeps its rest relation to the bone
    // above it: its parent joint's A (canonical order is parents first). A bone standing for
    // joints the rig lacks below it (a torso for chest and upper chest) turns as the last of
    // them. The same rules as libs/motion/src/gltf_export.cpp.
    const at = (name) => pos(byName.get(map[name]));
    const nextMapped = (name) => {
      for (let c = CHILD[name]; c; c = CHILD[c]) if (map[c] && at(c).distanceTo(at(name)) > SAME_POINT) return c;
      return null;
    };
    const body = this.hipsAlign(map, byName, pos, nextMapped) ?? new Quaternion();
    const aligns = new Map(), turns = new Map();
    for (const name of CANONICAL_JOINTS) {
      if (!map[name]) continue;
      let align = null;
      const c = nextMapped(name);
      turns.set(name, name);
      if (c) for (let t = CHILD[name]; t && t !== c && !map[t]; t = CHILD[t]) turns.set(name, t);
      if (name === 'hips') align = body.clone();
      else if (c) {
        const dir = at(c).sub(at(name)).applyQuaternion(body);
        align = new Quaternion().setFromUnitVectors(dir.normalize(), canonicalAt(c).sub(canonicalAt(name)).normalize()).multiply(body);
      }
      for (let p = CANONICAL_PARENTS[CANONICAL_JOINTS.indexOf(name)]; !align && p >= 0; p = CANONICAL_PARENTS[p])
        if (aligns.has(CANONICAL_JOINTS[p])) align = aligns.get(CANONICAL_JOINTS[p]).clone();
      aligns.set(name, align ?? body.clone());
    }
    for (const [name, boneName] of Object.entries(map)) {
      const bone = byName.get(boneName);
      const j = CANONICAL_JOINTS.indexOf(name);
      const rest = world(bone);
      const align = aligns.get(name).clone();
      this.joint.set(bone, j);
      this.byName.set(name, bone);
      this.entries.push({ bone, j, turn: CANONICAL_JOINTS.indexOf(turns.get(name)), target: align.multiply(rest) });
    }
    // Bones that hang elsewhere than under their canonical parent's bone (IK-style feet
    // parented to the rig's root, Quaternius): each frame they are carried to where that bone
    // would hold them, at their rest offset in its frame; left alone, a foot stays on the floor
    // where it stood while its leg dances away.
    const isBelow = (o, above) => { for (let p = o.parent; p; p = p.parent) if (p === above) return true; return false; };
    this.followers = [];
    for (const [name, boneName] of Object.entries(map)) {
      let p = CANONICAL_PARENTS[CANONICAL_JOINTS.indexOf(name)];
      while (p >= 0 && !map[CANONICAL_JOINTS[p]]) p = CANONICAL_PARENTS[p];
      if (p < 0) continue;
      const bone = byName.get(boneName), leader = byName.get(map[CANONICAL_JOINTS[p]]);
      if (isBelow(bone, leader)) continue;
      this.followers.push({ bone, leader, offset: leader.worldToLocal(pos(bone)) });
    }
    // Top-down order: a parent's new world rotation is known before its children's.
    const depth = (o) => { let d = 0; for (let p = o.parent; p; p = p.parent) ++d; return d; };
    this.entries.sort((a, b) => depth(a.bone) - depth(b.bone));
    this.root = root;
    this.hips = byName.get(map.hips);
    const box = new Box3().setFromObject(root);
    const hipsY = pos(this.hips).y;
    this.ground = Number.isFinite(box.min.y) ? Math.min(box.min.y, hipsY) : 0;
    this.scale = (hipsY - this.ground) / CANONICAL_HIPS_HEIGHT;
    this.worldNow = new Map();
    this.global = Array.from({ length: CANONICAL_JOINTS.length }, () => new Quaternion());
    this.tmp = new Quaternion();
    this.roll = new Quaternion();
    this.v = new Vector3();
  }

  // The hips: match the whole frame (up along the spine, left across the thighs), not just one
  // direction, so an avatar modelled facing +X still faces where the dancer faces.
  hipsAlign(map, byName, pos, nextMapped) {
    const l = byName.get(map.leftUpperLeg), r = byName.get(map.rightUpperLeg), h = byName.get(map.hips);
    const above = nextMapped('hips'), s = above && byName.get(map[above]);
    if (!l || !r || !s || !h) return null;
    const left = pos(l).sub(pos(r)).normalize();
    const up = pos(s).sub(pos(h));
    up.addScaledVector(left, -up.dot(left)).normalize();
    if (up.lengthSq() < 0.5) return null;
    const fwd = new Vector3().crossVectors(left, up);
    const avatar = new Matrix4().makeBasis(left, up, fwd);
    return new Quaternion().setFromRotationMatrix(avatar).invert(); // avatar frame -> canonical axes
  }

  apply(pose) {
    const r = pose.rotations;
    for (let j = 0; j < CANONICAL_JOINTS.length; ++j) {
      const p = CANONICAL_PARENTS[j];
      if (p < 0) this.global[j].copy(q(r, j));
      else this.global[j].copy(this.global[p]).multiply(q(r, j));
    }
    // The forearm's share of the hand's roll; the hands' world rotations were composed above.
    for (const [lower, hand] of FOREARMS) {
      this.tmp.set(r[4 * hand], r[4 * hand + 1], r[4 * hand + 2], r[4 * hand + 3]);
      this.global[lower].multiply(forearmRoll(this.tmp, this.roll));
    }
    this.worldNow.clear();
    const parentWorld = (o) => {
      const p = o.parent;
      if (!p) return new Quaternion();
      if (this.worldNow.has(p)) return this.worldNow.get(p);
      // An unmapped node: its rest local rotation under its parent's new world rotation.
      const w = parentWorld(p).clone().multiply(p.quaternion);
      this.worldNow.set(p, w);
      return w;
    };
    for (const e of this.entries) {
      const w = this.global[e.turn].clone().multiply(e.target);
      const pw = parentWorld(e.bone);
      e.bone.quaternion.copy(pw.clone().invert().multiply(w));
      this.worldNow.set(e.bone, w);
    }
    // The hips' place: the canonical root scaled to this avatar's leg length, feet on the floor
    // (y = 0) wherever the file put them (orangejuice's stand at y = -1 under its origin).
    const hp = this.hips.parent;
    this.v.set(pose.root[0] * this.scale, pose.root[1] * this.scale, pose.root[2] * this.scale);
    if (hp) { hp.updateWorldMatrix(true, false); hp.worldToLocal(this.v); }
    this.hips.position.copy(this.v);
    this.follow();
  }

  // The bones that hang elsewhere carried to their leaders (again after the body shape turns
  // a leg: body-shape.js).
  follow() {
    for (const f of this.followers) {
      f.leader.updateWorldMatrix(true, false);
      this.v.copy(f.offset).applyMatrix4(f.leader.matrixWorld);
      if (f.bone.parent) { f.bone.parent.updateWorldMatrix(true, false); f.bone.parent.worldToLocal(this.v); }
      f.bone.position.copy(this.v);
    }
  }

  face(weights, names) {
    // ARKit blend shapes where the avatar has them (the same table as synth::to_arkit).
    const w = Object.fromEntries(names.map((n, i) => [n, weights[i]]));
    const smile = w.happy ?? 0, frown = Math.max(w.sad ?? 0, 0.5 * (w.angry ?? 0));
    const arkit = { mouthSmileLeft: smile, mouthSmileRight: smile, cheekSquintLeft: 0.6 * smile, cheekSquintRight: 0.6 * smile,
      browDownLeft: w.angry ?? 0, browDownRight: w.angry ?? 0, mouthFrownLeft: frown, mouthFrownRight: frown,
      browInnerUp: Math.max(w.sad ?? 0, w.surprised ?? 0), eyeWideLeft: w.surprised ?? 0, eyeWideRight: w.surprised ?? 0,
      eyeBlinkLeft: w.blink ?? 0, eyeBlinkRight: w.blink ?? 0 };
    this.root.traverse((o) => {
      if (!o.morphTargetDictionary) return;
      for (const [name, value] of Object.entries(arkit)) {
        const i = o.morphTargetDictionary[name];
        if (i !== undefined) o.morphTargetInfluences[i] = value;
      }
    });
  }
  update() {}
  hipsWorld() { return this.hips.getWorldPosition(new Vector3()); }
  node(name) { return this.byName.get(name) ?? null; }
  rawNode(name) { return this.byName.get(name) ?? null; }
}
