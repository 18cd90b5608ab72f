#pragma once
// Keeps planted feet planted. Retargeting onto other proportions makes feet slide even where
// the source's feet were still; this pins each foot's ball (toes joint) where the source says
// it is in contact, and bends the leg to reach it with two-bone IK, keeping the foot's world
// orientation and the knee's hinge axis.
#include <vector>

#include "dancecraft/motion/motion.hpp"
#include "dancecraft/motion/pose_targets.hpp"
#include "dancecraft/motion/skeleton.hpp"

namespace dancecraft::motion {

struct FootContacts {
  std::vector<bool> left, right;  // per frame
};

struct ContactOptions {
  float height_m = 0.04f;          // toes within this of the clip's floor
  float speed_m_per_frame = 0.015f;  // and moving less than this (0.45 m/s at 30 fps)
  int min_frames = 3;              // shorter runs are footsteps in passing, not plants
};
FootContacts detect_contacts(const PoseTargets& targets, const ContactOptions& options = {});

struct FootLockOptions {
  int blend_frames = 4;  // frames over which a lock fades in and out
};
// Modifies the legs of a canonical-topology motion in place.
void lock_feet(const Skeleton& skeleton, Motion& motion, const FootContacts& contacts,
               const FootLockOptions& options = {});

}  // namespace dancecraft::motion
