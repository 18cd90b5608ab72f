#include "dancecraft/synth/beat_align.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace dancecraft::synth {
namespace {

TEST(BeatAlignScore, IsOneOnTheBeatAndFallsAsBailandosGaussian) {
  const std::vector<double> music{0.5, 1.0, 1.5, 2.0};
  EXPECT_DOUBLE_EQ(beat_align_score(music, music), 1.0);
  // Every motion beat 50 ms late: exp(-0.05^2 / (2 * 0.05^2)) = exp(-1/2).
  std::vector<double> late;
  for (double b : music) late.push_back(b + 0.05);
  EXPECT_NEAR(beat_align_score(music, late), std::exp(-0.5), 1e-12);
  // The nearest motion beat counts, whichever side; extra motion beats cost nothing.
  const std::vector<double> many{0.0, 0.45, 0.5, 0.52, 1.0, 1.49, 2.0, 2.3};
  const double expected = (1 + 1 + std::exp(-0.01 * 0.01 / (2 * 0.0025)) + 1) / 4;
  EXPECT_NEAR(beat_align_score(music, many), expected, 1e-12);
  EXPECT_EQ(beat_align_score(music, {}), 0.0);
  EXPECT_EQ(beat_align_score({}, music), 0.0);
}

TEST(BeatAlignScore, OfRandomBeatsIsWellBelowAligned) {
  std::vector<double> music, motion;
  for (int i = 0; i < 200; ++i) music.push_back(i * 0.5);
  // Motion beats at an unrelated period.
  for (int i = 0; i < 200; ++i) motion.push_back(0.13 + i * 0.61);
  EXPECT_LT(beat_align_score(music, motion), 0.35);
}

}  // namespace
}  // namespace dancecraft::synth
