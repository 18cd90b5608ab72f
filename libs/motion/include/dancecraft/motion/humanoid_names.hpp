#pragma once
// Which bone of an avatar is which canonical joint, from the bone names alone: Mixamo (with
// or without "mixamorig:"), Ready Player Me, UE4 mannequin / Mesh2Motion, Quaternius, Rigify
// and VALID/Rocketbox rigs. The same rules as the web client's guessHumanoid
// (web/src/bone-map.js), so an avatar dances the same in the browser and in an exported GLB.
// VRM avatars carry their own humanoid map and need no guess.
#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion {

enum class Side { kNone, kLeft, kRight };

struct SplitName {
  Side side = Side::kNone;
  std::string base;  // lower case, no separators: "upperarm", "spine1"
};
// "mixamorig:LeftForeArm" -> left "forearm"; "thigh.l_Armature" -> left "thigh".
SplitName split_bone_name(std::string_view name);

struct HumanoidGuess {
  std::array<int, canonical::kJointCount> bone{};  // index into the names given, or -1
  std::vector<int> missing;                        // canonical joints with no bone
  std::vector<int> lacking;  // the required ones among them (empty: a usable humanoid)
};
// Joints an avatar must have for a dance to make sense on it.
std::span<const int> required_humanoid_joints();
HumanoidGuess guess_humanoid(std::span<const std::string> bone_names);
// guess_humanoid, or an Error "source: not a humanoid rig ... (no bone for ...)".
HumanoidGuess require_humanoid(std::span<const std::string> bone_names, std::string_view source);

}  // namespace dancecraft::motion
