// Does an avatar's rig carry the dance as the canonical skeleton dances it? For each main limb
// segment (upper arm, forearm, thigh, shin, hips to head), the direction on the avatar (its
// skinned bones' world positions) against the canonical skeleton's (forward kinematics of the
// pose itself): at rest, where a limb mapped to the wrong bone or side, or turned inside out,
// points the wrong way; and over recorded frames, where a bad mapping or alignment moves the
// limb elsewhere than the dance does. Read by the web.avatars browser test.
import { Quaternion, Vector3 } from 'three';
import { CANONICAL_JOINTS, CANONICAL_PARENTS } from './bone-map.js';
import { OFFSET } from './retarget.js';

export const SEGMENTS = [['hips', 'head'], ['leftUpperArm', 'leftLowerArm'], ['leftLowerArm', 'leftHand'],
  ['rightUpperArm', 'rightLowerArm'], ['rightLowerArm', 'rightHand'], ['leftUpperLeg', 'leftLowerLeg'],
  ['leftLowerLeg', 'leftFoot'], ['rightUpperLeg', 'rightLowerLeg'], ['rightLowerLeg', 'rightFoot']];
const index = (n) => CANONICAL_JOINTS.indexOf(n);

// Each canonical joint's world rotation under a pose's rotations (parents first), into `global`.
function globalRotations(rotations, global) {
  for (let j = 0; j < CANONICAL_JOINTS.length; ++j) {
    const q = new Quaternion(rotations[4 * j], rotations[4 * j + 1], rotations[4 * j + 2], rotations[4 * j + 3]);
    global[j] = CANONICAL_PARENTS[j] < 0 ? q : global[CANONICAL_PARENTS[j]].clone().multiply(q);
  }
  return global;
}

// The canonical direction of segment a -> b (b below a in the tree) under those rotations.
function canonicalDirection(global, a, b) {
  const d = new Vector3();
  for (let k = index(b); k !== index(a) && k >= 0; k = CANONICAL_PARENTS[k])
    d.add(new Vector3(...OFFSET[CANONICAL_JOINTS[k]]).applyQuaternion(global[CANONICAL_PARENTS[k]]));
  return d.normalize();
}

// The rest pose: identity rotations, hips at the canonical height.
export function restPose() {
  const rotations = new Float32Array(4 * CANONICAL_JOINTS.length);
  for (let j = 0; j < CANONICAL_JOINTS.length; ++j) rotations[4 * j + 3] = 1;
  return { rotations, root: [0, 0.95, 0] };
}

// avatar: { object, rig } as loadAvatar gives it. Returns, in degrees, the angle between the
// avatar's and the canonical direction of each segment at rest (worst and mean), over the
// frames (mean, 95th percentile, and per segment), and how far the avatar's segments turned
// from frame to frame (mean), with the segments the rig lacks.
export function checkLimbs(avatar, frames) {
  const deg = (r) => (r * 180) / Math.PI;
  const global = [];
  const present = SEGMENTS.filter(([a, b]) => avatar.rig.rawNode(a) && avatar.rig.rawNode(b));
  const missing = SEGMENTS.filter((s) => !present.includes(s)).map((s) => s.join('-'));
  const measure = (pose) => {
    avatar.rig.apply(pose);
    avatar.rig.update(0);
    avatar.object.updateMatrixWorld(true);
    globalRotations(pose.rotations, global);  // once per pose, for all the segments
    return present.map(([a, b]) => {
      const pa = avatar.rig.rawNode(a).getWorldPosition(new Vector3());
      const d = avatar.rig.rawNode(b).getWorldPosition(new Vector3()).sub(pa).normalize();
      return { avatar: d, canonical: canonicalDirection(global, a, b) };
    });
  };
  const rest = measure(restPose()).map((m) => deg(m.avatar.angleTo(m.canonical)));
  const errors = [], perSegment = present.map(() => 0);
  let turned = 0, steps = 0, last = null;
  for (const f of frames) {
    const m = measure(f);
    m.forEach((s, i) => { const e = deg(s.avatar.angleTo(s.canonical)); errors.push(e); perSegment[i] += e / frames.length; });
    if (last) { m.forEach((s, i) => { turned += deg(s.avatar.angleTo(last[i])); ++steps; }); }
    last = m.map((s) => s.avatar);
  }
  errors.sort((x, y) => x - y);
  const mean = (a) => a.reduce((x, y) => x + y, 0) / Math.max(1, a.length);
  return {
    segments: present.map((s) => s.join('-')), missing,
    rest_max_deg: Math.max(0, ...rest), rest_mean_deg: mean(rest),
    motion_mean_deg: mean(errors), motion_p95_deg: errors[Math.floor(0.95 * (errors.length - 1))] ?? 0,
    per_segment_deg: Object.fromEntries(present.map((s, i) => [s.join('-'), perSegment[i]])),
    rest_per_segment_deg: Object.fromEntries(present.map((s, i) => [s.join('-'), rest[i]])),
    turn_per_frame_deg: steps ? turned / steps : 0,
  };
}
