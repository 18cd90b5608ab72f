#include "dancecraft/motion/retarget.hpp"

#include <gtest/gtest.h>

#include <random>

#include "dancecraft/motion/bvh.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/resample.hpp"
#include "dancecraft/motion/rig_map.hpp"

namespace dancecraft::motion {
namespace {

using namespace canonical;
const std::filesystem::path kData = DANCECRAFT_TEST_DATA;

// A canonical clip with smooth random joint motion, elbows and knees bent the natural way.
Motion random_canonical_clip(int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  Motion m = Motion::with_size(frames, kJointCount, 30);
  std::array<Vec3, kJointCount> phase, amp;
  for (int j = 0; j < kJointCount; ++j) {
    phase[j] = Vec3(u(rng), u(rng), u(rng)) * 3;
    amp[j] = Vec3(u(rng), u(rng), u(rng)) * 0.6f;
  }
  for (int f = 0; f < frames; ++f) {
    const float t = f / 30.0f;
    for (int j = 0; j < kJointCount; ++j) {
      const Vec3 a(amp[j].x() * std::sin(2 * t + phase[j].x()), amp[j].y() * std::sin(3 * t + phase[j].y()),
                   amp[j].z() * std::sin(1.5f * t + phase[j].z()));
      Quat q(Eigen::AngleAxisf(a.norm(), a.norm() > 0 ? Vec3(a.normalized()) : Vec3::UnitX()));
      if (j == kLeftLowerArm) q = Quat(Eigen::AngleAxisf(0.3f + 0.8f * (1 + std::sin(t)), Vec3::UnitY()));
      if (j == kRightLowerArm) q = Quat(Eigen::AngleAxisf(-0.3f - 0.8f * (1 + std::sin(t)), Vec3::UnitY()));
      if (j == kLeftLowerLeg || j == kRightLowerLeg) q = Quat(Eigen::AngleAxisf(0.3f + 0.5f * (1 + std::cos(t)), Vec3::UnitX()));
      m.rotation(f, j) = q;
    }
    m.root_translation[f] = Vec3(0.3f * std::sin(t), 0.95f, 0.2f * t);
  }
  return m;
}

PoseTargets targets_of(const Motion& m) {
  const Skeleton& sk = skeleton();
  PoseTargets pt = PoseTargets::with_size(m.num_frames, m.fps);
  pt.measured.fill(true);
  std::vector<Transform> w(sk.size());
  for (int f = 0; f < m.num_frames; ++f) {
    forward_kinematics(sk, m, f, w);
    for (int j = 0; j < kJointCount; ++j) pt.at(f, j) = w[j].translation;
    for (int s = 0; s < kSiteCount; ++s) pt.at(f, kSiteBase + s) = w[sk.sites[s].parent] * sk.sites[s].offset;
  }
  return pt;
}

TEST(Retarget, RecoversCanonicalPositionsExactly) {
  const Motion truth = random_canonical_clip(120, 3);
  const PoseTargets pt = targets_of(truth);
  FitOptions opt;
  opt.ground_feet = false;
  const Motion fit = fit_to_targets(pt, opt);
  EXPECT_LT(joint_position_error_m(pt, skeleton(), fit), 1e-4);
  EXPECT_LT(bone_direction_error_deg(pt, skeleton(), fit), 0.05);
}

TEST(Retarget, ElbowTwistFollowsTheLimbPlane) {
  // The same clip fitted twice must give the same upper-arm rotation where the elbow is bent:
  // twist is defined by geometry, not by history.
  const Motion truth = random_canonical_clip(60, 5);
  PoseTargets pt = targets_of(truth);
  const Motion fit = fit_to_targets(pt);
  const PoseTargets late = [&] {
    PoseTargets p = PoseTargets::with_size(30, 30);
    p.measured = pt.measured;
    std::copy(pt.positions.begin() + 30 * kTargetCount, pt.positions.end(), p.positions.begin());
    return p;
  }();
  const Motion fit_late = fit_to_targets(late);
  for (int f = 0; f < 30; ++f)
    EXPECT_GT(std::abs(fit.rotation(30 + f, kLeftUpperArm).dot(fit_late.rotation(f, kLeftUpperArm))), 0.9999f);
}

TEST(Retarget, GroundsTheFeet) {
  Motion truth = random_canonical_clip(90, 9);
  for (Vec3& t : truth.root_translation) t.y() += 0.5f;  // floating half a metre up
  const Motion fit = fit_to_targets(targets_of(truth));
  const auto p = joint_positions(skeleton(), fit);
  float low = 1e9f;
  for (int f = 0; f < fit.num_frames; ++f)
    low = std::min({low, p[f * kJointCount + kLeftToes].y(), p[f * kJointCount + kRightToes].y()});
  EXPECT_LT(low, 0.06f);
  EXPECT_GT(low, -0.06f);
}

TEST(Retarget, FootSkateCountsSlidingContacts) {
  std::vector<Vec3> planted(10, Vec3(0, 0, 0)), sliding(10);
  for (int f = 0; f < 10; ++f) sliding[f] = Vec3(0.01f * f, 0.0f, 0);  // 1 cm a frame
  const FootSkate s = foot_skate(planted, sliding);
  EXPECT_EQ(s.contact_frames, 18);
  EXPECT_NEAR(s.mean_slide_cm, 0.5, 1e-4);  // 9 cm over 18 contact steps
  std::vector<Vec3> lifted(10, Vec3(0, 0.5f, 0));
  lifted[0].y() = 0;
  EXPECT_EQ(foot_skate(planted, lifted).contact_frames, 9);
}

}  // namespace
}  // namespace dancecraft::motion
