#pragma once
// Training of the analyzer's two small heads, offline: softmax regression trained full-batch by
// gradient descent with L2, and the music-type head on it. Only `dancecraft train-music-type`,
// `train-tempo-octave` and the tests link this; the analyzer only predicts.
#include <cstddef>
#include <span>

#include "dancecraft/analysis/music_type.hpp"
#include "dancecraft/analysis/softmax_regression.hpp"

namespace dancecraft::analysis {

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

using TrainOptions = SoftmaxTrainOptions;
// Full-batch gradient descent with L2, on rows of kHeadFeatures; labels 0/1/2. Deterministic.
MusicTypeHead train_music_type_head(std::span<const float> features, std::span<const int> labels,
                                    const TrainOptions& options = {});

}  // namespace dancecraft::analysis
