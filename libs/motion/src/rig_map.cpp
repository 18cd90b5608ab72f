#include "dancecraft/motion/rig_map.hpp"

#include <array>
#include <string>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::motion {

using namespace canonical;

namespace {

// Order of every table: hips spine chest upperChest neck head,
// leftShoulder leftUpperArm leftLowerArm leftHand, right..., leftUpperLeg leftLowerLeg
// leftFoot leftToes, right..., then tips headTop leftHandTip rightHandTip leftToesTip
// rightToesTip. "" = the rig has no such joint; the solver fills it in.
const RigMap kMaps[] = {
    {"cmu-daz",  // CMU salsa (cgspeed DAZ/Poser-friendly BVH)
     {"hip",       "abdomen",  "chest", "",          "neck",   "head",     "lCollar",
      "lShldr",    "lForeArm", "lHand", "rCollar",   "rShldr", "rForeArm", "rHand",
      "lThigh",    "lShin",    "lFoot", "lFoot_end", "rThigh", "rShin",    "rFoot",
      "rFoot_end", "",         "lMid1", "rMid1",     "",       ""}},
    {"cc3",  // Character Creator 3 (CMU subject 05 re-export)
     {"CC_Base_Hip",
      "CC_Base_Waist",
      "CC_Base_Spine01",
      "CC_Base_Spine02",
      "CC_Base_NeckTwist01",
      "CC_Base_Head",
      "CC_Base_L_Clavicle",
      "CC_Base_L_Upperarm",
      "CC_Base_L_Forearm",
      "CC_Base_L_Hand",
      "CC_Base_R_Clavicle",
      "CC_Base_R_Upperarm",
      "CC_Base_R_Forearm",
      "CC_Base_R_Hand",
      "CC_Base_L_Thigh",
      "CC_Base_L_Calf",
      "CC_Base_L_Foot",
      "CC_Base_L_ToeBase",
      "CC_Base_R_Thigh",
      "CC_Base_R_Calf",
      "CC_Base_R_Foot",
      "CC_Base_R_ToeBase",
      "",
      "CC_Base_L_Mid1",
      "CC_Base_R_Mid1",
      "CC_Base_L_MidToe1",
      "CC_Base_R_MidToe1"}},
    {"bandai",  // Bandai Namco Research Motiondataset 1 and 2
     {"Hips",       "Spine",      "Chest",
      "",           "Neck",       "Head",
      "Shoulder_L", "UpperArm_L", "LowerArm_L",
      "Hand_L",     "Shoulder_R", "UpperArm_R",
      "LowerArm_R", "Hand_R",     "UpperLeg_L",
      "LowerLeg_L", "Foot_L",     "Toes_L",
      "UpperLeg_R", "LowerLeg_R", "Foot_R",
      "Toes_R",     "",           "",
      "",           "",           ""}},
    {"rigify",  // Mesh2Motion base (Blender Rigify DEF bones)
     {"DEF-hips",
      "DEF-spine.001",
      "DEF-spine.002",
      "DEF-spine.003",
      "DEF-neck",
      "DEF-head",
      "DEF-shoulder.L",
      "DEF-upper_arm.L",
      "DEF-forearm.L",
      "DEF-hand.L",
      "DEF-shoulder.R",
      "DEF-upper_arm.R",
      "DEF-forearm.R",
      "DEF-hand.R",
      "DEF-thigh.L",
      "DEF-shin.L",
      "DEF-foot.L",
      "DEF-toe.L",
      "DEF-thigh.R",
      "DEF-shin.R",
      "DEF-foot.R",
      "DEF-toe.R",
      "",
      "DEF-f_middle.01.L",
      "DEF-f_middle.01.R",
      "",
      ""}},
    {"ue-mannequin",  // Unreal mannequin, Mesh2Motion addon and rig-human
     {"pelvis",      "spine_01",    "spine_02",   "spine_03", "neck_01",    "head",
      "clavicle_l",  "upperarm_l",  "lowerarm_l", "hand_l",   "clavicle_r", "upperarm_r",
      "lowerarm_r",  "hand_r",      "thigh_l",    "calf_l",   "foot_l",     "ball_l",
      "thigh_r",     "calf_r",      "foot_r",     "ball_r",   "head_leaf",  "middle_01_l",
      "middle_01_r", "ball_leaf_l", "ball_leaf_r"}},
    {"mixamo",  // Mixamo, with or without the "mixamorig:" prefix
     {"Hips",          "Spine",        "Spine1",       "Spine2",          "Neck",
      "Head",          "LeftShoulder", "LeftArm",      "LeftForeArm",     "LeftHand",
      "RightShoulder", "RightArm",     "RightForeArm", "RightHand",       "LeftUpLeg",
      "LeftLeg",       "LeftFoot",     "LeftToeBase",  "RightUpLeg",      "RightLeg",
      "RightFoot",     "RightToeBase", "HeadTop_End",  "LeftHandMiddle1", "RightHandMiddle1",
      "LeftToe_End",   "RightToe_End"}},
    {"vrm",  // VRM humanoid bone names (also the canonical names)
     {"hips",
      "spine",
      "chest",
      "upperChest",
      "neck",
      "head",
      "leftShoulder",
      "leftUpperArm",
      "leftLowerArm",
      "leftHand",
      "rightShoulder",
      "rightUpperArm",
      "rightLowerArm",
      "rightHand",
      "leftUpperLeg",
      "leftLowerLeg",
      "leftFoot",
      "leftToes",
      "rightUpperLeg",
      "rightLowerLeg",
      "rightFoot",
      "rightToes",
      "",
      "leftMiddleProximal",
      "rightMiddleProximal",
      "",
      ""}},
};

// Joints a rig must have for a fit: the pelvis, the neck and all four limbs.
constexpr int kRequired[] = {kHips,          kNeck,          kLeftUpperArm,  kLeftLowerArm,
                             kLeftHand,      kRightUpperArm, kRightLowerArm, kRightHand,
                             kLeftUpperLeg,  kLeftLowerLeg,  kLeftFoot,      kRightUpperLeg,
                             kRightLowerLeg, kRightFoot};

// Matches "Hips" to "Hips", "mixamorig:Hips" or "mixamorig1:Hips".
bool name_matches(std::string_view have, std::string_view want) {
  if (have == want) return true;
  const auto colon = have.rfind(':');
  return colon != std::string_view::npos && have.substr(colon + 1) == want;
}

int find_source(const Skeleton& sk, std::string_view want) {
  if (want.empty()) return -1;
  for (int j = 0; j < sk.size(); ++j)
    if (name_matches(sk.names[j], want)) return j;
  for (std::size_t s = 0; s < sk.sites.size(); ++s)
    if (name_matches(sk.sites[s].name, want)) return -2 - static_cast<int>(s);
  return -1;
}

}  // namespace

