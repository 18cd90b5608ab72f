#include "dancecraft/analysis/meter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace dancecraft::analysis {
namespace {

// `seconds` of BeatNet-like activation at 50 fps: a beat every 60/bpm s from `first_s`, a
// downbeat on every `per_bar`-th of them (0: none), with noise. Pushed to t in 0.3 s hops;
// returns the metre after the last hop.
// Stream time starts at start_s (a second song after a first; seconds a whole number of hops).
Meter run(MeterTracker& t, double bpm, int per_bar, double seconds, double start_s = 0,
          unsigned seed = 1) {
  const double first_s = start_s + 0.13;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> noise(0.0f, 0.08f);
  const double period = 60.0 / bpm;
  Meter m;
  const int frames = static_cast<int>(seconds * 50);
  std::vector<float> beat, down;
  double last_beat = -1;
  for (int f = 0; f < frames; ++f) {
    const double time = start_s + f / 50.0;
    // The beat nearest this frame lands on it when it is the frame nearest the beat.
    const double k = std::round((time - first_s) / period);
    const bool on = k >= 0 && std::lround((first_s + k * period) * 50) == std::lround(time * 50);
    const bool bar = on && per_bar > 0 && static_cast<long>(k) % per_bar == 0;
    if (on) last_beat = first_s + k * period;
    beat.push_back(on && !bar ? 0.7f : noise(rng));
    down.push_back(bar ? 0.6f : noise(rng));
    if ((f + 1) % 15 == 0) {
      t.push(beat, down);
      beat.clear();
      down.clear();
      m = t.update(start_s + (f + 1) / 50.0, static_cast<float>(bpm), last_beat);
    }
  }
  return m;
}

TEST(Meter, ReadsThreeFourAndTwoBeatsToTheBarFromTheDownbeats) {
  for (double bpm : {84.0, 120.0, 168.0}) {
    for (int per_bar : {3, 4, 2}) {
      MeterTracker t;
      const Meter m = run(t, bpm, per_bar, 20);
      EXPECT_EQ(m.beats_per_bar, per_bar) << bpm << " BPM, " << per_bar << " to the bar";
      EXPECT_GT(m.confidence, 0.5f) << bpm << " BPM, " << per_bar << " to the bar";
    }
  }
}

TEST(Meter, NoDownbeatsOrNoTempoIsUnknown) {
  MeterTracker t;
  EXPECT_EQ(run(t, 120, 0, 20).beats_per_bar, 0);
  MeterTracker u;
  u.push(std::vector<float>(500, 0.5f), std::vector<float>(500, 0.5f));
  EXPECT_EQ(u.update(10, 0, -1).beats_per_bar, 0);
}

TEST(Meter, TooFewBeatsIsUnknownAndARestartForgets) {
  MeterTracker t;
  EXPECT_EQ(run(t, 120, 3, 3).beats_per_bar, 0);  // 6 beats heard: under min_beats
  MeterTracker u;
  ASSERT_EQ(run(u, 100, 3, 20).beats_per_bar, 3);
  u.restart();
  EXPECT_EQ(u.update(20.3, 100, 20.0).beats_per_bar, 0);
  // A waltz then a 4/4 song: the metre follows within a few bars of the new song.
  MeterTracker w;
  ASSERT_EQ(run(w, 96, 3, 21).beats_per_bar, 3);  // 70 hops: the next song starts at 21 s
  EXPECT_EQ(run(w, 96, 4, 12, 21).beats_per_bar, 4);
}

// As BeatNet hears many waltzes: beat and downbeat activation alike on every beat, so only the
// accompaniment marks the bar. The bass note comes on every `bass_every`-th beat (the kick
// flux is noise); with_flux false leaves the flux out, as a caller without it would.
Meter run_bass(MeterTracker& t, double bpm, int bass_every, double seconds, bool with_flux,
               unsigned seed = 2) {
  const double first_s = 0.21;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> noise(0.0f, 0.08f);
  const double period = 60.0 / bpm;
  Meter m;
  std::vector<float> beat, down, kick, bass;
  double last_beat = -1;
  const int frames = static_cast<int>(seconds * 50);
  for (int f = 0; f < frames; ++f) {
    const double time = f / 50.0;
    const double k = std::round((time - first_s) / period);
    const bool on = k >= 0 && std::lround((first_s + k * period) * 50) == std::lround(time * 50);
    if (on) last_beat = first_s + k * period;
    beat.push_back(on ? 0.5f + noise(rng) : noise(rng));
    down.push_back(on ? 0.4f + noise(rng) : noise(rng));
    kick.push_back(noise(rng));
    bass.push_back(on && static_cast<long>(k) % bass_every == 0 ? 2.0f : 0.1f * noise(rng));
    if ((f + 1) % 15 == 0) {
      if (with_flux)
        t.push(beat, down, kick, bass);
      else
        t.push(beat, down);
      beat.clear(), down.clear(), kick.clear(), bass.clear();
      m = t.update((f + 1) / 50.0, static_cast<float>(bpm), last_beat);
    }
  }
  return m;
}

TEST(Meter, TheBassLineMarksTheBarWhereTheDownbeatActivationDoesNot) {
  for (double bpm : {90.0, 140.0}) {
    MeterTracker waltz;
    const Meter w = run_bass(waltz, bpm, 3, 20, true);
    EXPECT_EQ(w.beats_per_bar, 3) << bpm << " BPM";
    EXPECT_GT(w.confidence, 0.3f) << bpm << " BPM";
    // A bass note on one and three of a 4/4 bar is duple.
    MeterTracker four;
    const Meter f = run_bass(four, bpm, 2, 20, true);
    EXPECT_TRUE(f.beats_per_bar == 2 || f.beats_per_bar == 4)
        << bpm << " BPM: " << int(f.beats_per_bar);
    // Without the flux, the flat activations say nothing sure about the bar.
    MeterTracker blind;
    const Meter b = run_bass(blind, bpm, 3, 20, false);
    EXPECT_TRUE(b.beats_per_bar != 3 || b.confidence < 0.3f) << bpm << " BPM";
  }
}

TEST(Meter, RefusesMismatchedSpans) {
  MeterTracker t;
  EXPECT_ANY_THROW(t.push(std::vector<float>(3), std::vector<float>(4)));
  EXPECT_ANY_THROW(t.push(std::vector<float>(3), std::vector<float>(3), std::vector<float>(3),
                          std::vector<float>(2)));
  EXPECT_NO_THROW(t.push(std::vector<float>(3), std::vector<float>(3), std::vector<float>(3),
                         std::vector<float>(3)));
  MeterOptions bad;
  bad.weights[2] = -1;
  EXPECT_ANY_THROW(MeterTracker{bad});
}

}  // namespace
}  // namespace dancecraft::analysis
