#include "dancecraft/synth/presence_gate.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace dancecraft::synth {
namespace {

using analysis::MusicType;
using analysis::NoneReason;

analysis::Descriptor hop(bool music, float p_music = 0.6f, NoneReason none = NoneReason::kNoise) {
  analysis::Descriptor d;
  d.type = music ? MusicType::kFast : MusicType::kNone;
  d.reason = music ? NoneReason::kMusic : none;
  d.type_probability =
      music ? std::array<float, 3>{1 - p_music, 0, p_music} : std::array<float, 3>{0.8f, 0, 0.2f};
  return d;
}

// The hops (indices) at which the gate's state changed.
std::vector<int> changes(PresenceGate& g, const std::vector<bool>& heard) {
  std::vector<int> at;
  bool state = g.music();
  for (int i = 0; i < static_cast<int>(heard.size()); ++i) {
    g.apply(hop(heard[static_cast<std::size_t>(i)]));
    if (g.music() != state) at.push_back(i), state = g.music();
  }
  return at;
}

TEST(PresenceGate, FlickeringInputChangesTheStateAtMostOncePerDwell) {
  const PresenceGateOptions o;
  std::vector<std::vector<bool>> patterns;
  for (int period : {2, 3, 4, 5, 6, 9}) {  // on for half, off for half
    std::vector<bool> p;
    for (int i = 0; i < 400; ++i) p.push_back(i % period < (period + 1) / 2);
    patterns.push_back(p);
  }
  std::mt19937 rng(7);
  for (double share : {0.3, 0.5, 0.7}) {  // random flicker
    std::bernoulli_distribution coin(share);
    std::vector<bool> p;
    for (int i = 0; i < 400; ++i) p.push_back(coin(rng));
    patterns.push_back(p);
  }
  for (std::size_t k = 0; k < patterns.size(); ++k) {
    PresenceGate g(o);
    const std::vector<int> at = changes(g, patterns[k]);
    for (std::size_t i = 1; i < at.size(); ++i)
      EXPECT_GE(at[i] - at[i - 1], o.dwell_hops)
          << "pattern " << k << ", changes " << i - 1 << " and " << i;
  }
}

TEST(PresenceGate, MusicThatFlickersHalfTheTimeKeepsTheDancerDancing) {
  // A sparse groove the analyzer calls none on every other hop: once started, music holds.
  PresenceGate g;
  std::vector<bool> p;
  for (int i = 0; i < 200; ++i) p.push_back(i % 2 == 0);
  const std::vector<int> at = changes(g, p);
  ASSERT_EQ(at.size(), 1u);
  EXPECT_LE(at[0], 2);
  // Every hop the dancer reads is music, with the last music hop's type and probabilities.
  PresenceGate h;
  for (int i = 0; i < 40; ++i) {
    const analysis::Descriptor out = h.apply(hop(i % 2 == 0, 0.7f));
    if (i >= 2) {
      EXPECT_EQ(out.type, MusicType::kFast) << i;
      EXPECT_FLOAT_EQ(out.type_probability[2], 0.7f) << i;
    }
  }
}

TEST(PresenceGate, MusicThatHoldsStartsWithinTwoHopsAndSureMusicAtOnce) {
  PresenceGate unsure;
  unsure.apply(hop(true, 0.6f));
  EXPECT_FALSE(unsure.music());
  unsure.apply(hop(true, 0.6f));
  EXPECT_TRUE(unsure.music());
  PresenceGate sure;
  sure.apply(hop(true, 0.95f));
  EXPECT_TRUE(sure.music());
  // One unsure music hop in noise starts nothing, and reads as none.
  PresenceGate noise;
  for (int i = 0; i < 30; ++i) {
    const analysis::Descriptor out = noise.apply(hop(i % 5 == 0, 0.6f));
    EXPECT_EQ(out.type, MusicType::kNone) << i;
  }
  EXPECT_EQ(noise.changes(), 0);
}

TEST(PresenceGate, SilenceThatHoldsStopsWithinTwoHopsAndOtherNoneWithinThree) {
  for (NoneReason why : {NoneReason::kSilence, NoneReason::kNoise, NoneReason::kSpeech}) {
    PresenceGate g;
    for (int i = 0; i < 10; ++i) g.apply(hop(true));
    ASSERT_TRUE(g.music());
    int hops = 0;
    while (g.music() && hops < 20) g.apply(hop(false, 0, why)), ++hops;
    EXPECT_EQ(hops, why == NoneReason::kSilence ? 2 : 3) << static_cast<int>(why);
  }
}

TEST(PresenceGate, AStopRightAfterAStartWaitsForTheDwell) {
  PresenceGate g;
  g.apply(hop(true, 0.95f));
  ASSERT_TRUE(g.music());
  int hops = 0;
  while (g.music() && hops < 20) g.apply(hop(false, 0, NoneReason::kSilence)), ++hops;
  EXPECT_EQ(hops, PresenceGateOptions{}.dwell_hops);
}

TEST(PresenceGate, DisabledPassesEveryHopThrough) {
  PresenceGate g(PresenceGateOptions{.enabled = false});
  for (int i = 0; i < 20; ++i) {
    const analysis::Descriptor in = hop(i % 2 == 0);
    EXPECT_EQ(g.apply(in).type, in.type);
  }
}

}  // namespace
}  // namespace dancecraft::synth
