#pragma once
// Multinomial logistic (softmax) regression with feature standardisation, trained full-batch
// by gradient descent with L2: p = softmax(W (x - mean) * inv_std + b). Shared by the
// music-type head (music_type.hpp) and the tempo-octave corrector (tempo_octave.hpp).
#include <cstddef>
#include <span>
#include <vector>

namespace dancecraft::analysis {

struct SoftmaxRegression {
  std::vector<float> mean, inv_std;  // features each
  std::vector<float> weight;         // [classes][features]
  std::vector<float> bias;           // classes

  std::size_t features() const { return mean.size(); }
  std::size_t classes() const { return bias.size(); }
  // `x`: features() values; `p`: classes() probabilities.
  void predict(std::span<const float> x, std::span<float> p) const;
};

struct SoftmaxTrainOptions {
  float l2 = 1e-3f;
  int iterations = 400;
  float learning_rate = 0.5f;
  bool balance_classes = true;
};

// Rows of `features` values; labels in 0 .. classes-1. Deterministic.
SoftmaxRegression train_softmax_regression(std::span<const float> rows, std::span<const int> labels,
                                           std::size_t features, std::size_t classes,
                                           const SoftmaxTrainOptions& options = {});

}  // namespace dancecraft::analysis
