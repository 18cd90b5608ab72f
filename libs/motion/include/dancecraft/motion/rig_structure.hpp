#pragma once
// Which bone of an avatar is which canonical joint, read from the skeleton's shape when its
// bone names say nothing (a COLLADA export's "leg_joint_L_1", "Bone.004" chains, names in any
// language). The same rules and constants as the web client's mapByStructure and mapRig
// (web/src/rig-structure.js), so an avatar the page dances by its shape dances the same in an
// exported GLB.
//
// The rest pose says it all for a humanoid standing up (Y up): the hips are the joint where
// two chains go down to the floor (the legs) and one goes up; the chain from the hips to the
// highest joint is the spine, neck and head, and the joint on it where two chains reach out
// sideways carries the arms; along a leg the ankle is the joint above the toes and the knee
// the one halfway down; along an arm the wrist is where the fingers branch (or where an arm's
// proportions put it). Left and right: the toes point forward (+Z where a rig has none) and
// the character's left is up x forward. Bones that skin nothing are not candidates.
#include <array>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/core/math.hpp"
#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion {

struct RigJoint {
  std::string name;
  int parent = -1;               // index into the joints; -1 (or out of range) for a root
  Vec3 position = Vec3::Zero();  // rest pose, world, Y up
  bool weighted = true;          // false: no vertex follows it (IK target, pole, control bone)
};

// A skeleton with more joints is refused by the structure (its names may still map it), so a
// hostile file cannot keep the mapper busy. Rigs have tens to a few hundred (VALID: 114).
inline constexpr std::size_t kMaxStructureJoints = 2000;

enum class MappedBy { kNames, kStructure };

struct RigMap {
  std::array<int, canonical::kJointCount> bone{};  // index into the joints, or -1
  std::vector<int> missing;                        // canonical joints with no bone
  MappedBy by = MappedBy::kStructure;
};

// The map from the skeleton's shape alone, or an Error "source: not a humanoid skeleton
// (why)". Parents out of range are roots; a parent chain that loops is cut.
RigMap map_by_structure(std::span<const RigJoint> joints, std::string_view source);

struct MapRigOptions {
  // Where the named hips carry neither named thigh (Quaternius' CharacterArmature names its
  // spine root "Hips" and hangs the legs from "Body"), the structure's hips, spine, chest and
  // upper chest replace the named ones, as in the browser, whose rig would leave the legs
  // behind. The GLB exporter turns this off: it carries such thighs with the named hips.
  bool hips_carry_legs = true;
};

// The bone names where they are known (guess_humanoid), the structure filling the joints the
// names miss with bones not already taken; by structure alone when the names do not read a
// humanoid. An Error naming `source` and both reasons when neither does.
RigMap map_rig(std::span<const RigJoint> joints, std::string_view source,
               const MapRigOptions& options = {});

}  // namespace dancecraft::motion
