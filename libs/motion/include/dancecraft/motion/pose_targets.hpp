#pragma once
// World positions of the canonical joints and tips, frame by frame, as a source shows them.
// Every importer (BVH, glTF, G1 robot, Dance-with-Melody points) ends here, and one solver
// (retarget.hpp) turns targets into canonical rotations.
#include <array>
#include <string_view>
#include <vector>

#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion {

// The bones whose roll about themselves positions cannot show: the head's yaw about the neck
// and each hand's roll about the forearm (pronation). Sources with orientations give it.
enum TwistBone : int { kTwistHead, kTwistLeftHand, kTwistRightHand, kTwistCount };
inline constexpr int kTwistJoints[kTwistCount] = {canonical::kHead, canonical::kLeftHand,
                                                  canonical::kRightHand};

struct PoseTargets {
  float fps = 30.0f;
  int num_frames = 0;
  // frames x canonical::kTargetCount, metres, Y up, floor at y = 0, character's left = the
  // side of up x forward.
  std::vector<Vec3> positions;
  // Which targets the source really has; complete_targets() fills in the others.
  std::array<bool, canonical::kTargetCount> measured{};
  // frames x kTwistCount unit world directions across each twist bone, where the source gives
  // orientations (empty otherwise): for the head its left, for a hand the forearm's hinge axis
  // as the hand carries it (twist_reference() is the body's own version of each).
  std::vector<Vec3> twist;
  std::array<bool, kTwistCount> twist_measured{};

  bool has_twist(int b) const {
    return !twist.empty() && twist_measured[static_cast<std::size_t>(b)];
  }
  Vec3& twist_at(int f, int b) { return twist[static_cast<std::size_t>(f) * kTwistCount + b]; }
  const Vec3& twist_at(int f, int b) const {
    return twist[static_cast<std::size_t>(f) * kTwistCount + b];
  }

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

// The body's own direction across twist bone `b` at frame f, from positions alone: the
// shoulder line for the head, the bent elbow's hinge axis ((upper arm) x (forearm)) for a
// hand; both made perpendicular to the bone. `weight` (0..1) says how well the positions
// define it (0 for a straight arm). It is what a solver without twist gives the bone, and what
// calibrate_twist() takes as the source's neutral roll.
Vec3 twist_reference(const PoseTargets& targets, int f, int b, float& weight);

// Fills `targets.twist` for bone b from a source joint's world rotations (frames of them):
// the direction across the bone that is fixed in the source joint's own frame and, over the
// clip, agrees best with twist_reference(). The source's rest pose need not be known (Bandai's
// all-zero pose is no T-pose): the clip itself says which of the joint's axes is "neutral".
// A clip where no frame defines the reference (arms straight throughout) leaves b unmeasured.
void calibrate_twist(PoseTargets& targets, int b, const std::vector<Quat>& source_rotations);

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
