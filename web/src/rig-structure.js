// Which bone of an avatar is which canonical joint, read from the skeleton's shape when its
// bone names say nothing (a COLLADA export's "leg_joint_L_1", "Bone.004" chains, names in any
// language). No three.js here, so Node tests can run it on the shared avatars' bone lists.
//
// The rest pose says it all for a humanoid standing up (glTF is Y up):
//  - the hips are the joint where two chains go down to the floor (the legs) and one goes up;
//  - the chain from the hips to the highest joint is the spine, neck and head; the joint on it
//    where two chains reach out sideways is the upper chest, and those chains are the arms;
//  - along a leg, the ankle is the joint above the toes (joints down at the floor, or running
//    forward) and the knee the joint halfway down; along an arm, the wrist is the joint the fingers branch from (or, with no fingers,
//    where the proportions of an arm put it), the elbow the one between;
//  - left and right: the toes point forward (+Z where a rig has none, as glTF and VRM 1.0 face),
//    and the character's left is up x forward.
// Bones that skin nothing (IK targets, pole and control bones) are not candidates.
import { CANONICAL_JOINTS, REQUIRED, guessHumanoid } from './bone-map.js';

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
const unit = (a) => { const n = norm(a); return n > 0 ? [a[0] / n, a[1] / n, a[2] / n] : [0, 0, 0]; };
const dist = (a, b) => norm(sub(a, b));

// Rigs have tens to a few hundred joints (VALID: 114); a file with more is refused here (its
// names may still map it), so a hostile one cannot keep the page busy.
const MAX_JOINTS = 2000;
// A leg or spine chain reaches at least this share of the body's height away from the hips.
const LIMB_REACH = 0.15;
// An arm reaches at least this share of the height sideways from the spine.
const ARM_REACH = 0.12;
// An ankle stands at most this share of the leg's length above the floor (a knee, about half).
const ANKLE_HEIGHT = 0.2;
// Fingers: a wrist has at least this many children (UE4, Mixamo, Rigify hands).
const FINGERS = 3;
// The elbow's place along shoulder-to-wrist, and the hand's length (wrist to the chain's tip)
// over shoulder-to-wrist, for the canonical arm (libs/motion/src/canonical.cpp: 0.28 + 0.25 m,
// a hand of about 0.18 m).
const ELBOW_AT = 0.53;
const HAND_SHARE = 0.34;
// A bone from the wrist to the fingers' root shorter than this share of the fingers' length
// is a palm bone (VALID's FingerBase), not the hand.
const PALM_BONE = 0.3;
// A collarbone's root lies less than this share as far out from the spine as the shoulder
// joint it carries (UE4 rigs: 0.13; Quaternius' monk: 0.39; a hand-written VRM: 0.5).
const COLLARBONE = 0.55;

