#pragma once
// Bone-name maps from each rig in the data and the rigs users bring to the canonical joints.
// A name may be matched with any "prefix:" before it ("mixamorig:Hips" matches "Hips").
#include <array>
#include <span>
#include <string_view>

#include "dancecraft/motion/motion.hpp"
#include "dancecraft/motion/pose_targets.hpp"
#include "dancecraft/motion/skeleton.hpp"

namespace dancecraft::motion {

struct RigMap {
  std::string_view name;  // "cmu-daz", "cc3", "bandai", "rigify", "ue-mannequin", "mixamo", "vrm"
  // The source joint (or site) for each canonical target; "" where the rig has none.
  std::array<std::string_view, canonical::kTargetCount> sources;
};

std::span<const RigMap> rig_maps();
const RigMap* find_rig_map(std::string_view name);

// A map bound to one skeleton: for each target, the source joint index (>= 0), a site
// (-2 - site index), or -1 for none.
struct BoundRig {
  const RigMap* map = nullptr;
  std::array<int, canonical::kTargetCount> source{};
  int matched = 0;
};
// Binds a map, or returns matched < required when the skeleton lacks a required joint.
BoundRig bind_rig(const Skeleton& skeleton, const RigMap& map);
// The map that binds every required joint with the most matches; map == nullptr if none.
BoundRig detect_rig(const Skeleton& skeleton);

// Targets of a skeletal clip through a bound map: FK per frame, mapped joints copied, tips
// the rig lacks continued along their leaf bone in that bone's own frame, then
// complete_targets(). `to_metres` scales the source's lengths; `source` names it in errors.
PoseTargets targets_from_skeleton(const Skeleton& skeleton, const Motion& motion,
                                  const BoundRig& rig, std::string_view source,
                                  float to_metres = 1.0f);

}  // namespace dancecraft::motion
