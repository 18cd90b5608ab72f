#include "dancecraft/inbetween/window.hpp"

#include <gtest/gtest.h>

#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/testing/error_of.hpp"
#include "test_clips.hpp"

namespace dancecraft::inbetween {
namespace {

TEST(WindowStarts, FollowsLafanRuleThatAWindowEndsBeforeTheLastFrame) {
  EXPECT_EQ(window_starts(100, 50, 20), (std::vector<int>{0, 20, 40}));
  // 20 + 50 == 70: LAFAN1's `while i + window < n` leaves that window out.
  EXPECT_EQ(window_starts(70, 50, 20), (std::vector<int>{0}));
  EXPECT_TRUE(window_starts(50, 50, 20).empty());
  EXPECT_TRUE(window_starts(10, 0, 20).empty());
}

TEST(FacingDirection, IsTheHipsForwardOnTheFloor) {
  const Quat yaw90(Eigen::AngleAxisf(kPi / 2, Vec3::UnitY()));
  EXPECT_TRUE(facing_direction(yaw90).isApprox(Vec3::UnitX(), 1e-5f));
  // Leaning forward does not change the facing.
  const Quat lean(Eigen::AngleAxisf(0.7f, Vec3::UnitX()));
  EXPECT_TRUE(facing_direction(yaw90 * lean).isApprox(Vec3::UnitX(), 1e-5f));
}

TEST(CanonicalWindow, CentresOnMeanRootXzAndFacesPlusXAtTheFacingFrame) {
  for (float yaw : {0.0f, 37.0f, 135.0f, -170.0f, 180.0f}) {
    const motion::Motion clip = test::walking_clip(120, yaw, Vec3(3.0f, 0.0f, -7.0f));
    const motion::Motion w = canonical_window(clip, 20, 65, 9);
    ASSERT_EQ(w.num_frames, 65);
    Vec3 mean = Vec3::Zero();
    for (const Vec3& p : w.root_translation) mean += p;
    mean /= 65.0f;
    EXPECT_NEAR(mean.x(), 0.0f, 1e-4f) << yaw;
    EXPECT_NEAR(mean.z(), 0.0f, 1e-4f) << yaw;
    EXPECT_TRUE(facing_direction(w.rotation(9, 0)).isApprox(Vec3::UnitX(), 1e-4f)) << yaw;
    // It walks forward, so after the turn it walks along +X.
    const Vec3 step = w.root_translation[10] - w.root_translation[9];
    EXPECT_GT(step.x(), 0.0f) << yaw;
    EXPECT_NEAR(step.z(), 0.0f, 1e-4f) << yaw;
  }
}

TEST(CanonicalWindow, IsRigidAndKeepsHeightsAndLocalPoses) {
  const motion::Motion clip = test::walking_clip(100, 60.0f, Vec3(1.0f, 0.0f, 2.0f));
  const motion::Motion w = canonical_window(clip, 10, 50, 9);
  const auto& skeleton = motion::canonical::skeleton();
  const auto before = motion::joint_positions(skeleton, clip.slice(10, 60));
  const auto after = motion::joint_positions(skeleton, w);
  const std::size_t J = static_cast<std::size_t>(skeleton.size());
  // Distances between any two joints of two frames are kept; heights are kept.
  for (std::size_t a : {std::size_t{0}, J * 7 + 9, J * 30 + 16})
    for (std::size_t b : {J * 3 + 13, J * 49 + 21}) {
      EXPECT_NEAR((before[a] - before[b]).norm(), (after[a] - after[b]).norm(), 1e-4f);
      EXPECT_NEAR(before[a].y(), after[a].y(), 1e-5f);
    }
  // Joints other than the root keep their local rotations.
  EXPECT_TRUE(w.rotation(5, motion::canonical::kLeftUpperArm)
                  .isApprox(clip.rotation(15, motion::canonical::kLeftUpperArm)));
}

TEST(CanonicalWindow, MakesEveryJointsQuaternionsContinuousInSign) {
  motion::Motion clip = test::walking_clip(60, 10.0f, Vec3::Zero());
  for (int f = 0; f < 60; f += 3) clip.rotation(f, 7).coeffs() *= -1.0f;  // same poses
  const motion::Motion w = canonical_window(clip, 0, 50, 9);
  for (int f = 1; f < 50; ++f)
    for (int j = 0; j < w.num_joints; ++j) {
      EXPECT_GE(w.rotation(f, j).dot(w.rotation(f - 1, j)), 0.0f) << f << " " << j;
      // The same rotations (the root's is turned by the window's yaw).
      if (j > 0) {
        EXPECT_NEAR(w.rotation(f, j).angularDistance(clip.rotation(f, j)), 0.0f, 1e-3f);
      }
    }
}

TEST(CanonicalWindow, RefusesRangesOutsideTheClip) {
  const motion::Motion clip = test::walking_clip(40, 0.0f, Vec3::Zero());
  EXPECT_NE(testing_support::error_of([&] {
              canonical_window(clip, 0, 41, 9);
            }).find("do not fit a clip of 40 frames"),
            std::string::npos);
  EXPECT_NE(testing_support::error_of([&] { canonical_window(clip, 0, 20, 20); }), "");
  EXPECT_NE(testing_support::error_of([&] { canonical_window(clip, -1, 20, 9); }), "");
}

}  // namespace
}  // namespace dancecraft::inbetween
