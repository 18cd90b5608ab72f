#include "dancecraft/synth/face.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace dancecraft::synth {
namespace {

analysis::Descriptor music(float energy) {
  analysis::Descriptor d;
  d.type = analysis::MusicType::kFast;
  d.energy = energy;
  return d;
}

std::vector<FaceWeights> run(FaceAnimator& face, const analysis::Descriptor& d, bool dancing,
                             double seconds) {
  std::vector<FaceWeights> out;
  for (int f = 0; f < static_cast<int>(seconds * 30); ++f) {
    if (f % 9 == 0) face.update(d, dancing);
    out.push_back(face.next_frame());
  }
  return out;
}

TEST(FaceAnimator, BlinksLikeAPersonAndEachBlinkIsShort) {
  FaceAnimator face;
  const auto frames = run(face, analysis::Descriptor{}, false, 120.0);
  int blinks = 0, closed_run = 0, longest = 0;
  for (std::size_t f = 1; f < frames.size(); ++f) {
    const bool closed = frames[f][kBlink] > 0.5f;
    if (closed && frames[f - 1][kBlink] <= 0.5f) ++blinks;
    closed_run = closed ? closed_run + 1 : 0;
    longest = std::max(longest, closed_run);
  }
  EXPECT_GE(blinks, 2 * 10);  // 10-30 a minute over two minutes
  EXPECT_LE(blinks, 2 * 30);
  EXPECT_LE(longest, 4);  // more than half closed for at most ~130 ms
}

TEST(FaceAnimator, DancingToMusicSmilesAndSilenceRelaxes) {
  FaceAnimator face;
  auto frames = run(face, music(0.8f), true, 3.0);
  EXPECT_GT(frames.back()[kHappy], 0.5f);
  EXPECT_LT(frames.back()[kSad], 0.05f);
  frames = run(face, analysis::Descriptor{}, false, 4.0);
  EXPECT_LT(frames.back()[kHappy], 0.05f);
  EXPECT_NEAR(frames.back()[kRelaxed], 0.3f, 0.03f);
  // The face follows, never jumps.
  for (std::size_t f = 1; f < frames.size(); ++f) {
    EXPECT_LT(std::abs(frames[f][kHappy] - frames[f - 1][kHappy]), 0.05f);
  }
}

TEST(FaceAnimator, ASadMoodLooksSadAndASeedRepeats) {
  analysis::Descriptor d = music(0.4f);
  d.mood = {0.05f, 0.7f, 0.1f, 0.0f, 0.0f, 0.0f};
  FaceAnimator a, b;
  const auto fa = run(a, d, true, 4.0), fb = run(b, d, true, 4.0);
  EXPECT_GT(fa.back()[kSad], 2 * fa.back()[kHappy]);
  for (std::size_t f = 0; f < fa.size(); ++f) EXPECT_EQ(fa[f], fb[f]);
  const auto arkit = to_arkit(fa.back());
  EXPECT_GT(arkit[6], arkit[0]);  // frown over smile
}

}  // namespace
}  // namespace dancecraft::synth
