#include "dancecraft/inbetween/baselines.hpp"

#include <gtest/gtest.h>

#include "test_clips.hpp"

namespace dancecraft::inbetween {
namespace {

TEST(ZeroVelocity, HoldsTheLastPastFrame) {
  motion::Motion m = test::walking_clip(30, 10.0f, Vec3::Zero());
  const motion::Motion original = m;
  ZeroVelocity{}.fill(m, 10, 5);
  for (int f = 10; f < 15; ++f) {
    EXPECT_TRUE(
        m.root_translation[static_cast<std::size_t>(f)].isApprox(original.root_translation[9]));
    for (int j = 0; j < m.num_joints; ++j)
      EXPECT_TRUE(m.rotation(f, j).isApprox(original.rotation(9, j)));
  }
  // Known frames are untouched.
  EXPECT_TRUE(m.rotation(15, 7).isApprox(original.rotation(15, 7)));
  EXPECT_TRUE(m.root_translation[15].isApprox(original.root_translation[15]));
}

TEST(Interpolation, LerpsTheRootAndSlerpsEveryJointAtEvenSteps) {
  motion::Motion m = motion::Motion::with_size(5, motion::canonical::kJointCount, 30.0f);
  for (int f = 0; f < 5; ++f)
    for (int j = 0; j < m.num_joints; ++j) m.rotation(f, j) = Quat::Identity();
  m.rotation(0, 3) = Quat::Identity();
  m.rotation(4, 3) = Quat(Eigen::AngleAxisf(kPi / 2, Vec3::UnitZ()));
  // The same rotation written with the other sign: the short way is no motion at all.
  const Quat q(Eigen::AngleAxisf(0.4f, Vec3::UnitY()));
  m.rotation(0, 5) = q;
  m.rotation(4, 5) = Quat(-q.w(), -q.x(), -q.y(), -q.z());
  m.root_translation[0] = Vec3(0, 1, 0);
  m.root_translation[4] = Vec3(4, 1, 8);
  Interpolation{}.fill(m, 1, 3);
  for (int i = 0; i < 3; ++i) {
    const float t = (i + 1) / 4.0f;
    EXPECT_NEAR(m.rotation(1 + i, 3).angularDistance(Quat::Identity()), t * kPi / 2, 1e-5f);
    EXPECT_NEAR(m.rotation(1 + i, 5).angularDistance(q), 0.0f, 1e-4f);
    EXPECT_TRUE(
        m.root_translation[static_cast<std::size_t>(1 + i)].isApprox(Vec3(4 * t, 1, 8 * t)));
  }
}

}  // namespace
}  // namespace dancecraft::inbetween
