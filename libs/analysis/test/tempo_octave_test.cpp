#include "dancecraft/analysis/tempo_octave.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <random>

#include "dancecraft/analysis/tempo_tracker.hpp"
#include "dancecraft/analysis_train/training.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {
namespace {

// Constructed hops: the tracker's tempo T and an "embedding" whose first value says how fast
// the music really is; the right multiplier follows from both.
struct Example {
  std::vector<float> x;
  int label;
};

std::vector<Example> constructed(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> truth_bpm(60, 200), noise(-0.05f, 0.05f);
  std::vector<Example> out;
  const std::array<float, 3> wrong = {0.5f, 1.f, 2.f};  // tracker reports truth * wrong
  for (int i = 0; i < n; ++i) {
    const float truth = truth_bpm(rng);
    const float w = wrong[static_cast<std::size_t>(i) % 3];
    const float bpm = truth * w;
    if (bpm < 55 || bpm > 215) continue;
    std::vector<float> x(static_cast<std::size_t>(kOctaveFeatures), 0.f);
    x[0] = std::log2(bpm / 100.f);
    x[kOctaveExtraFeatures] = std::log2(truth / 100.f) + noise(rng);  // "genre" knows the pace
    const int label = octave_label(bpm, truth);
    out.push_back({x, label});
  }
  return out;
}

TEST(TempoOctave, LabelsPickTheMultiplierThatMatchesTheTruth) {
  EXPECT_EQ(octave_label(120, 121), kOctaveIdentity);
  EXPECT_EQ(kOctaveMultipliers[static_cast<std::size_t>(octave_label(176, 88))], 0.5f);
  EXPECT_EQ(kOctaveMultipliers[static_cast<std::size_t>(octave_label(69, 138))], 2.f);
  EXPECT_EQ(kOctaveMultipliers[static_cast<std::size_t>(octave_label(57, 171))], 3.f);
  EXPECT_EQ(octave_label(100, 130), -1);
  EXPECT_EQ(octave_label(0, 130), -1);
}

TEST(TempoOctave, TrainedCorrectorPicksTheRightMultiplierAndRoundTrips) {
  const auto train = constructed(900, 1), test = constructed(300, 2);
  std::vector<float> x;
  std::vector<int> y;
  for (const auto& e : train) {
    x.insert(x.end(), e.x.begin(), e.x.end());
    y.push_back(e.label);
  }
  TempoOctaveCorrector c;
  c.model =
      train_softmax_regression(x, y, static_cast<std::size_t>(kOctaveFeatures),
                               static_cast<std::size_t>(kOctaveClasses), {1e-4f, 300, 0.5f, false});
  std::vector<float> p(static_cast<std::size_t>(kOctaveClasses));
  int correct = 0;
  for (const auto& e : test) {
    c.model.predict(e.x, p);
    correct += (std::max_element(p.begin(), p.end()) - p.begin()) == e.label;
  }
  EXPECT_GT(correct, static_cast<int>(test.size()) * 9 / 10);

  const auto file = std::filesystem::temp_directory_path() /
                    ("tempo_octave_" + std::to_string(getpid()) + ".json");
  c.smoothing = 0.25f;
  c.trained_on = "test";
  save_tempo_octave(c, file);
  const TempoOctaveCorrector back = load_tempo_octave(file);
  EXPECT_EQ(back.model.weight, c.model.weight);
  EXPECT_EQ(back.model.bias, c.model.bias);
  EXPECT_EQ(back.model.mean, c.model.mean);
  EXPECT_FLOAT_EQ(back.smoothing, 0.25f);
  EXPECT_EQ(back.trained_on, "test");
  std::vector<float> q(p.size());
  c.model.predict(test[0].x, p);
  back.model.predict(test[0].x, q);
  EXPECT_EQ(p, q);

  std::ofstream(file) << R"({"mean": [1, 2], "inv_std": [1], "weight": [], "bias": [0]})";
  EXPECT_THROW(load_tempo_octave(file), Error);
  std::ofstream(file) << "not json";
  EXPECT_THROW(load_tempo_octave(file), Error);
  std::filesystem::remove(file);
}

TEST(TempoOctave, SmootherDoesNotFlipOnOneHop) {
  TempoOctaveSmoother s;
  const std::vector<float> one = {0, 0, 1, 0, 0}, half = {0, 1, 0, 0, 0};
  EXPECT_EQ(s.update(one, 0.3f), 1.f);
  EXPECT_EQ(s.update(half, 0.3f), 1.f);  // one hop is not enough
  for (int i = 0; i < 5; ++i) s.update(half, 0.3f);
  EXPECT_EQ(s.update(half, 0.3f), 0.5f);
  s.reset();
  EXPECT_EQ(s.update(one, 0.3f), 1.f);
}

TEST(TempoOctave, FeaturesReadTheTrackerAroundEachMultiple) {
  TempoTracker tracker;
  std::vector<float> act(50 * 6, 0.f);
  for (std::size_t i = 0; i < act.size(); i += 25) act[i] = 1.f;  // 120 BPM
  tracker.push(act);
  const TempoEstimate e = tracker.update(6.0);
  std::vector<float> f(static_cast<std::size_t>(kOctaveFeatures));
  TempoOctaveInput in;
  in.bpm = e.bpm;
  tempo_octave_features(tracker, in, f);
  EXPECT_NEAR(f[0], std::log2(e.bpm / 100.f), 1e-6);
  for (float v : f) EXPECT_TRUE(std::isfinite(v));
  std::vector<float> wrong(3);
  EXPECT_THROW(tempo_octave_features(tracker, in, wrong), Error);
}

}  // namespace
}  // namespace dancecraft::analysis
