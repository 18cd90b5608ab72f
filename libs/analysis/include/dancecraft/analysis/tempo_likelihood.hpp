#pragma once
// A learned per-window tempo likelihood for TempoTracker: log L(b) = w . f(b) for every tempo
// bin b, with one weight vector shared by all bins (a conditional logit over the bins). The
// features of a bin are what the hand-set likelihood already combines (comb score, bar
// support, subdivision ratios, a log-normal prior) plus context the hand-set rule cannot
// weigh: the comb score of the same window at 2x, 1/2x, 3/2x, 2/3x, 3x and 1/3x the tempo,
// the activation on the half and third subdivisions, and a smooth learned tempo preference
// (radial basis functions of log tempo). A linear model with a few dozen weights cannot
// memorise the corpus' songs the way the YAMNet-embedding corrector did (tempo_octave.hpp).
//
// Trained by `bench_tempo_tune --train-likelihood OUT` on the corpus' training split (BeatNet
// activations, time-stretched for more tempi), full-batch Adam on the cross-entropy of the
// softmax over bins against the labelled tempo's bin.
#include <array>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace dancecraft::analysis {

inline constexpr int kTempoFeatures = 22;
// Names for the model file and the docs, in feature order.
std::span<const char* const> tempo_feature_names();

struct TempoLikelihoodModel {
  std::array<float, kTempoFeatures> weight{};
  std::string trained_on;
  // Log-likelihood of one bin from its feature row (kTempoFeatures values).
  float log_likelihood(std::span<const float> features) const;
};

// JSON ("dancecraft tempo likelihood v1"). load throws Error naming the file when it is
// missing, malformed, of the wrong size or holds non-finite weights; save writes atomically.
TempoLikelihoodModel load_tempo_likelihood(const std::filesystem::path& file);
void save_tempo_likelihood(const TempoLikelihoodModel& model, const std::filesystem::path& file);

// One training window: the tracker's feature matrix (bins x kTempoFeatures, row-major) and
// the labelled tempo as a fractional bin index.
struct TempoTrainingSet {
  std::size_t bins = 0;
  std::vector<float> features;    // windows x bins x kTempoFeatures
  std::vector<float> target_bin;  // windows
  std::size_t windows() const { return target_bin.size(); }
};

struct TempoFitOptions {
  int iterations = 300;
  float learning_rate = 0.05f;
  float l2 = 1e-4f;
  float target_sigma_bins = 1.0f;  // the label spread over neighbouring bins (about 1 %)
  int threads = 2;
};

// Deterministic. `progress(iteration, loss)` is called every 25 iterations when set.
TempoLikelihoodModel fit_tempo_likelihood(const TempoTrainingSet& data,
                                          const TempoFitOptions& options = {},
                                          const std::function<void(int, double)>& progress = {});

// Mean cross-entropy of `model` on `data` (the fit's objective without the L2 term).
double tempo_likelihood_loss(const TempoLikelihoodModel& model, const TempoTrainingSet& data,
                             float target_sigma_bins = 1.0f);

}  // namespace dancecraft::analysis