// joints: [{ name, parent (index into joints, -1 for a root), position [x, y, z] (rest, world),
// weighted (optional; false for a bone no vertex follows) }]. Returns { map: { joint: name },
// missing: [joint] }, or throws an Error naming `source` and what is missing.
export function mapByStructure(joints, source = 'avatar') {
  const fail = (why) => { throw new Error(`${source}: not a humanoid skeleton (${why})`); };
  if (!Array.isArray(joints) || joints.length === 0) fail('no joints');
  if (joints.length > MAX_JOINTS) fail(`${joints.length} joints, more than ${MAX_JOINTS}`);
  const n = joints.length;
  const pos = joints.map((j, i) => {
    const p = j?.position;
    if (!Array.isArray(p) || p.length !== 3 || !p.every(Number.isFinite)) fail(`joint ${i} has no finite position`);
    return p;
  });
  const parent = joints.map((j) => (Number.isInteger(j.parent) && j.parent >= 0 && j.parent < n ? j.parent : -1));
  // A parent chain that loops (a hostile file) has no root: cut it.
  for (let i = 0; i < n; ++i) {
    let steps = 0;
    for (let p = parent[i]; p >= 0; p = parent[p]) if (++steps > n) { parent[i] = -1; break; }
  }
  const children = Array.from({ length: n }, () => []);
  parent.forEach((p, i) => { if (p >= 0) children[p].push(i); });
  // Kept: joints whose subtree skins something (all of them when no weights are known).
  const anyWeights = joints.some((j) => j.weighted === false);
  const keep = new Array(n).fill(!anyWeights);
  if (anyWeights) {
    const mark = (i) => { for (let p = i; p >= 0 && !keep[p]; p = parent[p]) keep[p] = true; };
    joints.forEach((j, i) => { if (j.weighted !== false) mark(i); });
  }
  const kidList = children.map((c) => c.filter((k) => keep[k]));
  const kids = (i) => kidList[i];
  const subtree = (i) => { const out = []; const st = [i]; while (st.length) { const k = st.pop(); out.push(k); st.push(...kids(k)); } return out; };
  const kept = [...Array(n).keys()].filter((i) => keep[i]);
  if (kept.length < 8) fail(`${kept.length} skinning joints`);
  const ys = kept.map((i) => pos[i][1]);
  const height = Math.max(...ys) - Math.min(...ys);
  if (!(height > 0)) fail('no height');
  // Each kept joint's subtree size and lowest and highest joints, children before parents.
  const size = new Array(n).fill(1), low = [...Array(n).keys()], high = [...Array(n).keys()];
  const order = [];
  for (const r of kept.filter((i) => parent[i] < 0 || !keep[parent[i]])) order.push(...subtree(r));
  for (let o = order.length - 1; o >= 0; --o) {
    const i = order[o], p = parent[i];
    if (p < 0 || !keep[p]) continue;
    size[p] += size[i];
    if (pos[low[i]][1] < pos[low[p]][1]) low[p] = low[i];
    if (pos[high[i]][1] > pos[high[p]][1]) high[p] = high[i];
  }
  const lowest = (i) => low[i], highest = (i) => high[i];
  const pathDown = (from, to) => { const p = []; for (let k = to; k >= 0; k = parent[k]) { p.push(k); if (k === from) break; } return p.reverse(); };

  // The hips: two chains down and one up, the two that reach lowest being the legs (a skirt's
  // bones stop short of the floor). Of the joints that qualify, the one with the most below it
  // (nearest the root) whose upward chain has the arms on it: hanging arms make a chest look
  // like hips too.
  const sideways = (at, c) => Math.max(...subtree(c).map((k) => Math.hypot(pos[k][0] - pos[at][0], pos[k][2] - pos[at][2])));
  const candidates = [];
  for (const i of kept) {
    const ups = kids(i).filter((c) => pos[highest(c)][1] > pos[i][1] + LIMB_REACH * height);
    if (ups.length < 1) continue;
    ups.sort((x, y) => pos[highest(y)][1] - pos[highest(x)][1]);
    const down = kids(i).filter((c) => c !== ups[0] && pos[lowest(c)][1] < pos[i][1] - LIMB_REACH * height && size[c] >= 2);
    if (down.length < 2) continue;
    down.sort((x, y) => pos[lowest(x)][1] - pos[lowest(y)][1]);
    candidates.push({ hips: i, legs: down.slice(0, 2), up: ups[0], size: size[i] });
  }
  if (candidates.length === 0) fail('no joint with two legs below it and a spine above');
  candidates.sort((x, y) => y.size - x.size);
  let found = null;
  for (const c of candidates) {
    // The spine: hips to the highest joint; the arms branch where two chains reach sideways.
    const spinePath = pathDown(c.up, highest(c.up));
    for (let s = 0; s < spinePath.length && !found; ++s) {
      const at = spinePath[s];
      const lateral = kids(at).filter((k) => k !== spinePath[s + 1] && sideways(at, k) > ARM_REACH * height);
      if (lateral.length < 2) continue;
      lateral.sort((x, y) => sideways(at, y) - sideways(at, x));
      found = { ...c, spinePath, branch: s, arms: lateral.slice(0, 2) };
    }
    if (found) break;
  }
  if (!found) fail('no two arms reaching out from a spine above two legs');
  const { hips, legs, spinePath, branch, arms } = found;

  const map = {};
  const put = (joint, i) => { if (i >= 0) map[joint] = joints[i].name; };
  put('hips', hips);
  // Spine joints up to the branch (inclusive), then the neck and head above it.
  const torso = spinePath.slice(0, branch + 1);
  if (torso.length === 1) put('spine', torso[0]);
  else if (torso.length === 2) { put('spine', torso[0]); put('chest', torso[1]); }
  else { put('spine', torso[0]); put('chest', torso[torso.length - 2]); put('upperChest', torso[torso.length - 1]); }
  let above = spinePath.slice(branch + 1);
  if (above.length === 0) fail('nothing above the arms');
  // The head: above the neck, the first joint that branches (eyes, jaw, hair, an end bone);
  // with none, the top but for an end bone past a neck and a head.
  let headAt = above.findIndex((k, i) => i >= 1 && kids(k).length >= 2);
  if (headAt < 0) headAt = above.length >= 3 && kids(above[above.length - 1]).length === 0 ? above.length - 2 : above.length - 1;
  if (headAt >= 1) put('neck', above[0]);
  put('head', above[headAt]);

  // Left and right: forward from the toes, else +Z; left = up x forward.
  // Each leg's chain runs to its toe: of the joints down at the floor, the one farthest along
  // the chain from the hip (a heel bone is shorter than the foot and toes).
  const chainLength = (from, to) => { let l = 0; for (let k = to; k !== from && k >= 0; k = parent[k]) l += dist(pos[k], pos[parent[k]]); return l; };
  const toeOf = (c) => {
    const floorY = pos[lowest(c)][1], reach = pos[c][1] - floorY;
    const floor = subtree(c).filter((k) => pos[k][1] - floorY < ANKLE_HEIGHT * 0.5 * reach);
    if (floor.length === 0) fail('a leg reaches no joint below its hip');
    return floor.reduce((x, y) => (chainLength(c, y) > chainLength(c, x) ? y : x));
  };
  const legPaths = legs.map((c) => pathDown(c, toeOf(c)));
  const legJoints = legPaths.map((p) => mapLeg(p, pos));
  let forward = [0, 0, 0];
  for (const l of legJoints)
    if (l.toes >= 0) { const d = sub(pos[l.toes], pos[l.foot]); d[1] = 0; forward = forward.map((v, k) => v + d[k]); }
  forward = norm(forward) > 1e-6 * height ? unit(forward) : [0, 0, 1];
  const upDir = unit(sub(pos[spinePath[spinePath.length - 1]], pos[hips]));
  const left = unit(cross(upDir, forward));
  const sideOf = (i) => dot(sub(pos[i], pos[hips]), left);
  const sides = (pair, at) => {
    const [a, b] = pair;
    const sa = sideOf(at(a)), sb = sideOf(at(b));
    if (Math.sign(sa) === Math.sign(sb) || sa === sb) fail('both limbs of a pair on one side');
    return sa > sb ? [a, b] : [b, a];
  };
  const [legL, legR] = sides([0, 1], (k) => legPaths[k][legPaths[k].length - 1] ?? legPaths[k][0]);
  for (const [side, k] of [['left', legL], ['right', legR]]) {
    const l = legJoints[k];
    put(`${side}UpperLeg`, l.upper); put(`${side}LowerLeg`, l.lower); put(`${side}Foot`, l.foot); put(`${side}Toes`, l.toes);
  }
  const at = spinePath[branch];
  const armPaths = arms.map((c) => {
    const far = subtree(c).reduce((a, b) => (dist(pos[b], pos[at]) > dist(pos[a], pos[at]) ? b : a));
    return pathDown(c, far);
  });
  const [armL, armR] = sides([0, 1], (k) => armPaths[k][armPaths[k].length - 1]);
  for (const [side, k] of [['left', armL], ['right', armR]]) {
    const a = mapArm(armPaths[k], pos, kids, (i) => Math.abs(dot(sub(pos[i], pos[at]), left)));
    if (!a) fail(`the ${side} arm has ${armPaths[k].length} joints`);
    put(`${side}Shoulder`, a.shoulder); put(`${side}UpperArm`, a.upper); put(`${side}LowerArm`, a.lower); put(`${side}Hand`, a.hand);
  }
  const lacking = REQUIRED.filter((j) => !(j in map));
  if (lacking.length > 0) fail(`no bone for ${lacking.join(', ')}`);
  return { map, missing: CANONICAL_JOINTS.filter((j) => !(j in map)) };
}

