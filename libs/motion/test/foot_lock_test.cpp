#include "dancecraft/motion/foot_lock.hpp"

#include <gtest/gtest.h>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/retarget.hpp"

namespace dancecraft::motion {
namespace {

using namespace canonical;

// Hips glide 10 cm forward over a second with the legs slightly bent and unchanging: the feet
// slide with them unless locked.
Motion gliding_clip() {
  Motion m = Motion::with_size(31, kJointCount, 30);
  for (int f = 0; f < 31; ++f) {
    m.root_translation[f] = Vec3(0, 0.93f, 0.1f * f / 30.0f);
    for (int up : {kLeftUpperLeg, kRightUpperLeg}) {
      m.rotation(f, up) = Quat(Eigen::AngleAxisf(-0.2f, Vec3::UnitX()));
      m.rotation(f, up + 1) = Quat(Eigen::AngleAxisf(0.4f, Vec3::UnitX()));
      m.rotation(f, up + 2) = Quat(Eigen::AngleAxisf(-0.2f, Vec3::UnitX()));
    }
  }
  return m;
}

TEST(FootLock, PinsPlantedFeetAndKeepsBoneLengths) {
  Motion m = gliding_clip();
  const FootSkate before = foot_skate(skeleton(), m);
  FootContacts c{std::vector<bool>(31, true), std::vector<bool>(31, true)};
  lock_feet(skeleton(), m, c);
  const FootSkate after = foot_skate(skeleton(), m);
  EXPECT_GT(before.mean_slide_cm, 0.3);
  EXPECT_LT(after.mean_slide_cm, 0.05 * before.mean_slide_cm);
  // Rigid skeleton: FK keeps bone lengths, and the hips did not move.
  const auto p = joint_positions(skeleton(), m);
  for (int f = 0; f < 31; ++f)
    EXPECT_LT((p[f * kJointCount + kHips] - m.root_translation[f]).norm(), 1e-6f);
}

TEST(FootLock, LeavesSwingingFeetAlone) {
  Motion m = gliding_clip();
  const Motion original = m;
  FootContacts none{std::vector<bool>(31, false), std::vector<bool>(31, false)};
  lock_feet(skeleton(), m, none);
  for (std::size_t i = 0; i < m.rotations.size(); ++i)
    EXPECT_EQ(m.rotations[i].coeffs(), original.rotations[i].coeffs());
}

// Goals where the feet already are change nothing, even on a twisted leg: the knee keeps its
// hinge axis.
TEST(FootLock, PinsWhereTheFeetAlreadyAreChangeNothing) {
  Motion m = gliding_clip();
  for (int f = 0; f < 31; ++f)  // a twisted thigh
    m.rotation(f, kLeftUpperLeg) =
        (m.rotation(f, kLeftUpperLeg) * Quat(Eigen::AngleAxisf(0.5f, Vec3::UnitY()))).normalized();
  const Motion original = m;
  const auto p = joint_positions(skeleton(), m);
  std::vector<FootGoal> left(31), right(31);
  for (int f = 0; f < 31; ++f) {
    left[f] = {p[f * kJointCount + kLeftToes], 1.0f};
    right[f] = {p[f * kJointCount + kRightToes], 1.0f};
  }
  pin_feet(skeleton(), m, left, right);
  for (std::size_t i = 0; i < m.rotations.size(); ++i)
    EXPECT_LT(m.rotations[i].angularDistance(original.rotations[i]), 1e-3f) << i;
  EXPECT_THROW(pin_feet(skeleton(), m, std::span(left).first(30), right), Error);
}

TEST(FootLock, DetectsContactsFromLowSlowFeet) {
  PoseTargets pt = PoseTargets::with_size(20, 30);
  pt.measured.fill(true);
  for (int f = 0; f < 20; ++f) {
    pt.at(f, kLeftToes) = Vec3(0, 0.01f, 0);          // planted
    pt.at(f, kRightToes) = Vec3(0.1f * f, 0.01f, 0);  // sliding fast
  }
  pt.at(10, kLeftToes).y() = 0.3f;  // one frame lifted
  const FootContacts c = detect_contacts(pt);
  EXPECT_TRUE(c.left[0]);
  EXPECT_FALSE(c.left[10]);
  EXPECT_FALSE(c.right[5]);
}

}  // namespace
}  // namespace dancecraft::motion
