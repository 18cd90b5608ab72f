#include "dancecraft/motion/forward_kinematics.hpp"

#include <cassert>

namespace dancecraft::motion {

void forward_kinematics(const Skeleton& skeleton, const Motion& motion, int f,
                        std::span<Transform> world) {
  assert(static_cast<int>(world.size()) == skeleton.size());
  const int J = skeleton.size();
  const std::size_t base = static_cast<std::size_t>(f) * static_cast<std::size_t>(J);
  const bool per_joint = !motion.joint_translation.empty();
  for (int j = 0; j < J; ++j) {
    const Transform local{motion.rotations[base + j],
                          per_joint ? motion.joint_translation[base + j]
                                    : (j == 0 ? motion.root_translation[static_cast<std::size_t>(f)]
                                              : skeleton.offsets[static_cast<std::size_t>(j)])};
    const int p = skeleton.parents[static_cast<std::size_t>(j)];
    world[static_cast<std::size_t>(j)] = p < 0 ? local : world[static_cast<std::size_t>(p)] * local;
  }
}

void forward_kinematics(const Skeleton& skeleton, std::span<const Quat> local_rotations,
                        const Vec3& root_translation, std::span<Transform> world) {
  const int J = skeleton.size();
  for (int j = 0; j < J; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const Transform local{local_rotations[u], j == 0 ? root_translation : skeleton.offsets[u]};
    const int p = skeleton.parents[u];
    world[u] = p < 0 ? local : world[static_cast<std::size_t>(p)] * local;
  }
}

void site_positions(const Skeleton& skeleton, std::span<const Transform> world,
                    std::span<Vec3> sites) {
  for (std::size_t s = 0; s < skeleton.sites.size(); ++s)
    sites[s] = world[static_cast<std::size_t>(skeleton.sites[s].parent)] * skeleton.sites[s].offset;
}

void rest_pose(const Skeleton& skeleton, std::span<Transform> world) {
  for (int j = 0; j < skeleton.size(); ++j) {
    const auto u = static_cast<std::size_t>(j);
    const Transform local{skeleton.rest_rotations[u], skeleton.offsets[u]};
    const int p = skeleton.parents[u];
    world[u] = p < 0 ? local : world[static_cast<std::size_t>(p)] * local;
  }
}

std::vector<Vec3> joint_positions(const Skeleton& skeleton, const Motion& motion) {
  const auto J = static_cast<std::size_t>(skeleton.size());
  std::vector<Vec3> out(J * static_cast<std::size_t>(motion.num_frames));
  std::vector<Transform> world(J);
  for (int f = 0; f < motion.num_frames; ++f) {
    forward_kinematics(skeleton, motion, f, world);
    for (std::size_t j = 0; j < J; ++j) out[f * J + j] = world[j].translation;
  }
  return out;
}

}  // namespace dancecraft::motion
