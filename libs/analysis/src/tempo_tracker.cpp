#include "dancecraft/analysis/tempo_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

TempoTracker::TempoTracker(TempoTrackerOptions options) : options_(options) {
  if (!(options_.min_bpm > 0 && options_.max_bpm > options_.min_bpm && options_.fps > 0 &&
        options_.window_s > 0 && options_.bins_per_octave > 1))
    fail("TempoTracker", "invalid options");
  const float octaves = std::log2(options_.max_bpm / options_.min_bpm);
  const auto n = static_cast<std::size_t>(std::ceil(octaves * options_.bins_per_octave)) + 1;
  bpm_.resize(n);
  period_.resize(n);
  prior_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    bpm_[i] = options_.min_bpm * std::exp2(static_cast<float>(i) / options_.bins_per_octave);
    period_[i] = static_cast<float>(60.0 * options_.fps / bpm_[i]);
    const float o = std::log2(bpm_[i] / options_.prior_bpm) / options_.prior_octaves;
    prior_[i] = std::exp(-0.5f * o * o);
  }
  const int half = static_cast<int>(std::ceil(3 * options_.drift_bins));
  for (int k = -half; k <= half; ++k)
    kernel_.push_back(std::exp(-0.5f * (k / options_.drift_bins) * (k / options_.drift_bins)));
  const float ksum = std::accumulate(kernel_.begin(), kernel_.end(), 0.f);
  for (float& k : kernel_) k /= ksum;
  posterior_.assign(n, 0.f);
  predicted_.assign(n, 0.f);
  likelihood_.assign(n, 0.f);
  score_.assign(n, 0.f);
  best_phase_.assign(n, 0);
  const auto window_frames = static_cast<std::size_t>(std::lround(options_.window_s * options_.fps));
  history_.assign(window_frames, 0.f);
  window_.assign(window_frames, 0.f);
  dilated_.assign(window_frames, 0.f);
  reset();
}

void TempoTracker::reset() {
  std::fill(posterior_.begin(), posterior_.end(), 0.f);
  have_posterior_ = false;
}

void TempoTracker::push(std::span<const float> activation) {
  for (float a : activation) {
    history_[total_frames_ % history_.size()] = std::isfinite(a) ? std::clamp(a, 0.f, 1.f) : 0.f;
    ++total_frames_;
  }
}

void TempoTracker::score_window(std::span<const float> w) {
  const std::size_t n = w.size();
  // A beat may fall a frame off the grid of a fractional period: dilate by one frame.
  for (std::size_t t = 0; t < n; ++t) {
    float m = w[t];
    if (t > 0) m = std::max(m, w[t - 1]);
    if (t + 1 < n) m = std::max(m, w[t + 1]);
    dilated_[t] = m;
  }
  for (std::size_t b = 0; b < bpm_.size(); ++b) {
    const float p = period_[b];
    const int phases = std::max(1, static_cast<int>(std::ceil(p)));
    float best = 0;
    int best_f = 0;
    for (int f = 0; f < phases; ++f) {
      float s = 0;
      int count = 0;
      // Walk the grid back from the window's end so the phase is anchored at "now".
      for (float t = static_cast<float>(n - 1 - f); t >= 0; t -= p) {
        s += dilated_[static_cast<std::size_t>(std::lround(t))];
        ++count;
      }
      const float v = count > 0 ? s * s / static_cast<float>(count) : 0.f;
      if (v > best) {
        best = v;
        best_f = f;
      }
    }
    score_[b] = best;
    best_phase_[b] = best_f;
  }
}

