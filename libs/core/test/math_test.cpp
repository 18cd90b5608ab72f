#include "dancecraft/core/math.hpp"

#include <gtest/gtest.h>

#include <random>

namespace dancecraft {
namespace {

TEST(Math, EulerOrderMattersAndMatchesAxisProducts) {
  const Quat zxy = quat_from_euler_deg({2, 0, 1}, {30, 40, 50});
  const Quat expected = Quat(Eigen::AngleAxisf(deg_to_rad(30), Vec3::UnitZ())) *
                        Quat(Eigen::AngleAxisf(deg_to_rad(40), Vec3::UnitX())) *
                        Quat(Eigen::AngleAxisf(deg_to_rad(50), Vec3::UnitY()));
  EXPECT_NEAR(std::abs(zxy.dot(expected)), 1.0f, 1e-6f);
  const Quat xyz = quat_from_euler_deg({0, 1, 2}, {30, 40, 50});
  EXPECT_LT(std::abs(zxy.dot(xyz)), 0.999f);
}

TEST(Math, EulerRoundTripForEveryOrder) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> d(-179.0f, 179.0f);
  const EulerOrder orders[] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& order : orders) {
    for (int i = 0; i < 200; ++i) {
      const Quat q = quat_from_euler_deg(order, {d(rng), d(rng), d(rng)});
      const Quat back = quat_from_euler_deg(order, euler_deg_from_quat(order, q));
      EXPECT_GT(std::abs(q.dot(back)), 1.0f - 1e-6f);
    }
  }
}

TEST(Math, AlignTwoAxesMapsPrimaryExactly) {
  const Vec3 rp = Vec3::UnitX();
  const Vec3 rs = Vec3::UnitY();
  const Vec3 p = Vec3(1, 2, 3).normalized();
  const Vec3 s = Vec3(0, 0, 1);
  const Quat r = align_two_axes(rp, rs, p, s);
  EXPECT_LT((r * rp - p).norm(), 1e-6f);
  // The secondary lands in the plane of (p, s), on the side of s.
  const Vec3 rs_out = r * rs;
  EXPECT_NEAR(rs_out.dot(p.cross(s).normalized()), 0.0f, 1e-6f);
  EXPECT_GT(rs_out.dot(s), 0.0f);
}

TEST(Math, AngleDegIsPreciseForSmallAngles) {
  const Vec3 a = Vec3::UnitX();
  const Vec3 b = Vec3(1, std::tan(deg_to_rad(0.01f)), 0);
  EXPECT_NEAR(angle_deg(a, b), 0.01f, 1e-5f);
  EXPECT_NEAR(angle_deg(a, -a), 180.0f, 1e-4f);
  EXPECT_EQ(angle_deg(a, Vec3::Zero()), 0.0f);
}

TEST(Math, TransformComposes) {
  const Transform parent{Quat(Eigen::AngleAxisf(kPi / 2, Vec3::UnitZ())), Vec3(1, 0, 0)};
  const Transform child{Quat::Identity(), Vec3(1, 0, 0)};
  const Vec3 p = (parent * child) * Vec3::Zero();
  EXPECT_LT((p - Vec3(1, 1, 0)).norm(), 1e-6f);
}

}  // namespace
}  // namespace dancecraft
