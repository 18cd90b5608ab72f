#pragma once
// Keeps planted feet planted. Retargeting onto other proportions makes feet slide even where
// the source's feet were still; this pins each foot's ball (toes joint) where the source says
// it is in contact, and bends the leg to reach it with two-bone IK, keeping the foot's world
// orientation and the knee's hinge axis.
#include <span>
#include <vector>

#include "dancecraft/motion/motion.hpp"
#include "dancecraft/motion/pose_targets.hpp"
#include "dancecraft/motion/skeleton.hpp"

namespace dancecraft::motion {

struct FootContacts {
  std::vector<bool> left, right;  // per frame
};

struct ContactOptions {
  float height_m = 0.04f;            // toes within this of the clip's floor
  float speed_m_per_frame = 0.015f;  // and moving less than this (0.45 m/s at 30 fps)
  int min_frames = 3;                // shorter runs are footsteps in passing, not plants
};
FootContacts detect_contacts(const PoseTargets& targets, const ContactOptions& options = {});

struct FootLockOptions {
  int blend_frames = 4;  // frames over which a lock fades in and out
};
// Modifies the legs of a canonical-topology motion in place.
void lock_feet(const Skeleton& skeleton, Motion& motion, const FootContacts& contacts,
               const FootLockOptions& options = {});

// Where one foot's ball (toes joint) should be in one frame, and how strongly (0: free, 1: there).
struct FootGoal {
  Vec3 toes = Vec3::Zero();
  float weight = 0;
};
// The IK step of lock_feet with goals of the caller's own (e.g. a transition's, pinned where
// the frames around it put the feet): per frame, each leg reaches for its goal with two-bone
// IK, the foot keeping its world orientation and the knee its hinge axis (so a goal where
// the foot already is changes nothing). One goal per frame and foot.
void pin_feet(const Skeleton& skeleton, Motion& motion, std::span<const FootGoal> left,
              std::span<const FootGoal> right);

}  // namespace dancecraft::motion
