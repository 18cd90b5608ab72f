#include "dancecraft/analysis_train/training.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

SoftmaxRegression train_softmax_regression(std::span<const float> features,
                                           std::span<const int> labels, std::size_t n,
                                           std::size_t k, const SoftmaxTrainOptions& options) {
  const std::size_t rows = labels.size();
  if (rows == 0 || n == 0 || k < 2 || features.size() != rows * n)
    fail("softmax regression", "features and labels disagree");
  SoftmaxRegression h;
  h.mean.assign(n, 0.f);
  h.inv_std.assign(n, 1.f);
  std::vector<double> mean(n, 0), var(n, 0);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t i = 0; i < n; ++i) mean[i] += features[r * n + i];
  for (double& m : mean) m /= static_cast<double>(rows);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t i = 0; i < n; ++i) {
      const double d = features[r * n + i] - mean[i];
      var[i] += d * d;
    }
  for (std::size_t i = 0; i < n; ++i) {
    h.mean[i] = static_cast<float>(mean[i]);
    const double sd = std::sqrt(var[i] / static_cast<double>(rows));
    h.inv_std[i] = sd > 1e-6 ? static_cast<float>(1.0 / sd) : 0.f;  // constant feature: ignored
  }
  std::vector<double> count(k, 0.0);
  for (int l : labels) {
    if (l < 0 || static_cast<std::size_t>(l) >= k) fail("softmax regression", "label out of range");
    count[static_cast<std::size_t>(l)] += 1;
  }
  std::vector<double> class_w(k, 1.0);
  if (options.balance_classes)
    for (std::size_t c = 0; c < k; ++c)
      class_w[c] =
          count[c] > 0 ? static_cast<double>(rows) / (static_cast<double>(k) * count[c]) : 0.0;

  std::vector<float> x(rows * n);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t i = 0; i < n; ++i)
      x[r * n + i] = (features[r * n + i] - h.mean[i]) * h.inv_std[i];
  std::vector<double> w(k * n, 0.0), grad(k * n), b(k, 0.0), gb(k), z(k);
  double wsum = 0;
  for (int l : labels) wsum += class_w[static_cast<std::size_t>(l)];
  for (int it = 0; it < options.iterations; ++it) {
    std::fill(grad.begin(), grad.end(), 0.0);
    std::fill(gb.begin(), gb.end(), 0.0);
    for (std::size_t r = 0; r < rows; ++r) {
      const float* xr = x.data() + r * n;
      for (std::size_t c = 0; c < k; ++c) {
        double s = b[c];
        for (std::size_t i = 0; i < n; ++i) s += w[c * n + i] * xr[i];
        z[c] = s;
      }
      softmax_in_place(z);
      const auto l = static_cast<std::size_t>(labels[r]);
      for (std::size_t c = 0; c < k; ++c) {
        const double g = class_w[l] * (z[c] - (c == l ? 1.0 : 0.0)) / wsum;
        gb[c] += g;
        for (std::size_t i = 0; i < n; ++i) grad[c * n + i] += g * xr[i];
      }
    }
    for (std::size_t q = 0; q < w.size(); ++q)
      w[q] -= options.learning_rate * (grad[q] + options.l2 * w[q]);
    for (std::size_t c = 0; c < k; ++c) b[c] -= options.learning_rate * gb[c];
  }
  h.weight.assign(w.begin(), w.end());
  h.bias.assign(b.begin(), b.end());
  return h;
}

MusicTypeHead train_music_type_head(std::span<const float> features, std::span<const int> labels,
                                    const TrainOptions& options) {
  const SoftmaxRegression r = train_softmax_regression(
      features, labels, static_cast<std::size_t>(kHeadFeatures), 3, options);
  MusicTypeHead h;
  h.mean = r.mean;
  h.inv_std = r.inv_std;
  h.weight = r.weight;
  std::copy(r.bias.begin(), r.bias.end(), h.bias.begin());
  return h;
}

}  // namespace dancecraft::analysis
