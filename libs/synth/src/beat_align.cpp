#include "dancecraft/synth/beat_align.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace dancecraft::synth {

double beat_align_score(std::span<const double> music, std::span<const double> motion,
                        double sigma) {
  if (music.empty() || motion.empty() || !(sigma > 0)) return 0.0;
  std::vector<double> sorted(motion.begin(), motion.end());
  std::sort(sorted.begin(), sorted.end());
  double total = 0;
  for (double b : music) {
    // The nearest motion beat: the one at or after b, or the one before it.
    const auto it = std::lower_bound(sorted.begin(), sorted.end(), b);
    double d = std::numeric_limits<double>::infinity();
    if (it != sorted.end()) d = std::min(d, *it - b);
    if (it != sorted.begin()) d = std::min(d, b - *(it - 1));
    total += std::exp(-d * d / (2 * sigma * sigma));
  }
  return total / static_cast<double>(music.size());
}

}  // namespace dancecraft::synth
