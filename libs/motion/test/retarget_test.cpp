#include "dancecraft/motion/retarget.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dancecraft/core/error.hpp"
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
      const Vec3 a(amp[j].x() * std::sin(2 * t + phase[j].x()),
                   amp[j].y() * std::sin(3 * t + phase[j].y()),
                   amp[j].z() * std::sin(1.5f * t + phase[j].z()));
      Quat q(Eigen::AngleAxisf(a.norm(), a.norm() > 0 ? Vec3(a.normalized()) : Vec3::UnitX()));
      if (j == kLeftLowerArm)
        q = Quat(Eigen::AngleAxisf(0.3f + 0.8f * (1 + std::sin(t)), Vec3::UnitY()));
      if (j == kRightLowerArm)
        q = Quat(Eigen::AngleAxisf(-0.3f - 0.8f * (1 + std::sin(t)), Vec3::UnitY()));
      if (j == kLeftLowerLeg || j == kRightLowerLeg)
        q = Quat(Eigen::AngleAxisf(0.3f + 0.5f * (1 + std::cos(t)), Vec3::UnitX()));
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
    for (int s = 0; s < kSiteCount; ++s)
      pt.at(f, kSiteBase + s) = w[sk.sites[s].parent] * sk.sites[s].offset;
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
    EXPECT_GT(
        std::abs(fit.rotation(30 + f, kLeftUpperArm).dot(fit_late.rotation(f, kLeftUpperArm))),
        0.9999f);
}

// The canonical clip with each hand rolling about its forearm and the head turning about
// the neck by up to 0.8 rad, as a source with orientations shows them.
Motion rolling_clip(int frames, unsigned seed) {
  Motion m = random_canonical_clip(frames, seed);
  for (int f = 0; f < frames; ++f) {
    const float t = f / 30.0f;
    m.rotation(f, kLeftHand) = Quat(Eigen::AngleAxisf(0.8f * std::sin(1.7f * t), Vec3::UnitX())) *
                               Quat(Eigen::AngleAxisf(0.2f * std::sin(t), Vec3::UnitZ()));
    m.rotation(f, kRightHand) = Quat(Eigen::AngleAxisf(-0.7f * std::cos(1.3f * t), Vec3::UnitX()));
    m.rotation(f, kHead) = Quat(Eigen::AngleAxisf(0.8f * std::sin(1.1f * t), Vec3::UnitY())) *
                           Quat(Eigen::AngleAxisf(0.2f * std::sin(2 * t), Vec3::UnitX()));
  }
  return m;
}

// Largest angle (degrees) by which fitted-to-source world rotation of joint j strays from its
// value at frame 0: a twist carried over leaves one constant offset (the neutral roll).
float stray_deg(const Motion& source, const Motion& fitted, int j) {
  const Skeleton& sk = skeleton();
  std::vector<Transform> ws(sk.size()), wf(sk.size());
  Quat first = Quat::Identity();
  float worst = 0;
  for (int f = 0; f < source.num_frames; ++f) {
    forward_kinematics(sk, source, f, ws);
    forward_kinematics(sk, fitted, f, wf);
    const Quat rel = wf[j].rotation.conjugate() * ws[j].rotation;
    if (f == 0) first = rel;
    worst = std::max(worst, static_cast<float>(first.angularDistance(rel) * 180 / 3.14159265));
  }
  return worst;
}

TEST(Retarget, HeadAndHandRollCarriedFromASourceWithOrientations) {
  const Motion source = rolling_clip(150, 11);
  const BoundRig rig = bind_rig(skeleton(), *find_rig_map("vrm"));
  const PoseTargets pt = targets_from_skeleton(skeleton(), source, rig, "rolling clip");
  for (int b = 0; b < kTwistCount; ++b) EXPECT_TRUE(pt.has_twist(b)) << b;
  FitOptions carried, dropped;
  carried.ground_feet = dropped.ground_feet = false;
  dropped.carry_twist = false;
  const Motion with = fit_to_targets(pt, carried);
  const Motion without = fit_to_targets(pt, dropped);
  for (int j : {kHead, kLeftHand, kRightHand}) {
    EXPECT_LT(stray_deg(source, with, j), 1.0f) << joint_name(j);
    EXPECT_GT(stray_deg(source, without, j), 40.0f) << joint_name(j);
  }
  // Positions are the same either way: the roll turns the bone about itself.
  EXPECT_LT(joint_position_error_m(pt, skeleton(), with), 1e-4);
  EXPECT_NEAR(bone_direction_error_deg(pt, skeleton(), with),
              bone_direction_error_deg(pt, skeleton(), without), 1e-3);
  const auto err_with = twist_error_deg(pt, skeleton(), with);
  const auto err_without = twist_error_deg(pt, skeleton(), without);
  for (int b = 0; b < kTwistCount; ++b) {
    EXPECT_LT(err_with[b], 0.1) << b;
    EXPECT_GT(err_without[b], 15.0) << b;
  }
}

TEST(Retarget, PositionsAloneGiveNoTwistAndTheSameFit) {
  const PoseTargets pt = targets_of(rolling_clip(60, 2));
  for (int b = 0; b < kTwistCount; ++b) EXPECT_FALSE(pt.has_twist(b));
  FitOptions dropped;
  dropped.carry_twist = false;
  const Motion a = fit_to_targets(pt), b = fit_to_targets(pt, dropped);
  for (int f = 0; f < a.num_frames; ++f)
    for (int j = 0; j < kJointCount; ++j)
      EXPECT_GT(std::abs(a.rotation(f, j).dot(b.rotation(f, j))), 0.99999f);
  for (double e : twist_error_deg(pt, skeleton(), a)) EXPECT_EQ(e, -1.0);
}

TEST(Retarget, StraightArmsThroughoutLeaveTheHandsRollUnmeasured) {
  // No frame bends an elbow, so no frame says which roll of the hand is neutral.
  Motion m = rolling_clip(60, 4);
  for (int f = 0; f < m.num_frames; ++f)
    m.rotation(f, kLeftLowerArm) = m.rotation(f, kRightLowerArm) = Quat::Identity();
  const PoseTargets pt =
      targets_from_skeleton(skeleton(), m, bind_rig(skeleton(), *find_rig_map("vrm")), "straight");
  EXPECT_TRUE(pt.has_twist(kTwistHead));
  EXPECT_FALSE(pt.has_twist(kTwistLeftHand));
  EXPECT_FALSE(pt.has_twist(kTwistRightHand));
  EXPECT_NO_THROW(fit_to_targets(pt));
}

TEST(Retarget, TwistSurvivesResamplingAndIsChecked) {
  const Motion source = rolling_clip(90, 6);
  PoseTargets pt = targets_from_skeleton(skeleton(), source,
                                         bind_rig(skeleton(), *find_rig_map("vrm")), "rolling");
  const PoseTargets half = resample_targets(pt, 15.0f);
  ASSERT_EQ(half.twist.size(), static_cast<std::size_t>(half.num_frames) * kTwistCount);
  EXPECT_EQ(half.twist_measured, pt.twist_measured);
  for (const Vec3& v : half.twist) EXPECT_NEAR(v.norm(), 1.0f, 1e-4f);
  pt.twist_at(7, kTwistLeftHand) = Vec3(std::nanf(""), 0, 0);
  EXPECT_THROW(pt.validate("bad twist"), Error);
  pt.twist.pop_back();
  EXPECT_THROW(pt.validate("short twist"), Error);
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
