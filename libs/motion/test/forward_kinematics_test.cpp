#include "dancecraft/motion/forward_kinematics.hpp"

#include <gtest/gtest.h>

namespace dancecraft::motion {
namespace {

TEST(ForwardKinematics, ChainsRotationsAndOffsets) {
  Skeleton s;
  s.add_joint("root", -1, Vec3::Zero());
  s.add_joint("a", 0, Vec3(1, 0, 0));
  s.add_joint("b", 1, Vec3(1, 0, 0));
  s.sites.push_back({"tip", 2, Vec3(0, 2, 0)});
  Motion m = Motion::with_size(1, 3, 30);
  m.root_translation[0] = Vec3(0, 5, 0);
  m.rotation(0, 0) = Quat(Eigen::AngleAxisf(kPi / 2, Vec3::UnitZ()));  // x -> y
  m.rotation(0, 1) = Quat(Eigen::AngleAxisf(kPi / 2, Vec3::UnitZ()));
  std::vector<Transform> w(3);
  forward_kinematics(s, m, 0, w);
  EXPECT_LT((w[1].translation - Vec3(0, 6, 0)).norm(), 1e-6f);
  EXPECT_LT((w[2].translation - Vec3(-1, 6, 0)).norm(), 1e-6f);
  std::vector<Vec3> tips(1);
  site_positions(s, w, tips);
  // b's frame is rotated 180 degrees about z: its +y points down.
  EXPECT_LT((tips[0] - Vec3(-1, 4, 0)).norm(), 1e-5f);
}

TEST(ForwardKinematics, PerJointTranslationsOverrideOffsets) {
  Skeleton s;
  s.add_joint("root", -1, Vec3::Zero());
  s.add_joint("a", 0, Vec3(1, 0, 0));
  Motion m = Motion::with_size(1, 2, 30);
  m.joint_translation = {Vec3(0, 0, 1), Vec3(0, 3, 0)};
  std::vector<Transform> w(2);
  forward_kinematics(s, m, 0, w);
  EXPECT_LT((w[1].translation - Vec3(0, 3, 1)).norm(), 1e-6f);
}

}  // namespace
}  // namespace dancecraft::motion
