#pragma once
// World positions of the canonical joints and tips, frame by frame, as a source shows them.
// Every importer (BVH, glTF, G1 robot, Dance-with-Melody points) ends here, and one solver
// (retarget.hpp) turns targets into canonical rotations.
#include <array>
#include <string_view>
#include <vector>

#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion {

struct PoseTargets {
  float fps = 30.0f;
  int num_frames = 0;
  // frames x canonical::kTargetCount, metres, Y up, floor at y = 0, character's left = the
  // side of up x forward.
  std::vector<Vec3> positions;
  // Which targets the source really has; complete_targets() fills in the others.
  std::array<bool, canonical::kTargetCount> measured{};

  static PoseTargets with_size(int frames, float fps);
  Vec3& at(int f, int t) {
    return positions[static_cast<std::size_t>(f) * canonical::kTargetCount + t];
  }
  const Vec3& at(int f, int t) const {
    return positions[static_cast<std::size_t>(f) * canonical::kTargetCount + t];
  }
  // Throws Error naming `source` if sizes disagree, a required target (hips, upper and lower
  // limbs, hands, feet, neck) is missing, or a value is not finite.
  void validate(std::string_view source) const;
};

// Fills the targets a source lacks. A joint between two measured joints of one canonical
// chain (spine, chest, upperChest between hips and neck; a shoulder between upperChest and
// upper arm) goes on the segment between them, by canonical bone lengths. A tip that is
// missing continues its joint's incoming bone in world space.
void complete_targets(PoseTargets& targets);

// Fraction of frames in which the measured left hip lies on the character's left
// (torso up x forward, forward from the feet). Near 1 for a correctly sided source, near 0 for one
// whose sides are swapped.
float left_side_agreement(const PoseTargets& targets);

}  // namespace dancecraft::motion

namespace dancecraft::motion {
// Linear resampling of target positions to another frame rate.
PoseTargets resample_targets(const PoseTargets& targets, float fps);
}  // namespace dancecraft::motion