// A leg's chain from the hip down to its lowest joint: { upper, lower, foot, toes } (-1: none).
function mapLeg(path, pos) {
  const out = { upper: path[0], lower: -1, foot: -1, toes: -1 };
  if (path.length === 2) { out.lower = path[1]; return out; }
  const floor = pos[path[path.length - 1]][1];
  const length = pos[path[0]][1] - floor;
  // The ankle: walking up from the chain's end, past the toes. A joint is a toe when the joint
  // before it is down at the foot too, or when it runs more forward than down from it.
  let ankle = path.length - 1;
  while (ankle > 1) {
    const a = pos[path[ankle - 1]], b = pos[path[ankle]];
    const low = a[1] - floor < ANKLE_HEIGHT * length;
    if (low || Math.hypot(b[0] - a[0], b[2] - a[2]) >= a[1] - b[1]) --ankle;
    else break;
  }
  out.foot = path[ankle];
  if (ankle + 1 < path.length) out.toes = path[ankle + 1];
  // The knee: of the joints between hip and ankle, the one nearest half way down.
  const mid = (pos[path[0]][1] + pos[out.foot][1]) / 2;
  let knee = -1;
  for (let k = 1; k < ankle; ++k) if (knee < 0 || Math.abs(pos[path[k]][1] - mid) < Math.abs(pos[path[knee]][1] - mid)) knee = k;
  if (knee < 0) { out.lower = out.foot; out.foot = out.toes; out.toes = -1; } else out.lower = path[knee];
  return out;
}

