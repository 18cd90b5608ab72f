#include "dancecraft/analysis/softmax_regression.hpp"

#include <algorithm>
#include <cmath>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

void softmax_in_place(std::span<double> z) {
  const double m = *std::max_element(z.begin(), z.end());
  double s = 0;
  for (double& v : z) s += v = std::exp(v - m);
  for (double& v : z) v /= s;
}

void SoftmaxRegression::predict(std::span<const float> x, std::span<float> p) const {
  const std::size_t n = features(), k = classes();
  if (x.size() < n || p.size() != k) fail("softmax regression", "input sizes do not match");
  double z[16];
  std::vector<double> big;
  std::span<double> zs(z, std::min<std::size_t>(k, 16));
  if (k > 16) {
    big.assign(k, 0.0);
    zs = big;
  }
  for (std::size_t c = 0; c < k; ++c) {
    const float* w = weight.data() + c * n;
    double s = bias[c];
    for (std::size_t i = 0; i < n; ++i) s += w[i] * (x[i] - mean[i]) * inv_std[i];
    zs[c] = s;
  }
  softmax_in_place(zs);
  for (std::size_t c = 0; c < k; ++c) p[c] = static_cast<float>(zs[c]);
}

}  // namespace dancecraft::analysis
