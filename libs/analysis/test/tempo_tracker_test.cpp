#include "dancecraft/analysis/tempo_tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

namespace dancecraft::analysis {
namespace {

// BeatNet-like activation: a peak of `height` on each beat frame (one frame wide with
// shoulders), optional weaker peaks half way between beats, plus noise.
struct PulseTrain {
  double bpm;
  double offbeat = 0;
  double noise = 0.02;
  double jitter_frames = 0;
};

std::vector<float> render(const std::vector<std::pair<double, PulseTrain>>& parts, double fps,
                          unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> jitter(0, 1);
  std::uniform_real_distribution<double> noise(0, 1);
  std::vector<float> a;
  double t0 = 0, phase_s = 0.2;
  for (const auto& [dur, p] : parts) {
    const auto n0 = a.size();
    a.resize(n0 + static_cast<std::size_t>(dur * fps), 0.f);
    for (std::size_t i = n0; i < a.size(); ++i) a[i] = static_cast<float>(p.noise * noise(rng));
    const double period = 60.0 / p.bpm;
    double t = t0 + phase_s;
    for (; t < t0 + dur; t += period) {
      const auto put = [&](double when, double h) {
        const long f = std::lround(when * fps + p.jitter_frames * jitter(rng));
        for (long k = -1; k <= 1; ++k) {
          const long g = f + k;
          if (g >= 0 && static_cast<std::size_t>(g) < a.size())
            a[static_cast<std::size_t>(g)] =
                std::max(a[static_cast<std::size_t>(g)], static_cast<float>(k == 0 ? h : h * 0.3));
        }
      };
      put(t, 0.9);
      if (p.offbeat > 0) put(t + period / 2, p.offbeat);
    }
    phase_s = t - (t0 + dur);
    t0 += dur;
  }
  return a;
}

// Feeds the activation in hops of 0.3 s and returns the estimate after each hop.
std::vector<TempoEstimate> track(const std::vector<float>& act, TempoTracker& tracker) {
  std::vector<TempoEstimate> out;
  const std::size_t hop = 15;
  for (std::size_t i = 0; i + hop <= act.size(); i += hop) {
    tracker.push(std::span<const float>(act).subspan(i, hop));
    out.push_back(tracker.update(static_cast<double>(i + hop) / 50.0));
  }
  return out;
}

bool within(double est, double truth, double tol = 0.04) {
  return std::abs(est / truth - 1) <= tol;
}

TEST(TempoTracker, FindsTheTempoOfPulseTrainsFrom60To200Bpm) {
  for (double bpm = 60; bpm <= 200; bpm += 10) {
    TempoTracker tracker;
    const auto est = track(render({{12, {bpm, 0, 0.03, 0.3}}}, 50, 7), tracker);
    int ok = 0, counted = 0;
    for (std::size_t h = 10; h < est.size(); ++h, ++counted) ok += within(est[h].bpm, bpm);
    EXPECT_GE(ok, counted * 9 / 10) << bpm << " BPM, last estimate " << est.back().bpm;
  }
}

TEST(TempoTracker, WeakOffbeatsDoNotDoubleTheTempoButStrongOnesDo) {
  TempoTracker weak;
  EXPECT_TRUE(within(track(render({{10, {100, 0.3}}}, 50, 1), weak).back().bpm, 100));
  TempoTracker strong;  // every half beat as strong as the beat: the pulse is at 200
  EXPECT_TRUE(within(track(render({{10, {100, 0.9}}}, 50, 1), strong).back().bpm, 200));
}

TEST(TempoTracker, FollowsATempoChangeWithinAFewHops) {
  TempoTracker tracker;
  const auto est = track(render({{10, {90}}, {10, {130}}}, 50, 3), tracker);
  // Hops are 0.3 s: hop 32 ends at 9.9 s (still 90), 3 s after the change the window is all new.
  EXPECT_TRUE(within(est[32].bpm, 90));
  int first_ok = -1;
  for (std::size_t h = 33; h < est.size(); ++h)
    if (within(est[h].bpm, 130)) {
      first_ok = static_cast<int>(h);
      break;
    }
  ASSERT_GE(first_ok, 0);
  EXPECT_LE((first_ok - 33) * 0.3, 3.3) << "reacted after " << (first_ok - 33) * 0.3 << " s";
  EXPECT_TRUE(within(est.back().bpm, 130));
}

// Seconds from `from_hop` to the first hop within 4 % of bpm; -1 if none.
double seconds_to(const std::vector<TempoEstimate>& est, std::size_t from_hop, double bpm) {
  for (std::size_t h = from_hop; h < est.size(); ++h)
    if (within(est[h].bpm, bpm)) return static_cast<double>(h - from_hop) * 0.3;
  return -1;
}

TEST(TempoTracker, ChangeDetectionFollowsASongSwitchFasterThanTheFilterAlone) {
  // 184 -> 120 BPM, the cut that took the analyzer 4.9 s in bench_reaction.
  const auto act = render({{12, {184, 0, 0.03, 0.3}}, {12, {120, 0, 0.03, 0.3}}}, 50, 5);
  const TempoTrackerOptions with;  // detection is on by default
  TempoTrackerOptions without = with;
  without.change_hops = 0;
  TempoTracker a(with), b(without);
  const auto fast = track(act, a), slow = track(act, b);
  // Hop 39 ends at 12.0 s, the first with new beats is hop 40.
  ASSERT_TRUE(within(fast[39].bpm, 184));
  std::cout << "184 -> 120 BPM followed after " << seconds_to(fast, 40, 120)
            << " s (without detection " << seconds_to(slow, 40, 120) << " s)\n";
  const double t_fast = seconds_to(fast, 40, 120), t_slow = seconds_to(slow, 40, 120);
  ASSERT_GE(t_fast, 0);
  EXPECT_LE(t_fast, 3.0) << "without detection: " << t_slow << " s";
  if (t_slow >= 0) {
    EXPECT_LT(t_fast, t_slow - 0.5);
  }
  EXPECT_GE(a.changes(), 1u);
  EXPECT_EQ(b.changes(), 0u);
  EXPECT_TRUE(within(fast.back().bpm, 120));
}

TEST(TempoTracker, AMarkedBoundaryIsTakenOnceItsBeatsDisagree) {
  const auto act = render({{12, {184, 0, 0.03, 0.3}}, {12, {120, 0, 0.03, 0.3}}}, 50, 5);
  TempoTracker marked, unmarked;
  std::vector<TempoEstimate> a, b;
  for (std::size_t i = 0, h = 0; i + 15 <= act.size(); i += 15, ++h) {
    const std::span<const float> part = std::span<const float>(act).subspan(i, 15);
    const double now = static_cast<double>(i + 15) / 50.0;
    marked.push(part);
    unmarked.push(part);
    if (h == 43) marked.mark_boundary(12.0);  // heard 1.2 s after the cut, as the analyzer would
    a.push_back(marked.update(now));
    b.push_back(unmarked.update(now));
  }
  const double with = seconds_to(a, 40, 120), without = seconds_to(b, 40, 120);
  std::cout << "184 -> 120 BPM with a boundary: " << with << " s, without: " << without << " s\n";
  ASSERT_GE(with, 0);
  EXPECT_LE(with, 1.8);
  if (without >= 0) {
    EXPECT_LT(with, without - 0.5);
  }
  // A boundary where nothing changed is ignored.
  TempoTracker steady;
  const auto same = render({{20, {120, 0.2, 0.03, 0.3}}}, 50, 9);
  for (std::size_t i = 0, h = 0; i + 15 <= same.size(); i += 15, ++h) {
    steady.push(std::span<const float>(same).subspan(i, 15));
    if (h % 10 == 9) steady.mark_boundary(static_cast<double>(i) / 50.0 - 0.5);
    steady.update(static_cast<double>(i + 15) / 50.0);
  }
  EXPECT_EQ(steady.changes(), 0u);
  // Times outside the stream are ignored, not undefined behaviour.
  for (double t : {std::nan(""), -5.0, 1e300, std::numeric_limits<double>::infinity()})
    steady.mark_boundary(t);
  EXPECT_TRUE(within(steady.update(20.1).bpm, 120));
  EXPECT_EQ(steady.changes(), 0u);
}

TEST(TempoTracker, ChangeDetectionIgnoresOctaveAmbiguityAndNoise) {
  // Strong off-beats come and go (the pulse looks like 200 then 100), and jittered noisy beats:
  // neither is a change of tempo.
  const TempoTrackerOptions o;
  TempoTracker octave(o);
  track(render({{8, {100, 0.2}}, {6, {100, 0.9}}, {8, {100, 0.2}}}, 50, 2), octave);
  EXPECT_EQ(octave.changes(), 0u);
  TempoTracker noisy(o);
  const auto est = track(render({{30, {120, 0.25, 0.15, 0.7}}}, 50, 11), noisy);
  EXPECT_EQ(noisy.changes(), 0u);
  EXPECT_TRUE(within(est.back().bpm, 120));
}

// The fast hypothesis (on by default) reports a 12 % step inside a groove before the main
// tracker follows it, and stays silent on jittered beats of one tempo and on a triplet feel.
TEST(TempoTracker, TheFastHypothesisReportsATempoStepSoonerAndOnlyThen) {
  TempoTrackerOptions off;
  off.fast_window_s = 0;
  const auto act = render({{12, {110, 0.2, 0.03, 0.3}}, {10, {123, 0.2, 0.03, 0.3}}}, 50, 7);
  TempoTracker with{TempoTrackerOptions{}}, without(off);
  const auto a = track(act, with), b = track(act, without);
  ASSERT_TRUE(within(a[39].bpm, 110));
  const double t_with = seconds_to(a, 40, 123), t_without = seconds_to(b, 40, 123);
  std::cout << "110 -> 123 BPM followed after " << t_with << " s with the fast hypothesis, "
            << t_without << " s without\n";
  ASSERT_GE(t_with, 0);
  ASSERT_GE(t_without, 0);
  EXPECT_LT(t_with, t_without);
  EXPECT_GE(with.fast_reports(), 1u);
  EXPECT_EQ(without.fast_reports(), 0u);
  // Once the main tracker follows, it reports its own tempo again, and both agree.
  EXPECT_TRUE(within(a.back().bpm, 123));
  EXPECT_TRUE(within(b.back().bpm, 123));
  TempoTracker steady{TempoTrackerOptions{}};
  const auto est = track(render({{30, {120, 0.25, 0.15, 0.7}}}, 50, 11), steady);
  EXPECT_EQ(steady.fast_reports(), 0u);
  EXPECT_TRUE(within(est.back().bpm, 120));
  // A bar of triplets (the 3:2 of 120 is 180 BPM) inside a 120 BPM groove is no tempo step.
  TempoTracker triplets{TempoTrackerOptions{}};
  const auto t = track(render({{12, {120, 0.2}}, {2, {180, 0}}, {8, {120, 0.2}}}, 50, 3), triplets);
  EXPECT_EQ(triplets.fast_reports(), 0u);
  EXPECT_TRUE(within(t.back().bpm, 120));
}

TEST(TempoTracker, DoesNotFlickerOnNoisyBeats) {
  TempoTracker tracker;
  const auto est = track(render({{30, {120, 0.25, 0.15, 0.7}}}, 50, 11), tracker);
  int changes = 0;
  for (std::size_t h = 12; h < est.size(); ++h)
    changes += std::abs(est[h].bpm / est[h - 1].bpm - 1) > 0.04;
  EXPECT_EQ(changes, 0);
  EXPECT_TRUE(within(est.back().bpm, 120));
  EXPECT_GT(est.back().confidence, 0.5);
}

TEST(TempoTracker, PredictsTheNextBeat) {
  TempoTracker tracker;
  // Beats at 0.2 + k * 0.5 s (120 BPM).
  const auto est = track(render({{9, {120, 0, 0.0, 0}}}, 50, 5), tracker);
  const TempoEstimate& e = est.back();  // hop at 9.0 s
  ASSERT_GT(e.bpm, 0);
  const double beats_after = (e.next_beat_s - 0.2) / 0.5;
  EXPECT_NEAR(beats_after, std::round(beats_after), 0.06);
  EXPECT_GT(e.next_beat_s, 9.0);
  EXPECT_LE(e.next_beat_s, 9.0 + 0.5 + 1e-6);
  EXPECT_NEAR(e.beat_phase, 1.0 - (e.next_beat_s - 9.0) / (60.0 / e.bpm), 1e-3);
}

TEST(TempoTracker, SilenceGivesNoTempoAndForgetsTheOldOne) {
  TempoTracker tracker;
  const auto est = track(render({{8, {0.0001, 0, 0.01}}}, 50, 2), tracker);  // no real beats
  EXPECT_EQ(est.back().bpm, 0.f);
  TempoTracker t2;
  auto act = render({{8, {150}}, {8, {1e-4, 0, 0.01}}}, 50, 2);
  const auto e2 = track(act, t2);
  EXPECT_EQ(e2.back().bpm, 0.f) << "old tempo kept through 8 s of silence";
  // NaN activation is read as no beat rather than poisoning the filter.
  TempoTracker t3;
  std::vector<float> nan(300, std::nanf(""));
  EXPECT_EQ(track(nan, t3).back().bpm, 0.f);
}

TEST(TempoTracker, RestartKeepsTheLastPiecesBeatsOutOfTheNextOnesTempo) {
  // The analyzer restarts the tracker on silent hops. A pause shorter than the 5 s comb
  // window used to leave the first song's beats in it; reset() alone still does.
  const auto first = render({{8, {184, 0, 0.03, 0.3}}}, 50, 5);
  const auto second = render({{2.4, {120, 0, 0.03, 0.3}}}, 50, 6);
  TempoTracker restarted, reset_only;
  track(first, restarted);
  track(first, reset_only);
  restarted.restart();
  reset_only.reset();
  const auto a = track(second, restarted), b = track(second, reset_only);
  // Under 1 s of the new piece gives no tempo at all, not the old one.
  EXPECT_EQ(a[1].bpm, 0.f);
  EXPECT_GT(b[1].bpm, 0.f);
  EXPECT_TRUE(within(a.back().bpm, 120) || within(a.back().bpm, 60) || within(a.back().bpm, 240))
      << a.back().bpm;
  EXPECT_FALSE(within(b.back().bpm, 120))
      << "the comb did not hold the old beats: the test shows nothing";
}

}  // namespace
}  // namespace dancecraft::analysis
