#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion::canonical {
namespace {

constexpr std::array<std::string_view, kJointCount> kJointNames = {
    "hips",          "spine",         "chest",         "upperChest",    "neck",
    "head",          "leftShoulder",  "leftUpperArm",  "leftLowerArm",  "leftHand",
    "rightShoulder", "rightUpperArm", "rightLowerArm", "rightHand",     "leftUpperLeg",
    "leftLowerLeg",  "leftFoot",      "leftToes",      "rightUpperLeg", "rightLowerLeg",
    "rightFoot",     "rightToes"};
constexpr std::array<std::string_view, kSiteCount> kSiteNames = {
    "headTop", "leftHandTip", "rightHandTip", "leftToesTip", "rightToesTip"};

// Proportions of a 1.72 m adult; the foot's toe bone continues the foot's direction so that
// a tip continued along a source's leaf bone matches it at rest.
Skeleton build() {
  Skeleton s;
  s.add_joint("hips", -1, Vec3(0, 0.95f, 0));
  s.add_joint("spine", kHips, Vec3(0, 0.10f, 0));
  s.add_joint("chest", kSpine, Vec3(0, 0.12f, 0));
  s.add_joint("upperChest", kChest, Vec3(0, 0.12f, 0));
  s.add_joint("neck", kUpperChest, Vec3(0, 0.13f, 0));
  s.add_joint("head", kNeck, Vec3(0, 0.10f, 0));
  for (float side : {1.0f, -1.0f}) {
    const int sh = s.add_joint(side > 0 ? "leftShoulder" : "rightShoulder", kUpperChest,
                               Vec3(side * 0.03f, 0.09f, 0));
    const int ua =
        s.add_joint(side > 0 ? "leftUpperArm" : "rightUpperArm", sh, Vec3(side * 0.15f, 0, 0));
    const int la =
        s.add_joint(side > 0 ? "leftLowerArm" : "rightLowerArm", ua, Vec3(side * 0.28f, 0, 0));
    s.add_joint(side > 0 ? "leftHand" : "rightHand", la, Vec3(side * 0.25f, 0, 0));
  }
  for (float side : {1.0f, -1.0f}) {
    const int ul = s.add_joint(side > 0 ? "leftUpperLeg" : "rightUpperLeg", kHips,
                               Vec3(side * 0.09f, -0.05f, 0));
    const int ll = s.add_joint(side > 0 ? "leftLowerLeg" : "rightLowerLeg", ul, Vec3(0, -0.42f, 0));
    const int ft = s.add_joint(side > 0 ? "leftFoot" : "rightFoot", ll, Vec3(0, -0.41f, 0));
    s.add_joint(side > 0 ? "leftToes" : "rightToes", ft, Vec3(0, -0.05f, 0.13f));
  }
  s.sites.push_back({"headTop", kHead, Vec3(0, 0.20f, 0)});
  s.sites.push_back({"leftHandTip", kLeftHand, Vec3(0.18f, 0, 0)});
  s.sites.push_back({"rightHandTip", kRightHand, Vec3(-0.18f, 0, 0)});
  const Vec3 toe = Vec3(0, -0.05f, 0.13f).normalized() * 0.05f;
  s.sites.push_back({"leftToesTip", kLeftToes, toe});
  s.sites.push_back({"rightToesTip", kRightToes, toe});
  s.validate("canonical skeleton");
  return s;
}

}  // namespace

const Skeleton& skeleton() {
  static const Skeleton s = build();
  return s;
}

std::string_view joint_name(int joint) { return kJointNames[static_cast<std::size_t>(joint)]; }
std::string_view site_name(int site) { return kSiteNames[static_cast<std::size_t>(site)]; }
std::string_view target_name(int t) {
  return t < kSiteBase ? joint_name(t) : site_name(t - kSiteBase);
}

int mirror_joint(int j) {
  if (j >= kLeftShoulder && j <= kLeftHand) return j + 4;
  if (j >= kRightShoulder && j <= kRightHand) return j - 4;
  if (j >= kLeftUpperLeg && j <= kLeftToes) return j + 4;
  if (j >= kRightUpperLeg && j <= kRightToes) return j - 4;
  return j;
}

int mirror_site(int s) {
  switch (s) {
    case kLeftHandTip:
      return kRightHandTip;
    case kRightHandTip:
      return kLeftHandTip;
    case kLeftToesTip:
      return kRightToesTip;
    case kRightToesTip:
      return kLeftToesTip;
    default:
      return s;
  }
}

int primary_child_target(int j) {
  switch (j) {
    case kHips:
      return kSpine;
    case kSpine:
      return kChest;
    case kChest:
      return kUpperChest;
    case kUpperChest:
      return kNeck;
    case kNeck:
      return kHead;
    case kHead:
      return kSiteBase + kHeadTop;
    case kLeftHand:
      return kSiteBase + kLeftHandTip;
    case kRightHand:
      return kSiteBase + kRightHandTip;
    case kLeftToes:
      return kSiteBase + kLeftToesTip;
    case kRightToes:
      return kSiteBase + kRightToesTip;
    default:
      return j + 1;  // limbs are stored as chains
  }
}

float leg_length() {
  const Skeleton& s = skeleton();
  return s.offsets[kLeftLowerLeg].norm() + s.offsets[kLeftFoot].norm();
}

}  // namespace dancecraft::motion::canonical
