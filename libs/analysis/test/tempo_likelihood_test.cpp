#include "dancecraft/analysis/tempo_likelihood.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <vector>

#include "dancecraft/analysis/tempo_tracker.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {
namespace {

namespace fs = std::filesystem;

// The hand-set rule written as learned weights (tempo_likelihood.hpp's feature order).
TempoLikelihoodModel hand_set() {
  TempoLikelihoodModel m;
  m.weight[0] = 10.f;   // comb
  m.weight[2] = 10.f;   // bar support
  m.weight[3] = -30.f;  // 3:2 ratio
  m.weight[14] = 1.f;   // log-normal prior
  return m;
}

// A click track with a downbeat every 4 beats, at 50 frames/s.
void clicks(double bpm, double seconds, std::vector<float>& beat, std::vector<float>& down) {
  const auto n = static_cast<std::size_t>(seconds * 50);
  beat.assign(n, 0.01f);
  down.assign(n, 0.01f);
  int k = 0;
  for (double t = 0.1; t < seconds; t += 60.0 / bpm, ++k) {
    const auto f = static_cast<std::size_t>(std::lround(t * 50));
    if (f >= n) break;
    (k % 4 == 0 ? down : beat)[f] = 0.9f;
  }
}

TEST(TempoLikelihood, TheHandSetWeightsTrackLikeTheHandSetRule) {
  std::vector<float> beat, down;
  clicks(123, 12, beat, down);
  TempoTrackerOptions learned;
  learned.learned = std::make_shared<TempoLikelihoodModel>(hand_set());
  TempoTracker a, b(learned);
  for (int hop = 1; hop <= 40; ++hop) {
    const std::size_t from = static_cast<std::size_t>((hop - 1) * 15),
                      to = static_cast<std::size_t>(hop * 15);
    a.push(std::span(beat).subspan(from, to - from), std::span(down).subspan(from, to - from));
    b.push(std::span(beat).subspan(from, to - from), std::span(down).subspan(from, to - from));
    const TempoEstimate ea = a.update(hop * 0.3), eb = b.update(hop * 0.3);
    EXPECT_NEAR(ea.bpm, eb.bpm, 1e-3f * std::max(1.f, ea.bpm)) << "hop " << hop;
  }
  EXPECT_NEAR(b.update(12.0).bpm, 123.f, 123.f * 0.04f);
  ASSERT_EQ(b.features().size(), b.bins() * kTempoFeatures);
  for (float f : b.features()) ASSERT_TRUE(std::isfinite(f));
}

TEST(TempoLikelihood, FitLearnsWhichFeatureMarksTheTrueBin) {
  // 300 windows of 40 bins: the true bin has feature 6 at 1 and noise elsewhere; feature 7 is
  // pure noise everywhere (both start at weight 0; the fit starts from the hand-set rule). The
  // fit must put weight on 6, not 7, and rank the true bin first.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  TempoTrainingSet set;
  set.bins = 40;
  for (int w = 0; w < 300; ++w) {
    const int truth = static_cast<int>(u(rng) * 39.99f);
    for (std::size_t b = 0; b < set.bins; ++b)
      for (int k = 0; k < kTempoFeatures; ++k)
        set.features.push_back(k == 6   ? (static_cast<int>(b) == truth ? 1.f : 0.3f * u(rng))
                               : k == 7 ? u(rng)
                                        : 0.f);
    set.target_bin.push_back(static_cast<float>(truth));
  }
  TempoFitOptions o;
  o.iterations = 200;
  o.learning_rate = 0.2f;
  const TempoLikelihoodModel before =
      fit_tempo_likelihood(set, TempoFitOptions{0, 0.05f, 1e-4f, 1.f, 2});
  const TempoLikelihoodModel m = fit_tempo_likelihood(set, o);
  // The target spreads over neighbouring bins (sigma 1), so the loss cannot fall below ~1.4.
  EXPECT_LT(tempo_likelihood_loss(m, set), tempo_likelihood_loss(before, set) - 0.5);
  EXPECT_GT(m.weight[6], 2.f * std::abs(m.weight[7]));
  int right = 0;
  for (std::size_t w = 0; w < set.windows(); ++w) {
    std::size_t best = 0;
    float top = -1e30f;
    for (std::size_t b = 0; b < set.bins; ++b) {
      const float l = m.log_likelihood(
          std::span(set.features).subspan((w * set.bins + b) * kTempoFeatures, kTempoFeatures));
      if (l > top) top = l, best = b;
    }
    right += static_cast<int>(best) == static_cast<int>(set.target_bin[w]);
  }
  EXPECT_GE(right, 290);
}

TEST(TempoLikelihood, SavesLoadsAndRefusesBadFilesByName) {
  const fs::path dir = fs::temp_directory_path() / "dancecraft_tempo_likelihood_test";
  fs::create_directories(dir);
  TempoLikelihoodModel m = hand_set();
  m.trained_on = "test";
  save_tempo_likelihood(m, dir / "ok.json");
  const TempoLikelihoodModel back = load_tempo_likelihood(dir / "ok.json");
  EXPECT_EQ(back.weight, m.weight);
  EXPECT_EQ(back.trained_on, "test");
  const auto err = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    try {
      (void)load_tempo_likelihood(dir / name);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err("junk.json", "{not json").find("junk.json"), std::string::npos);
  EXPECT_NE(err("short.json", R"({"weight": [1, 2]})").find("2 weights"), std::string::npos);
  EXPECT_NE(err("nan.json", R"({"weight": "no"})").find("malformed"), std::string::npos);
  EXPECT_THROW((void)load_tempo_likelihood(dir / "missing.json"), Error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dancecraft::analysis
