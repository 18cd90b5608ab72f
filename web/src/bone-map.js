// Which bone of an avatar is which joint of the canonical skeleton (VRM humanoid names), from
// the bone names alone: Mixamo (with or without "mixamorig:"), Ready Player Me, UE4
// mannequin / Mesh2Motion, Quaternius, Rigify and VALID/Rocketbox rigs. VRM avatars carry
// their own humanoid map and do not come here. No three.js here, so Node tests can run it.
export const CANONICAL_JOINTS = [
  'hips', 'spine', 'chest', 'upperChest', 'neck', 'head',
  'leftShoulder', 'leftUpperArm', 'leftLowerArm', 'leftHand',
  'rightShoulder', 'rightUpperArm', 'rightLowerArm', 'rightHand',
  'leftUpperLeg', 'leftLowerLeg', 'leftFoot', 'leftToes',
  'rightUpperLeg', 'rightLowerLeg', 'rightFoot', 'rightToes',
];
export const CANONICAL_PARENTS = [-1, 0, 1, 2, 3, 4, 3, 6, 7, 8, 3, 10, 11, 12, 0, 14, 15, 16, 0, 18, 19, 20];
// Joints an avatar must have for a dance to make sense on it.
export const REQUIRED = ['hips', 'spine', 'head', 'leftUpperArm', 'leftLowerArm', 'rightUpperArm', 'rightLowerArm',
  'leftUpperLeg', 'leftLowerLeg', 'rightUpperLeg', 'rightLowerLeg'];

// Unsided joints by normalized base name (lower case, no separators).
const CENTRE = {
  hips: ['hips', 'pelvis', 'hip'],
  spine: ['spine', 'spine01', 'abdomen'],
  chest: ['spine1', 'spine02', 'chest', 'torso'],
  upperChest: ['spine2', 'spine03', 'upperchest'],
  neck: ['neck', 'neck01', 'neck1'],
  head: ['head'],
};
// Sided joints (Shoulder, UpperArm, ... without Left/Right) by base name.
const SIDED = {
  Shoulder: ['shoulder', 'clavicle'],
  UpperArm: ['arm', 'upperarm'],
  LowerArm: ['forearm', 'lowerarm'],
  Hand: ['hand', 'fist', 'wrist'],
  UpperLeg: ['upleg', 'thigh', 'upperleg'],
  LowerLeg: ['leg', 'calf', 'shin', 'lowerleg', 'knee'],
  Foot: ['foot', 'ankle'],
  Toes: ['toebase', 'ball', 'toe', 'toes'],
};

const squash = (s) => s.toLowerCase().replace(/[\s._\-:]+/g, '');

// { side: 'left'|'right'|null, base } of one bone name.
export function splitName(raw) {
  let name = raw.replace(/^.*:/, '').replace(/_armature$/i, ''); // "mixamorig:Hips", Godette's suffix
  let side = null;
  const rules = [
    [/^left(?=[A-Z_\s.\-]|$)/, 'left'], [/^right(?=[A-Z_\s.\-]|$)/, 'right'],
    [/^Left/, 'left'], [/^Right/, 'right'],
    [/[\s._\-]l$/i, 'left'], [/[\s._\-]r$/i, 'right'],
    [/[\s._\-](left)$/i, 'left'], [/[\s._\-](right)$/i, 'right'],
  ];
  for (const [re, s] of rules) {
    if (re.test(name)) { side = s; name = name.replace(re, ''); break; }
  }
  return { side, base: squash(name) };
}

// { map: { jointName: boneName }, missing: [jointName] } for the given bone names. Throws an
// Error naming what is missing when the rig is not a recognizable humanoid.
export function guessHumanoid(boneNames, source = 'avatar') {
  const map = {};
  const taken = new Set();
  const put = (joint, bone) => { if (!(joint in map) && !taken.has(bone)) { map[joint] = bone; taken.add(bone); } };
  const names = [...boneNames];
  // Rigify's spine chain: spine (hips), spine.001 .. spine.005/.006 (head).
  if (names.includes('spine.001')) {
    const chain = names.includes('spine.006')
      ? ['spine', 'spine.001', 'spine.002', 'spine.003', 'spine.004', 'spine.006']
      : ['spine', 'spine.001', 'spine.002', 'spine.003', 'spine.004', 'spine.005'];
    ['hips', 'spine', 'chest', 'upperChest', 'neck', 'head'].forEach((j, i) => { if (names.includes(chain[i])) put(j, chain[i]); });
  }
  const split = names.map((n) => ({ name: n, ...splitName(n) }));
  // Synonyms earlier in a list win: go synonym by synonym.
  for (const [joint, bases] of Object.entries(CENTRE))
    for (const base of bases) {
      const hit = split.find((b) => b.side === null && b.base === base);
      if (hit) { put(joint, hit.name); break; }
    }
  for (const [part, bases] of Object.entries(SIDED))
    for (const side of ['left', 'right'])
      for (const base of bases) {
        const hit = split.find((b) => b.side === side && b.base === base);
        if (hit) { put(side + part, hit.name); break; }
      }
  const missing = CANONICAL_JOINTS.filter((j) => !(j in map));
  const lacking = REQUIRED.filter((j) => !(j in map));
  if (lacking.length > 0)
    throw new Error(`${source}: not a humanoid rig this client knows (no bone for ${lacking.join(', ')})`);
  return { map, missing };
}