std::span<const RigMap> rig_maps() { return kMaps; }

const RigMap* find_rig_map(std::string_view name) {
  for (const RigMap& m : kMaps)
    if (m.name == name) return &m;
  return nullptr;
}

BoundRig bind_rig(const Skeleton& sk, const RigMap& map) {
  BoundRig b;
  b.map = &map;
  for (int t = 0; t < kTargetCount; ++t) {
    b.source[t] = find_source(sk, map.sources[t]);
    if (b.source[t] != -1) ++b.matched;
  }
  for (int t : kRequired)
    if (b.source[t] == -1) b.matched = 0;
  return b;
}

BoundRig detect_rig(const Skeleton& sk) {
  BoundRig best;
  for (const RigMap& m : kMaps) {
    BoundRig b = bind_rig(sk, m);
    if (b.matched > best.matched) best = b;
  }
  if (best.matched == 0) best.map = nullptr;
  return best;
}

PoseTargets targets_from_skeleton(const Skeleton& sk, const Motion& m, const BoundRig& rig,
                                  std::string_view source, float to_metres) {
  if (rig.map == nullptr || rig.matched == 0) fail(source, "no bone map fits this skeleton");
  if (m.num_joints != sk.size()) fail(source, "motion and skeleton joint counts differ");
  PoseTargets pt = PoseTargets::with_size(m.num_frames, m.fps);
  for (int t = 0; t < kTargetCount; ++t) pt.measured[t] = rig.source[t] != -1;
  // A tip the rig lacks continues its leaf joint's incoming bone in the leaf's own frame: at
  // the rest pose that is straight on, and it turns with the leaf (head nods, wrist bends).
  struct Tip {
    int target;
    int joint;
    Vec3 local;
  };
  std::vector<Tip> tips;
  for (int s = 0; s < kSiteCount; ++s) {
    const int t = kSiteBase + s;
    const int leaf = rig.source[skeleton().sites[s].parent];
    if (rig.source[t] != -1 || leaf < 0 || sk.parents[leaf] < 0) continue;
    const Vec3 incoming = sk.rest_rotations[leaf].conjugate() * sk.offsets[leaf];
    if (incoming.norm() < 1e-9f) continue;
    tips.push_back({t, leaf, incoming});
    pt.measured[t] = true;
  }
  std::vector<Transform> world(sk.size());
  std::vector<Vec3> sites(sk.sites.size());
  // The twist bones' world rotations, for their roll (calibrate_twist).
  std::array<std::vector<Quat>, kTwistCount> twist_rot;
  for (int b = 0; b < kTwistCount; ++b)
    if (rig.source[kTwistJoints[b]] >= 0)
      twist_rot[b].resize(static_cast<std::size_t>(m.num_frames));
  for (int f = 0; f < m.num_frames; ++f) {
    forward_kinematics(sk, m, f, world);
    site_positions(sk, world, sites);
    for (int b = 0; b < kTwistCount; ++b)
      if (!twist_rot[b].empty())
        twist_rot[b][static_cast<std::size_t>(f)] = world[rig.source[kTwistJoints[b]]].rotation;
    for (int t = 0; t < kTargetCount; ++t) {
      const int s = rig.source[t];
      if (s >= 0)
        pt.at(f, t) = world[s].translation * to_metres;
      else if (s <= -2)
        pt.at(f, t) = sites[-2 - s] * to_metres;
    }
    for (const Tip& tip : tips) {
      // Give the tip the canonical tip's length, so the target's proportions stay human.
      const float len = skeleton().sites[tip.target - kSiteBase].offset.norm();
      pt.at(f, tip.target) = pt.at(f, skeleton().sites[tip.target - kSiteBase].parent) +
                             world[tip.joint].rotation * tip.local.normalized() * len;
    }
  }
  complete_targets(pt);
  for (int b = 0; b < kTwistCount; ++b)
    if (!twist_rot[b].empty()) calibrate_twist(pt, b, twist_rot[b]);
  pt.validate(source);
  return pt;
}

}  // namespace dancecraft::motion
