#include "dancecraft/motion/mirror.hpp"

#include <gtest/gtest.h>

#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::motion {
namespace {

using namespace canonical;

TEST(Mirror, ReflectsJointPositionsAndSwapsSides) {
  Motion m = Motion::with_size(1, kJointCount, 30);
  m.root_translation[0] = Vec3(0.3f, 0.9f, 0.1f);
  m.rotation(0, kLeftUpperArm) = Quat(Eigen::AngleAxisf(1.0f, Vec3(0.2f, 0.5f, 0.7f).normalized()));
  m.rotation(0, kSpine) = Quat(Eigen::AngleAxisf(0.4f, Vec3(1, 2, 3).normalized()));
  const Motion r = mirror_canonical(m);
  const auto a = joint_positions(skeleton(), m);
  const auto b = joint_positions(skeleton(), r);
  for (int j = 0; j < kJointCount; ++j) {
    const Vec3 expect(-a[j].x(), a[j].y(), a[j].z());
    EXPECT_LT((b[mirror_joint(j)] - expect).norm(), 1e-5f) << joint_name(j);
  }
  // Mirroring twice is the identity.
  const Motion rr = mirror_canonical(r);
  for (std::size_t i = 0; i < m.rotations.size(); ++i)
    EXPECT_GT(std::abs(rr.rotations[i].dot(m.rotations[i])), 1 - 1e-6f);
}

}  // namespace
}  // namespace dancecraft::motion