// An arm's chain from the spine out to its farthest joint: { shoulder, upper, lower, hand }
// (-1: none), or null when it is too short to be an arm. `lateral(i)`: joint i's distance
// from the spine along the body's left axis.
function mapArm(path, pos, kids, lateral) {
  if (path.length < 3) return null;
  const along = [0];
  for (let k = 1; k < path.length; ++k) along.push(along[k - 1] + dist(pos[path[k]], pos[path[k - 1]]));
  const tip = along[along.length - 1];
  // The wrist, where the fingers branch, if they do (not the chain's first two joints).
  let wrist = -1;
  for (let k = 2; k < path.length && wrist < 0; ++k) if (kids(path[k]).length >= FINGERS) wrist = k;
  if (wrist >= 0) {
    const bone = along[wrist] - along[wrist - 1];
    const fingers = kids(path[wrist]);
    const reach = fingers.reduce((sum, c) => sum + dist(pos[c], pos[path[wrist]]), 0) / fingers.length;
    if (bone < PALM_BONE * (tip - along[wrist]) && wrist >= 3) --wrist;  // a short palm bone: its parent is the wrist
    else if (reach > 0.5 * bone && fingers.every((c) => dist(pos[c], pos[fingers[0]]) < 0.1 * reach)) {
      // The fingers all start at one point a forearm away: the branching bone is the forearm
      // and there is no hand bone (Quaternius' orc).
      return { shoulder: wrist >= 2 ? path[wrist - 2] : -1, upper: path[wrist - 1], lower: path[wrist], hand: -1 };
    }
  }
  // A first joint near the spine (at most about half as far out as the next) is a collarbone.
  const collarbone = lateral(path[0]) < COLLARBONE * lateral(path[1]);
  let bestCost = Infinity, out = null;
  for (let h = wrist >= 0 ? wrist : 2; h < (wrist >= 0 ? wrist + 1 : path.length); ++h)
    for (let u = 0; u <= 1; ++u)
      for (let l = u + 1; l < h; ++l) {
        const span = along[h] - along[u];
        if (!(span > 0)) continue;
        const elbow = (along[l] - along[u]) / span, hand = (tip - along[h]) / span;
        const cost = Math.abs(elbow - ELBOW_AT) + 0.5 * Math.abs(hand - HAND_SHARE) + (collarbone === (u === 0) ? 0.3 : 0);
        if (cost < bestCost) { bestCost = cost; out = { shoulder: u === 1 ? path[0] : -1, upper: path[u], lower: path[l], hand: path[h] }; }
      }
  return out;
}

// The map for a rig: its bone names where they are known, the structure where they are not.
// Joints the names miss are filled from the structure (bones not already taken). Where the
// named hips carry neither leg (Quaternius' CharacterArmature names its spine root "Hips" and
// hangs the legs from "Body"), the structure's hips and spine replace the named ones: the
// hips must carry the legs, or the legs stay behind when the dancer moves. Throws an Error
// naming `source` when neither reads a humanoid.
export function mapRig(joints, source = 'avatar') {
  let named = null, shaped = null, why = [];
  try { named = guessHumanoid(joints.map((j) => j.name), source); } catch (e) { why.push(e.message); }
  try { shaped = mapByStructure(joints, source); } catch (e) { why.push(e.message); }
  if (!named && !shaped) throw new Error(why.join('; '));
  if (!named) return { ...shaped, by: 'structure' };
  const map = { ...named.map };
  if (shaped) {
    const index = new Map(joints.map((j, i) => [j.name, i]));
    const carries = (a, b) => {
      let k = index.get(b);
      for (let steps = 0; k !== undefined && k >= 0 && steps <= joints.length; ++steps) {
        if (joints[k].name === a) return true;
        k = joints[k].parent;
      }
      return false;
    };
    const legs = ['leftUpperLeg', 'rightUpperLeg'].filter((j) => map[j]);
    if (legs.length > 0 && !legs.some((j) => carries(map.hips, map[j])))
      for (const j of ['hips', 'spine', 'chest', 'upperChest']) {
        delete map[j];
        if (shaped.map[j]) map[j] = shaped.map[j];
      }
    const taken = new Set(Object.values(map));
    for (const [j, bone] of Object.entries(shaped.map)) if (!(j in map) && !taken.has(bone)) { map[j] = bone; taken.add(bone); }
  }
  return { map, missing: CANONICAL_JOINTS.filter((j) => !(j in map)), by: 'names' };
}
