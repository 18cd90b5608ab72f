#pragma once
// Local-to-world for one frame. Takes spans and owns nothing, so a caller can run it every
// frame into buffers it keeps, with no allocation.
#include <span>

#include "dancecraft/motion/motion.hpp"
#include "dancecraft/motion/skeleton.hpp"

namespace dancecraft::motion {

// World transform of every joint at frame f. world.size() must equal skeleton.size().
void forward_kinematics(const Skeleton& skeleton, const Motion& motion, int f,
                        std::span<Transform> world);
// World transform of every joint for a pose given as local rotations and root translation.
void forward_kinematics(const Skeleton& skeleton, std::span<const Quat> local_rotations,
                        const Vec3& root_translation, std::span<Transform> world);
// World positions of sites, from the joints' world transforms.
void site_positions(const Skeleton& skeleton, std::span<const Transform> world,
                    std::span<Vec3> sites);
// The rest pose's world transforms (rest rotations, rest offsets).
void rest_pose(const Skeleton& skeleton, std::span<Transform> world);

// Joint positions of a whole clip, frames x joints, for measurements and tests.
std::vector<Vec3> joint_positions(const Skeleton& skeleton, const Motion& motion);

}  // namespace dancecraft::motion
