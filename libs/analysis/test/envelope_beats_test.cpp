#include "dancecraft/analysis/envelope_beats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace dancecraft::analysis {
namespace {

// Clicks every `period` frames from `phase`, over noise, at 25 frames/s.
std::vector<float> clicks(int frames, double period, double phase, float noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, noise);
  std::vector<float> env(static_cast<std::size_t>(frames));
  for (auto& v : env) v = u(rng);
  for (double t = phase; t < frames; t += period)
    env[static_cast<std::size_t>(std::lround(t))] += 1.0f;
  return env;
}

TEST(EnvelopeBeats, FindTheClicksOfAKnownTempo) {
  // 120 BPM at 25 fps: 12.5 frames a beat, starting at frame 7.
  const std::vector<float> env = clicks(1500, 12.5, 7.0, 0.3f, 3);
  const std::vector<int> beats = envelope_beats(env, 25.0, 120.0);
  ASSERT_GT(beats.size(), 100u);
  int on = 0;
  for (int b : beats) {
    const double k = std::round((b - 7.0) / 12.5);
    on += std::abs(b - (7.0 + 12.5 * k)) <= 1.0;
  }
  EXPECT_GT(on, static_cast<int>(0.95 * beats.size()));
  // Intervals keep to the tempo.
  for (std::size_t i = 1; i < beats.size(); ++i) {
    EXPECT_GE(beats[i] - beats[i - 1], 10);
    EXPECT_LE(beats[i] - beats[i - 1], 15);
  }
}

TEST(EnvelopeBeats, FollowTheTempoAcrossAGapInTheOnsets) {
  std::vector<float> env = clicks(1000, 20.0, 3.0, 0.05f, 5);
  for (int i = 400; i < 520; ++i) env[static_cast<std::size_t>(i)] = 0.0f;  // a silent break
  const std::vector<int> beats = envelope_beats(env, 25.0, 75.0);
  int bridged = 0;
  for (int b : beats) bridged += b > 400 && b < 520;
  EXPECT_GE(bridged, 4);  // the tempo carries the beats through 6 silent beats
}

TEST(EnvelopeBeats, NothingFromSilenceOrNoTempo) {
  EXPECT_TRUE(envelope_beats(std::vector<float>(500, 0.0f), 25.0, 120.0).empty());
  EXPECT_TRUE(envelope_beats(clicks(500, 12.5, 0, 0.1f, 1), 25.0, 0.0).empty());
  EXPECT_TRUE(envelope_beats(clicks(10, 12.5, 0, 0.1f, 1), 25.0, 120.0).empty());
}

}  // namespace
}  // namespace dancecraft::analysis
