#include "dancecraft/analysis/bass_onsets.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "dancecraft/analysis/beatnet.hpp"
#include "dancecraft/analysis/tempo_tracker.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {
namespace {

constexpr std::size_t kBands = BeatNetFeatures::kBands;

TEST(BassOnsets, TheBandsSpanTheKickAndTheBassLine) {
  // Band b of BeatNet's filterbank peaks at its unique bin b + 1 (madmom's triangles give the
  // first and last bins weight 0), at 22050 / 1410 Hz per bin.
  const auto bins = BeatNetFeatures::filterbank_bins();
  const auto centre_hz = [&](int band) {
    return bins[static_cast<std::size_t>(band) + 1] * 22050.0 / 1410.0;
  };
  EXPECT_NEAR(centre_hz(kKickBands[0]), 46.9, 0.1);
  EXPECT_NEAR(centre_hz(kKickBands[1] - 1), 125.1, 0.1);
  EXPECT_NEAR(centre_hz(kBassBands[0]), 140.7, 0.1);
  EXPECT_NEAR(centre_hz(kBassBands[1] - 1), 281.5, 0.1);
  EXPECT_EQ(kKickBands[1], kBassBands[0]) << "the two ranges meet";
}

TEST(BassOnsets, SumsTheKickAndBassBandsOfTheFlux) {
  std::vector<float> frame(BeatNetFeatures::kFeatures,
                           100.f);  // log bands and the rest of the flux
  for (std::size_t b = 0; b < 6; ++b) frame[kBands + b] = 1.f;   // kick, 47-125 Hz
  for (std::size_t b = 6; b < 16; ++b) frame[kBands + b] = 2.f;  // bass, 141-281 Hz
  frame[kBands + 3] = std::numeric_limits<float>::quiet_NaN();   // counts as 0
  const auto f = low_band_flux(frame);
  EXPECT_FLOAT_EQ(f[0], 5.f);
  EXPECT_FLOAT_EQ(f[1], 20.f);
  EXPECT_THROW(low_band_flux(std::vector<float>(136, 0.f)), Error);
}

TEST(BassOnsets, AddsEachOnsetOverItsOwnPeakOnlyWhileBeatNetHearsBeats) {
  BassOnsets b;  // weights 0.3 and 0.3, gate 0.15
  // BeatNet hears nothing: a kick alone is not a beat.
  EXPECT_FLOAT_EQ(b.boost({4.f, 0.f}, 0.05f), 0.05f);
  // Once BeatNet has a beat, the same kick, at its own peak, adds its full weight.
  EXPECT_FLOAT_EQ(b.boost({4.f, 0.f}, 0.6f), 0.9f);
  // Half the peak adds half (the peak has faded by one frame, 0.7 %); a bass note at its own
  // peak adds the bass weight.
  EXPECT_NEAR(b.boost({2.f, 0.f}, 0.1f), 0.1f + 0.15f, 2e-3);
  EXPECT_NEAR(b.boost({0.f, 7.f}, 0.1f), 0.1f + 0.3f, 1e-5);
  // The sum never passes 1, and non-finite input adds nothing.
  EXPECT_FLOAT_EQ(b.boost({4.f, 7.f}, 0.9f), 1.f);
  EXPECT_NEAR(b.boost({std::numeric_limits<float>::infinity(), std::nanf("")}, 0.2f), 0.2f, 1e-6);
  // After reset() the gate is closed again.
  b.reset();
  EXPECT_FLOAT_EQ(b.boost({4.f, 0.f}, 0.1f), 0.1f);
}

TEST(BassOnsets, ThePeakFadesSoOnlyTheLastSecondsSetTheScale) {
  BassOnsetOptions o;
  o.bass_weight = 0;
  BassOnsets b(o);
  b.boost({10.f, 0.f}, 0.5f);  // a loud kick
  // decay_s later (150 frames of nothing) the peak has fallen to 1/e of it.
  for (int i = 0; i < 150; ++i) b.boost({0.f, 0.f}, 0.5f);
  const float quiet = 10.f / std::exp(1.f);
  EXPECT_NEAR(b.boost({quiet, 0.f}, 0.f), 0.3f, 0.01f);
  EXPECT_THROW(BassOnsets({0.3f, 0.3f, 0.0}), Error);
  EXPECT_THROW(BassOnsets({-0.3f, 0.3f, 3.0}), Error);
  EXPECT_THROW(BassOnsets({0.3f, 0.3f, std::numeric_limits<double>::infinity()}), Error);
  EXPECT_THROW(BassOnsets({0.3f, 0.3f, 3.0, 50.0, -1.f}), Error);
}

// Reads the tempo of `beat` (50 frames/s) after 30 s, with the kick onsets added or not.
float tracked_bpm(const std::vector<float>& beat, const std::vector<float>& kick, bool with_kick) {
  const std::size_t n = beat.size();
  TempoTracker t;
  BassOnsets b;
  std::vector<float> fed(n), down(n, 0.f);
  for (std::size_t i = 0; i < n; ++i)
    fed[i] = with_kick ? b.boost({kick[i], 0.f}, beat[i]) : beat[i];
  float bpm = 0;
  for (std::size_t i = 0; i + 15 <= n; i += 15) {
    t.push(std::span<const float>(fed).subspan(i, 15), std::span<const float>(down).subspan(i, 15));
    bpm = t.update(static_cast<double>(i + 15) / 50.0).bpm;
  }
  return bpm;
}

// BeatNet torn between a beat and its eighths: peaks of OFFBEAT_HEIGHT half way between the
// beats of height 0.5, so the comb reads the eighths; a kick on every beat settles it.
TEST(BassOnsets, AKickOnTheBeatSettlesAnEighthNotePulse) {
  const double fps = 50, bpm = 80, period = 60.0 / bpm;
  const auto n = static_cast<std::size_t>(30 * fps);
  for (const float offbeat : {0.35f, 0.4f}) {
    std::vector<float> beat(n, 0.02f), kick(n, 0.f);
    for (int k = 0;; ++k) {
      const auto on = static_cast<std::size_t>(std::lround((0.2 + k * period) * fps));
      const auto off = static_cast<std::size_t>(std::lround((0.2 + (k + 0.5) * period) * fps));
      if (off >= n) break;
      beat[on] = 0.5f;
      beat[off] = offbeat;
      kick[on] = 3.f;
    }
    const float alone = tracked_bpm(beat, kick, false), kicked = tracked_bpm(beat, kick, true);
    EXPECT_NEAR(alone, 2 * bpm, 2 * bpm * 0.04)
        << "off-beats at " << offbeat << ": the activation alone";
    EXPECT_NEAR(kicked, bpm, bpm * 0.04) << "off-beats at " << offbeat << ": with the kick";
  }
}

}  // namespace
}  // namespace dancecraft::analysis