TempoEstimate TempoTracker::update(double now_s) {
  TempoEstimate est;
  const std::size_t wn = history_.size();
  const std::size_t have = std::min(total_frames_, wn);
  if (have < static_cast<std::size_t>(options_.fps)) return est;  // under 1 s of activation
  // Unroll the ring into window_ (oldest first); the window may be short at the start.
  const std::span<float> w(window_.data(), have);
  for (std::size_t i = 0; i < have; ++i) w[i] = history_[(total_frames_ - have + i) % wn];
  const float peak = *std::max_element(w.begin(), w.end());
  const double newest_frame_s = static_cast<double>(total_frames_ - 1) / options_.fps;

  if (peak < options_.min_activation) {
    if (now_s - last_beat_seen_s_ > options_.reset_after_s) reset();
  } else {
    last_beat_seen_s_ = now_s;
    score_window(w);
    const float best = *std::max_element(score_.begin(), score_.end());
    for (std::size_t b = 0; b < bpm_.size(); ++b)
      likelihood_[b] = best > 0 ? std::exp(options_.sharpness * (score_[b] / best - 1.f)) * prior_[b] : 0.f;
    std::size_t raw = 0;
    for (std::size_t b = 1; b < bpm_.size(); ++b)
      if (likelihood_[b] > likelihood_[raw]) raw = b;
    est.raw_bpm = bpm_[raw];

    // Predict: drift, plus the jump floor spread by the prior.
    const float prior_sum = std::accumulate(prior_.begin(), prior_.end(), 0.f);
    const int half = static_cast<int>(kernel_.size() / 2);
    const auto nb = static_cast<int>(bpm_.size());
    for (int b = 0; b < nb; ++b) {
      float v = 0;
      if (have_posterior_)
        for (int k = -half; k <= half; ++k) {
          const int j = std::clamp(b + k, 0, nb - 1);
          v += kernel_[static_cast<std::size_t>(k + half)] * posterior_[static_cast<std::size_t>(j)];
        }
      const float floor = have_posterior_ ? options_.jump_probability : 1.f;
      predicted_[static_cast<std::size_t>(b)] =
          (have_posterior_ ? (1.f - floor) * v : 0.f) + floor * prior_[static_cast<std::size_t>(b)] / prior_sum;
    }
    float total = 0;
    for (std::size_t b = 0; b < bpm_.size(); ++b) total += posterior_[b] = predicted_[b] * likelihood_[b];
    if (total > 0)
      for (float& p : posterior_) p /= total;
    have_posterior_ = total > 0;
  }
  if (!have_posterior_) return est;

  std::size_t map = 0;
  for (std::size_t b = 1; b < bpm_.size(); ++b)
    if (posterior_[b] > posterior_[map]) map = b;
  // Parabolic refinement between neighbouring bins, in log tempo.
  float offset = 0;
  if (map > 0 && map + 1 < bpm_.size()) {
    const float l = posterior_[map - 1], c = posterior_[map], r = posterior_[map + 1];
    const float d = l - 2 * c + r;
    if (d < 0) offset = std::clamp(0.5f * (l - r) / d, -0.5f, 0.5f);
  }
  est.bpm = options_.min_bpm * std::exp2((static_cast<float>(map) + offset) / options_.bins_per_octave);
  float mass = 0;
  const float tol = std::log2(1.04f) * options_.bins_per_octave;
  for (std::size_t b = 0; b < bpm_.size(); ++b)
    if (std::abs(static_cast<float>(b) - static_cast<float>(map)) <= tol) mass += posterior_[b];
  est.confidence = std::clamp(mass * std::min(1.f, peak / 0.5f), 0.f, 1.f);

  // Beat grid: the comb's best phase for this tempo, refined to the nearest activation peak.
  if (peak >= options_.min_activation) {
    const std::size_t last = have - 1 - static_cast<std::size_t>(best_phase_[map]);
    std::size_t beat = last;
    for (std::size_t t = (last >= 2 ? last - 2 : 0); t <= std::min(have - 1, last + 2); ++t)
      if (w[t] > w[beat]) beat = t;
    est.last_beat_s = newest_frame_s - static_cast<double>(have - 1 - beat) / options_.fps;
  }
  if (est.last_beat_s >= 0) {
    const double period_s = 60.0 / est.bpm;
    double next = est.last_beat_s + period_s;
    while (next <= now_s) next += period_s;
    est.next_beat_s = next;
    est.beat_phase = static_cast<float>(1.0 - (next - now_s) / period_s);
  }
  return est;
}

}  // namespace dancecraft::analysis
