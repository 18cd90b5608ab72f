// The bone-name guesser on the shared avatars' bone lists (../shared/data/avatars/*.bones.txt).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, readdirSync, existsSync } from 'node:fs';
import { guessHumanoid, splitName, CANONICAL_JOINTS } from '../src/bone-map.js';

const dir = new URL('../../../shared/data/avatars/', import.meta.url);
const bones = (file) =>
  readFileSync(new URL(file, dir), 'utf8').split('\n').filter((l) => l && !l.startsWith('#')).map((l) => l.split('\t')[0]);

test('names split into side and base', () => {
  assert.deepEqual(splitName('mixamorig:LeftForeArm'), { side: 'left', base: 'forearm' });
  assert.deepEqual(splitName('upperarm_r'), { side: 'right', base: 'upperarm' });
  assert.deepEqual(splitName('UpperArm.L'), { side: 'left', base: 'upperarm' });
  assert.deepEqual(splitName('thigh.l_Armature'), { side: 'left', base: 'thigh' });
  assert.deepEqual(splitName('Spine1'), { side: null, base: 'spine1' });
  assert.deepEqual(splitName('LeftUpLeg'), { side: 'left', base: 'upleg' });
});

const expected = {
  'm2m-quaternius-male.bones.txt': { hips: 'pelvis', chest: 'spine_02', leftUpperArm: 'upperarm_l', rightToes: 'ball_r' },
  'rpm-brunette-tpose.bones.txt': { hips: 'Hips', upperChest: 'Spine2', leftUpperArm: 'LeftArm', leftLowerLeg: 'LeftLeg' },
  'quaternius-rpg-monk.bones.txt': { hips: 'Hips', chest: 'Torso', leftHand: 'Fist.L', rightUpperLeg: 'UpperLeg.R' },
  'orangejuice-male-base.bones.txt': { hips: 'spine', spine: 'spine.001', head: 'spine.005', leftLowerArm: 'forearm.L', leftLowerLeg: 'shin.L' },
  'valid-black-m1-casual.bones.txt': { hips: 'Hips', leftHand: 'LeftHand', rightFoot: 'RightFoot' },
};

for (const [file, some] of Object.entries(expected)) {
  test(`${file}: a humanoid with the right bones`, { skip: !existsSync(new URL(file, dir)) }, () => {
    const { map, missing } = guessHumanoid(bones(file), file);
    for (const [joint, bone] of Object.entries(some)) assert.equal(map[joint], bone, joint);
    assert.ok(missing.length <= 4, `missing ${missing}`);
    assert.equal(new Set(Object.values(map)).size, Object.keys(map).length, 'one bone per joint');
  });
}

test('Mixamo with the mixamorig: prefix maps like without it', { skip: !existsSync(new URL('rpm-brunette-tpose.bones.txt', dir)) }, () => {
  const plain = guessHumanoid(bones('rpm-brunette-tpose.bones.txt')).map;
  const prefixed = guessHumanoid(bones('rpm-brunette-tpose.bones.txt').map((n) => 'mixamorig:' + n)).map;
  for (const j of CANONICAL_JOINTS) assert.equal(prefixed[j], plain[j] && 'mixamorig:' + plain[j], j);
});

test('a rig it cannot read is a clear error naming the avatar', { skip: !existsSync(new URL('khronos-cesiumman.bones.txt', dir)) }, () => {
  assert.throws(() => guessHumanoid(bones('khronos-cesiumman.bones.txt'), 'CesiumMan'), /CesiumMan: not a humanoid rig.*no bone for/);
  assert.throws(() => guessHumanoid(['Cube', 'Light'], 'box.glb'), /box\.glb/);
});

test('every shared GLB bone list is read or refused, never crashes', () => {
  if (!existsSync(dir)) return;
  for (const f of readdirSync(dir).filter((n) => n.endsWith('.bones.txt'))) {
    try { guessHumanoid(bones(f), f); } catch (e) { assert.match(e.message, /not a humanoid rig/); }
  }
});
