#pragma once
// Multinomial logistic (softmax) regression with feature standardisation:
// p = softmax(W (x - mean) * inv_std + b). Shared by the music-type head (music_type.hpp) and
// the tempo-octave corrector (tempo_octave.hpp); trained offline (analysis_train/training.hpp).
#include <cstddef>
#include <span>
#include <vector>

namespace dancecraft::analysis {

// z <- softmax(z), shifted by its maximum: what predict() applies, and training with it.
void softmax_in_place(std::span<double> z);

struct SoftmaxRegression {
  std::vector<float> mean, inv_std;  // features each
  std::vector<float> weight;         // [classes][features]
  std::vector<float> bias;           // classes

  std::size_t features() const { return mean.size(); }
  std::size_t classes() const { return bias.size(); }
  // `x`: features() values; `p`: classes() probabilities.
  void predict(std::span<const float> x, std::span<float> p) const;
};

}  // namespace dancecraft::analysis
