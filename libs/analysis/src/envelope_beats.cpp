#include "dancecraft/analysis/envelope_beats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dancecraft::analysis {

std::vector<int> envelope_beats(std::span<const float> envelope, double fps, double bpm,
                                const EnvelopeBeatOptions& options) {
  std::vector<int> beats;
  const int n = static_cast<int>(envelope.size());
  if (!(bpm > 0) || !(fps > 0)) return beats;
  const double period = 60.0 * fps / bpm;  // frames per beat
  if (n < static_cast<int>(2 * period) + 2) return beats;
  // Onset strength normalised by its standard deviation (non-finite values count as 0).
  std::vector<double> onset(static_cast<std::size_t>(n));
  double mean = 0, sq = 0;
  for (int i = 0; i < n; ++i) {
    const float v = envelope[static_cast<std::size_t>(i)];
    onset[static_cast<std::size_t>(i)] = std::isfinite(v) ? v : 0.0;
    mean += onset[static_cast<std::size_t>(i)];
  }
  mean /= n;
  for (double v : onset) sq += (v - mean) * (v - mean);
  const double sd = std::sqrt(sq / n);
  if (sd <= 0) return beats;
  for (double& v : onset) v /= sd;
  // Local score: the onsets smoothed by a Gaussian of period / 32 (librosa's window).
  const int half = static_cast<int>(std::round(period));
  std::vector<double> local(static_cast<std::size_t>(n), 0.0);
  for (int i = 0; i < n; ++i)
    for (int k = -half; k <= half; ++k) {
      const int j = i + k;
      if (j < 0 || j >= n) continue;
      const double z = k * 32.0 / period;
      local[static_cast<std::size_t>(i)] +=
          std::exp(-0.5 * z * z) * onset[static_cast<std::size_t>(j)];
    }
  // Forward pass: the best chain of beats ending at each frame.
  std::vector<double> cumulative(static_cast<std::size_t>(n), 0.0);
  std::vector<int> back(static_cast<std::size_t>(n), -1);
  const double max_local = *std::max_element(local.begin(), local.end());
  bool started = false;
  for (int i = 0; i < n; ++i) {
    double best = -std::numeric_limits<double>::infinity();
    int arg = -1;
    const int lo = std::max(0, i - static_cast<int>(std::round(2 * period)));
    const int hi = i - static_cast<int>(std::round(period / 2));
    for (int t = lo; t <= hi; ++t) {
      const double ratio = (i - t) / period;
      const double score = cumulative[static_cast<std::size_t>(t)] -
                           options.tightness * std::log(ratio) * std::log(ratio);
      if (score > best) best = score, arg = t;
    }
    // Until the first real onset, a frame starts a chain of its own (librosa's first beat).
    cumulative[static_cast<std::size_t>(i)] =
        local[static_cast<std::size_t>(i)] + (started && arg >= 0 ? best : 0.0);
    back[static_cast<std::size_t>(i)] = started ? arg : -1;
    if (!started && local[static_cast<std::size_t>(i)] > 0.01 * max_local) started = true;
  }
  // The last beat: the last local maximum of the cumulative score above half the median of
  // those maxima.
  std::vector<double> maxima;
  for (int i = 1; i + 1 < n; ++i)
    if (cumulative[static_cast<std::size_t>(i)] >= cumulative[static_cast<std::size_t>(i - 1)] &&
        cumulative[static_cast<std::size_t>(i)] > cumulative[static_cast<std::size_t>(i + 1)])
      maxima.push_back(cumulative[static_cast<std::size_t>(i)]);
  if (maxima.empty()) return beats;
  std::vector<double> sorted = maxima;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                   sorted.end());
  const double threshold = 0.5 * sorted[sorted.size() / 2];
  int last = -1;
  for (int i = n - 2; i >= 1 && last < 0; --i)
    if (cumulative[static_cast<std::size_t>(i)] >= cumulative[static_cast<std::size_t>(i - 1)] &&
        cumulative[static_cast<std::size_t>(i)] > cumulative[static_cast<std::size_t>(i + 1)] &&
        cumulative[static_cast<std::size_t>(i)] > threshold)
      last = i;
  for (int b = last; b >= 0; b = back[static_cast<std::size_t>(b)]) beats.push_back(b);
  std::reverse(beats.begin(), beats.end());
  return beats;
}

}  // namespace dancecraft::analysis
