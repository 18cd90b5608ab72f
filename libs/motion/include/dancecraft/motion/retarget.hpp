#pragma once
// Retargeting by world-space bone directions: the canonical skeleton's rotations are solved
// so that each bone points where the source's bone points. Twist comes from the body's own
// geometry (hip line, shoulder line, the plane of each bent elbow and knee, the foot), so it
// is consistent across sources that only give positions; the head's and hands' roll, which no
// position shows, comes from the source where it has orientations (PoseTargets::twist). The
// root path is scaled by leg length and the feet are set on the floor.
#include <array>
#include <vector>

#include "dancecraft/motion/motion.hpp"
#include "dancecraft/motion/pose_targets.hpp"

namespace dancecraft::motion {

struct FitOptions {
  // Canonical topology with other bone lengths (a per-clip fit); null means canonical.
  const Skeleton* skeleton = nullptr;
  bool scale_root_by_leg_length = true;  // scale the hips path by target/source leg length
  bool ground_feet = true;               // shift so the feet's low point is on the floor
  // Roll the head and hands as the source does where it gives their twist; off, they take
  // the smallest swing from the bone above (the baseline for twist_error_deg()).
  bool carry_twist = true;
};

// Canonical motion at the targets' frame rate.
Motion fit_to_targets(const PoseTargets& targets, const FitOptions& options = {});

// Mean angle (degrees) between each measured bone of the targets and the same bone of the
// fitted motion (bones between measured joints only, so nothing filled in is judged).
double bone_direction_error_deg(const PoseTargets& targets, const Skeleton& skeleton,
                                const Motion& motion);
// Mean distance (metres) between measured joints and the fitted motion's joints.
double joint_position_error_m(const PoseTargets& targets, const Skeleton& skeleton,
                              const Motion& motion);

// Mean angle (degrees) per twist bone between the fitted bone's roll and the source's, both
// taken across the fitted bone; -1 for a bone the targets carry no twist for.
std::array<double, kTwistCount> twist_error_deg(const PoseTargets& targets,
                                                const Skeleton& skeleton, const Motion& motion);

// Foot sliding: for each foot (toes joint), frames where it is within `contact_height_m` of
// the clip's floor are contacts; the horizontal distance it moves between two successive
// contact frames is its slide.
struct FootSkate {
  double mean_slide_cm = 0.0;  // per contact frame
  int contact_frames = 0;
};
FootSkate foot_skate(const std::vector<Vec3>& left_toes, const std::vector<Vec3>& right_toes,
                     float contact_height_m = 0.05f);
FootSkate foot_skate(const PoseTargets& targets);
FootSkate foot_skate(const Skeleton& skeleton, const Motion& canonical_motion);

}  // namespace dancecraft::motion
