#pragma once
// The canonical humanoid that all library motion is stored on: 22 joints named as VRM's
// humanoid bones, 5 tip sites, in metres, Y up, facing +Z, the character's left on +X, rest
// pose a T-pose with identity rest rotations (so a local rotation is the pose itself).
#include <array>
#include <string_view>

#include "dancecraft/motion/skeleton.hpp"

namespace dancecraft::motion::canonical {

enum Joint : int {
  kHips,
  kSpine,
  kChest,
  kUpperChest,
  kNeck,
  kHead,
  kLeftShoulder,
  kLeftUpperArm,
  kLeftLowerArm,
  kLeftHand,
  kRightShoulder,
  kRightUpperArm,
  kRightLowerArm,
  kRightHand,
  kLeftUpperLeg,
  kLeftLowerLeg,
  kLeftFoot,
  kLeftToes,
  kRightUpperLeg,
  kRightLowerLeg,
  kRightFoot,
  kRightToes,
  kJointCount
};
enum Site : int { kHeadTop, kLeftHandTip, kRightHandTip, kLeftToesTip, kRightToesTip, kSiteCount };

// Position targets index joints first, then sites: target(kSiteBase + kHeadTop).
inline constexpr int kSiteBase = kJointCount;
inline constexpr int kTargetCount = static_cast<int>(kJointCount) + static_cast<int>(kSiteCount);

const Skeleton& skeleton();
std::string_view joint_name(int joint);
std::string_view site_name(int site);
// Name of target t (a joint or a site).
std::string_view target_name(int target);
// The left/right counterpart of a joint (itself on the midline).
int mirror_joint(int joint);
int mirror_site(int site);
// The target a joint's bone points to in the rest pose (its main child joint or tip site).
int primary_child_target(int joint);
// Total leg length (hip to ankle) of the canonical skeleton, metres.
float leg_length();

}  // namespace dancecraft::motion::canonical
