#include "dancecraft/synth/segment_lookup.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numeric>
#include <random>

#include "synth_test_clips.hpp"

namespace dancecraft::synth {
namespace {

using motion::ClipKind;

struct Fixture {
  motion::Library lib;
  std::vector<Segment> segments;
  Fixture() {
    // 120 and 75 BPM pulses, two energies, two styles, and an idle clip.
    lib.clips.push_back(
        test::clip("a", ClipKind::kDance, "salsa", test::flapping(1.0f, 30.0f, 1.4f)));
    lib.clips.push_back(
        test::clip("b", ClipKind::kDance, "waltz", test::flapping(1.6f, 30.0f, 1.2f)));
    lib.clips.push_back(
        test::clip("c", ClipKind::kDance, "freestyle", test::flapping(1.0f, 30.0f, 0.8f)));
    lib.clips.push_back(test::clip("i", ClipKind::kIdle, "idle", test::flapping(0.0f, 10.0f)));
    segments = cut_segments(lib);
  }
  std::map<int, int> clips_of(const std::vector<int>& idx) const {
    std::map<int, int> n;
    for (int i : idx) n[segments[static_cast<std::size_t>(i)].clip]++;
    return n;
  }
};

analysis::Descriptor music(float bpm, float energy) {
  analysis::Descriptor d;
  d.type = analysis::MusicType::kFast;
  d.tempo_bpm = bpm;
  d.energy = energy;
  return d;
}

TEST(SegmentLookup, NoMusicGivesIdleOnly) {
  const Fixture f;
  const SegmentLookup lookup(f.segments);
  analysis::Descriptor silent;
  for (const Segment& s : f.segments) {
    if (s.clip < 3) {
      EXPECT_FALSE(s.idle) << s.clip << " " << s.energy;  // the flapping dances all move
    }
  }
  const auto c = f.clips_of(lookup.candidates(silent));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.begin()->first, 3);
}

TEST(SegmentLookup, TempoPicksSegmentsWhosePulseFitsAtARatio) {
  const Fixture f;
  const SegmentLookup lookup(f.segments);
  // 75 BPM: only the 1.6 s flap (pulse 75) fits; 150 BPM: it fits at 2x.
  const auto slow = f.clips_of(lookup.candidates(music(75, 0.5f)));
  ASSERT_EQ(slow.size(), 1u);
  EXPECT_EQ(slow.begin()->first, 1);
  EXPECT_EQ(f.clips_of(lookup.candidates(music(150, 0.5f))).count(1), 1u);
  EXPECT_EQ(f.clips_of(lookup.candidates(music(150, 0.5f))).count(0), 0u);
  // 60 BPM: the 120 pulses fit at half; 97 BPM fits nothing within 15 %, so tempo is let go.
  EXPECT_EQ(f.clips_of(lookup.candidates(music(60, 0.5f))).count(1), 0u);
  EXPECT_FALSE(lookup.candidates(music(97, 0.5f)).empty());
}

analysis::Descriptor in_meter(float bpm, int beats_per_bar, float confidence) {
  analysis::Descriptor d = music(bpm, 0.5f);
  d.beats_per_bar = static_cast<std::uint8_t>(beats_per_bar);
  d.meter_confidence = confidence;
  return d;
}

TEST(SegmentLookup, TripleTimeIsDancedWithWaltzesAndDupleTimeWithAnythingElse) {
  const Fixture f;
  EXPECT_EQ(beats_per_bar_of_style("waltz"), 3);
  EXPECT_EQ(beats_per_bar_of_style("viennese-waltz"), 3);
  EXPECT_EQ(beats_per_bar_of_style("salsa"), 4);
  EXPECT_EQ(beats_per_bar_of_style("modern"), 0);
  const SegmentLookup lookup(f.segments);
  // 150 BPM fits the waltz (pulse 75, at 2x) and the salsa and freestyle pulses (120, 0.8 s
  // flap: 75) only partly; heard in 3/4, only the waltz is offered, even at a tempo it fits
  // worse than the others (120: salsa's own pulse).
  for (float bpm : {150.0f, 120.0f}) {
    const auto triple = f.clips_of(lookup.candidates(in_meter(bpm, 3, 0.8f)));
    ASSERT_EQ(triple.size(), 1u) << bpm;
    EXPECT_EQ(triple.begin()->first, 1) << bpm;
    // Heard in 4/4 or 2/4: never the waltz, even at its own tempo.
    for (int duple : {4, 2})
      EXPECT_EQ(f.clips_of(lookup.candidates(in_meter(75, duple, 0.8f))).count(1), 0u) << duple;
  }
  // Unsure or unknown metre: the tempo alone decides, as before (75 BPM: the waltz only).
  EXPECT_EQ(f.clips_of(lookup.candidates(in_meter(75, 4, 0.1f))).count(1), 1u);
  EXPECT_EQ(f.clips_of(lookup.candidates(in_meter(75, 0, 0.0f))).count(1), 1u);
  EXPECT_TRUE(lookup.meter_fits(f.segments[0], in_meter(120, 0, 0)));
  // Without any waltz in the library, triple time keeps the other dances.
  motion::Library no_waltz;
  no_waltz.clips.push_back(f.lib.clips[0]);
  const std::vector<Segment> segs = cut_segments(no_waltz);
  EXPECT_FALSE(SegmentLookup(segs).candidates(in_meter(120, 3, 0.9f)).empty());
}

TEST(SegmentLookup, LouderMusicPicksMoreEnergeticDance) {
  const Fixture f;
  const SegmentLookup lookup(f.segments);
  // Both 120 BPM clips fit the tempo; the big flap (clip 0) has the more energy.
  const auto loud = f.clips_of(lookup.candidates(music(120, 0.95f)));
  const auto quiet = f.clips_of(lookup.candidates(music(120, 0.05f)));
  EXPECT_EQ(loud.count(0), 1u);
  EXPECT_EQ(loud.count(2), 0u);
  EXPECT_EQ(quiet.count(2), 1u);
  EXPECT_EQ(quiet.count(0), 0u);
}

TEST(SegmentLookup, HeardGenreFavoursItsStylesAndASeedRepeatsARun) {
  const Fixture f;
  const SegmentLookup lookup(f.segments);
  analysis::Descriptor d = music(120, 0.5f);
  d.energy = 0.5f;
  std::mt19937_64 rng(7);
  std::map<int, int> plain;
  for (int i = 0; i < 2000; ++i)
    plain[f.segments[static_cast<std::size_t>(lookup.pick(d, rng))].clip]++;
  d.genre[13] = 0.8f;  // salsa
  std::map<int, int> salsa;
  rng.seed(7);
  std::vector<int> first;
  for (int i = 0; i < 2000; ++i) {
    const int p = lookup.pick(d, rng);
    if (i < 20) first.push_back(p);
    salsa[f.segments[static_cast<std::size_t>(p)].clip]++;
  }
  EXPECT_GT(salsa[0], plain[0] + 400) << plain[0] << " " << salsa[0];
  EXPECT_GT(salsa[2], 0);  // other styles stay in play
  rng.seed(7);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(lookup.pick(d, rng), first[static_cast<std::size_t>(i)]);
  EXPECT_FALSE(styles_for_genre("salsa").empty());
  EXPECT_TRUE(styles_for_genre("polka").empty());
}

TEST(SegmentLookup, RepeatsWeighLessAndUnseenFramesWeighMore) {
  const Fixture f;
  const SegmentLookup lookup(f.segments);
  const analysis::Descriptor d = music(120, 0.5f);
  const std::vector<int> c = lookup.candidates(d);
  ASSERT_GE(c.size(), 4u);
  const auto share = [&](const std::vector<int>& plays, const std::vector<float>& unseen,
                         int which) {
    std::mt19937_64 rng(3);
    int hits = 0;
    for (int i = 0; i < 4000; ++i) hits += lookup.pick(d, rng, plays, unseen) == which;
    return static_cast<double>(hits) / 4000.0;
  };
  const int a = c[0], b = c[1];
  const double even = 1.0 / static_cast<double>(c.size());
  std::vector<int> plays(f.segments.size(), 0);
  EXPECT_NEAR(share(plays, {}, a), even, 0.03);
  // Played once: a quarter of the weight (repeat_penalty 2).
  plays[static_cast<std::size_t>(a)] = 1;
  const double once = share(plays, {}, a);
  EXPECT_NEAR(once, 0.25 / (static_cast<double>(c.size()) - 0.75), 0.02);
  // Every frame of every candidate shown except b's: b is ten times as likely as another.
  std::vector<float> unseen(f.segments.size(), 0.0f);
  unseen[static_cast<std::size_t>(b)] = 1.0f;
  std::fill(plays.begin(), plays.end(), 0);
  const double fresh = share(plays, unseen, b);
  EXPECT_NEAR(fresh, 11.0 / (11.0 + 1.0 * (static_cast<double>(c.size()) - 1)), 0.03);
  EXPECT_GT(fresh, 3 * even);
}

// A pick draws as std::discrete_distribution did before (so a seed dances as it did), without
// allocating: the same index and the same numbers taken from the generator, for weights of
// every spread, one weight and zeros included.
TEST(SegmentLookup, DiscreteDrawIsTheStandardDistributionsDraw) {
  std::mt19937_64 make(7);
  for (int trial = 0; trial < 2000; ++trial) {
    const std::size_t n = 1 + make() % 40;
    std::vector<double> w(n);
    for (double& x : w) {
      const auto r = make() % 8;
      x = r == 0
              ? 0.0
              : std::ldexp(static_cast<double>(make() % 1000 + 1), -static_cast<int>(make() % 30));
    }
    if (std::accumulate(w.begin(), w.end(), 0.0) <= 0) w[0] = 1;
    std::mt19937_64 a(static_cast<std::uint64_t>(trial)), b = a;
    std::discrete_distribution<std::size_t> standard(w.begin(), w.end());
    const std::size_t want = standard(a);
    EXPECT_EQ(discrete_draw(w, b), want) << "trial " << trial;
    EXPECT_EQ(a(), b()) << "trial " << trial;  // as many numbers taken
  }
}

TEST(SegmentLookup, APickWithScratchIsThePlainPick) {
  Fixture f;
  SegmentLookup lookup(f.segments);
  SegmentLookup::PickScratch scratch = lookup.pick_scratch();
  std::mt19937_64 a(3), b(3);
  std::vector<int> counts(f.segments.size(), 0);
  for (int i = 0; i < 200; ++i) {
    analysis::Descriptor d = music(i % 2 ? 120.0f : 75.0f, 0.1f * static_cast<float>(i % 10));
    if (i % 7 == 0) d = analysis::Descriptor{};
    d.genre[static_cast<std::size_t>(i % 16)] = 0.5f;
    const int plain = lookup.pick(d, a, counts);
    EXPECT_EQ(lookup.pick(d, b, scratch, counts), plain);
    if (plain >= 0) ++counts[static_cast<std::size_t>(plain)];
  }
}

}  // namespace
}  // namespace dancecraft::synth
