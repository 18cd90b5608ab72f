#include "dancecraft/analysis/envelope_tempo.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace dancecraft::analysis {
namespace {

// A 25 fps onset envelope: strong onsets on the beats, weaker ones on some eighths, noise.
std::vector<float> envelope(double bpm, double seconds, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<float> e(static_cast<std::size_t>(seconds * 25));
  for (float& v : e) v = 0.05f * u(rng);
  for (double t = 0.3; t < seconds; t += 60.0 / bpm) {
    e[static_cast<std::size_t>(std::lround(t * 25)) % e.size()] += 1.0f;
    const auto off = static_cast<std::size_t>(std::lround((t + 30.0 / bpm) * 25));
    if (off < e.size() && u(rng) < 0.5f) e[off] += 0.3f;
  }
  return e;
}

TEST(EnvelopeTempo, FindsTheBeatOfAnOnsetEnvelope) {
  for (double bpm : {84.0, 104.0, 124.0}) {
    const EnvelopeTempo t = envelope_tempo(envelope(bpm, 60, 3), 25);
    EXPECT_NEAR(t.bpm, bpm, bpm * 0.04) << bpm;
    EXPECT_GT(t.stability, 0.8f) << bpm;
    EXPECT_GT(t.hops, 150u);
  }
}

TEST(EnvelopeTempo, NoBeatNoTempo) {
  EXPECT_EQ(envelope_tempo(std::vector<float>(1500, 0.f), 25).bpm, 0.f);
  EXPECT_EQ(envelope_tempo(std::vector<float>(1500, std::nanf("")), 25).bpm, 0.f);
  EXPECT_EQ(envelope_tempo(std::vector<float>{}, 25).hops, 0u);
}

}  // namespace
}  // namespace dancecraft::analysis
