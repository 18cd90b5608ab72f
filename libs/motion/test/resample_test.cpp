#include "dancecraft/motion/resample.hpp"

#include <gtest/gtest.h>

namespace dancecraft::motion {
namespace {

TEST(Resample, SixtyToThirtyKeepsEveryOtherFrame) {
  Motion m = Motion::with_size(61, 2, 60);
  for (int f = 0; f < 61; ++f) {
    m.rotation(f, 1) = Quat(Eigen::AngleAxisf(0.01f * f, Vec3::UnitZ()));
    m.root_translation[f] = Vec3(f, 0, 0);
  }
  const Motion r = resample(m, 30);
  ASSERT_EQ(r.num_frames, 31);
  EXPECT_FLOAT_EQ(r.fps, 30);
  for (int k = 0; k < 31; ++k) {
    EXPECT_GT(std::abs(r.rotation(k, 1).dot(m.rotation(2 * k, 1))), 1 - 1e-6f);
    EXPECT_NEAR(r.root_translation[k].x(), 2 * k, 1e-4f);
  }
}

TEST(Resample, SlerpsBetweenFrames) {
  Motion m = Motion::with_size(2, 1, 1);  // one frame per second
  m.rotation(1, 0) = Quat(Eigen::AngleAxisf(2.0f, Vec3::UnitY()));
  const Motion r = resample(m, 4);
  ASSERT_EQ(r.num_frames, 5);
  // Constant angular speed: a quarter of the way is a quarter of the angle.
  EXPECT_NEAR(Eigen::AngleAxisf(r.rotation(1, 0)).angle(), 0.5f, 1e-5f);
  EXPECT_NEAR(Eigen::AngleAxisf(r.rotation(2, 0)).angle(), 1.0f, 1e-5f);
}

TEST(Resample, TwentyFiveToThirty) {
  Motion m = Motion::with_size(251, 1, 25);  // 10 s
  EXPECT_EQ(resample(m, 30).num_frames, 301);
}

}  // namespace
}  // namespace dancecraft::motion
