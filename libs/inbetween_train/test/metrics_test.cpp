#include "dancecraft/inbetween_train/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dancecraft/motion/canonical.hpp"
#include "test_clips.hpp"

namespace dancecraft::inbetween {
namespace {

PositionStats unit_stats(double std) {
  const std::size_t coords = motion::canonical::kJointCount * 3;
  return PositionStats{std::vector<double>(coords, 0.0), std::vector<double>(coords, std)};
}

// numpy's definition written out directly: DFT by its sum, real part squared, normalised,
// cumulated, L1 distance; weighted by the truth's total power.
NpssTerm reference_npss(const std::vector<float>& p, const std::vector<float>& t, int T, int F) {
  NpssTerm term;
  for (int c = 0; c < F; ++c) {
    std::vector<double> pp(T), tt(T);
    double sp = 0, st = 0;
    for (int k = 0; k < T; ++k) {
      double rp = 0, rt = 0;
      for (int n = 0; n < T; ++n) {
        const double w = std::cos(2 * M_PI * k * n / T);
        rp += p[n * F + c] * w;
        rt += t[n * F + c] * w;
      }
      pp[k] = rp * rp, tt[k] = rt * rt;
      sp += pp[k], st += tt[k];
    }
    double cp = 0, ct = 0, emd = 0;
    for (int k = 0; k < T; ++k) {
      cp += pp[k] / sp, ct += tt[k] / st;
      emd += std::abs(cp - ct);
    }
    term.weighted_emd += st * emd;
    term.weight += st;
  }
  return term;
}

TEST(Npss, MatchesTheDirectDefinitionForOddAndEvenLengths) {
  std::mt19937 rng(5);
  std::normal_distribution<float> noise;
  for (int T : {5, 15, 30, 45}) {
    const int F = 7;
    std::vector<float> p(T * F), t(T * F);
    for (auto& v : p) v = noise(rng);
    for (auto& v : t) v = noise(rng);
    const NpssTerm ours = npss_term(p, t, T, F);
    const NpssTerm ref = reference_npss(p, t, T, F);
    EXPECT_NEAR(ours.weight, ref.weight, 1e-3 * ref.weight) << T;
    EXPECT_NEAR(ours.weighted_emd / ours.weight, ref.weighted_emd / ref.weight, 1e-4) << T;
    EXPECT_GT(ref.weighted_emd, 0.0);
  }
}

TEST(Npss, IsZeroForTheTruthAndBlindToScale) {
  std::vector<float> t(30 * 4), p(30 * 4);
  for (int n = 0; n < 30; ++n)
    for (int c = 0; c < 4; ++c) t[n * 4 + c] = std::sin(0.3f * n * (c + 1)) + 0.5f;
  EXPECT_NEAR(npss_term(t, t, 30, 4).weighted_emd, 0.0, 1e-9);
  // The power spectrum is normalised: a scaled copy has the same one.
  for (std::size_t i = 0; i < t.size(); ++i) p[i] = 3.0f * t[i];
  const NpssTerm scaled = npss_term(p, t, 30, 4);
  EXPECT_NEAR(scaled.weighted_emd / scaled.weight, 0.0, 1e-6);
  // A different frequency does not.
  for (int n = 0; n < 30; ++n)
    for (int c = 0; c < 4; ++c) p[n * 4 + c] = std::sin(1.1f * n * (c + 1)) + 0.5f;
  const NpssTerm other = npss_term(p, t, 30, 4);
  EXPECT_GT(other.weighted_emd / other.weight, 0.1);
}

TEST(MetricAccumulator, IsZeroForAPerfectPrediction) {
  const motion::Motion m = test::walking_clip(40, 20.0f, Vec3::Zero());
  const PositionStats stats = unit_stats(0.5);
  MetricAccumulator acc(stats);
  acc.add(global_poses(m, 10, 30), global_poses(m, 10, 30));
  const Metrics r = acc.result();
  EXPECT_EQ(r.windows, 1u);
  EXPECT_EQ(r.frames, 30u);
  EXPECT_NEAR(r.l2q, 0.0, 1e-9);
  EXPECT_NEAR(r.l2p, 0.0, 1e-9);
  EXPECT_NEAR(r.npss, 0.0, 1e-9);
}

TEST(MetricAccumulator, L2qDoesNotAlignSigns) {
  // Negating the root quaternion is the same pose, but L2Q (as in LAFAN1) counts it:
  // every joint's global quaternion flips sign, |q - (-q)| = 2 per joint.
  const motion::Motion m = test::walking_clip(10, 0.0f, Vec3::Zero());
  motion::Motion flipped = m;
  for (int f = 0; f < 10; ++f) flipped.rotation(f, 0).coeffs() *= -1.0f;
  const PositionStats stats = unit_stats(1.0);
  MetricAccumulator acc(stats);
  acc.add(global_poses(flipped, 0, 10), global_poses(m, 0, 10));
  const Metrics r = acc.result();
  EXPECT_NEAR(r.l2q, 2.0 * std::sqrt(22.0), 1e-4);
  EXPECT_NEAR(r.l2p, 0.0, 1e-5);
}

TEST(MetricAccumulator, L2pDividesEachCoordinateByTheTrainingStd) {
  const motion::Motion m = test::walking_clip(10, 0.0f, Vec3::Zero());
  motion::Motion moved = m;
  for (Vec3& p : moved.root_translation) p.x() += 1.0f;  // every joint 1 m along X
  const PositionStats stats = unit_stats(2.0);
  MetricAccumulator acc(stats);
  acc.add(global_poses(moved, 0, 10), global_poses(m, 0, 10));
  // Per frame: sqrt(22 joints * (1 / 2)^2).
  EXPECT_NEAR(acc.result().l2p, std::sqrt(22.0) / 2.0, 1e-4);
  EXPECT_NEAR(acc.result().l2q, 0.0, 1e-6);
}

TEST(MetricAccumulator, MergeEqualsAddingEverythingToOne) {
  const motion::Motion a = test::walking_clip(40, 0.0f, Vec3::Zero());
  const motion::Motion b = test::walking_clip(40, 50.0f, Vec3(1, 0, 1));
  const PositionStats stats = unit_stats(0.3);
  MetricAccumulator one(stats), left(stats), right(stats);
  one.add(global_poses(a, 0, 15), global_poses(b, 0, 15));
  one.add(global_poses(b, 5, 15), global_poses(a, 10, 15));
  left.add(global_poses(a, 0, 15), global_poses(b, 0, 15));
  right.add(global_poses(b, 5, 15), global_poses(a, 10, 15));
  left.merge(right);
  EXPECT_NEAR(left.result().l2q, one.result().l2q, 1e-9);
  EXPECT_NEAR(left.result().l2p, one.result().l2p, 1e-9);
  EXPECT_NEAR(left.result().npss, one.result().npss, 1e-9);
  EXPECT_EQ(left.result().windows, 2u);
}

TEST(PositionStats, ArePerCoordinatePopulationMeanAndStd) {
  motion::Motion m = test::walking_clip(4, 0.0f, Vec3::Zero());
  const float xs[] = {1, 2, 3, 6};
  for (int f = 0; f < 4; ++f) m.root_translation[static_cast<std::size_t>(f)] = Vec3(xs[f], 1, 0);
  PositionStatsBuilder builder;
  builder.add(global_poses(m, 0, 4));
  const PositionStats s = builder.finish();
  EXPECT_NEAR(s.mean[0], 3.0, 1e-6);
  EXPECT_NEAR(s.std[0], std::sqrt(3.5), 1e-5);  // population: sum of squares 14 over 4
  EXPECT_EQ(s.std[1], 1.0);                     // the root's height never varies
  EXPECT_EQ(builder.frames(), 4u);
}

}  // namespace
}  // namespace dancecraft::inbetween
