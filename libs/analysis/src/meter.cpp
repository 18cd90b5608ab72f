#include "dancecraft/analysis/meter.hpp"

#include <algorithm>
#include <cmath>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

MeterTracker::MeterTracker(MeterOptions options) : options_(options) {
  if (!(options_.fps > 0) || !(options_.window_s > 0)) fail("MeterTracker", "fps and window_s must be positive");
  down_.assign(static_cast<std::size_t>(std::lround(options_.fps * options_.window_s)), 0.0f);
  at_beat_.reserve(64);
}

void MeterTracker::push(std::span<const float> beat, std::span<const float> downbeat) {
  if (beat.size() != downbeat.size()) fail("MeterTracker", "beat and downbeat spans differ in size");
  for (float d : downbeat) {
    down_[total_ % down_.size()] = std::isfinite(d) ? d : 0.0f;
    ++total_;
    ++frames_;
  }
}

void MeterTracker::restart() {
  frames_ = 0;
  smoothed_ = {};
  have_ = false;
}

Meter MeterTracker::update(double now_s, float tempo_bpm, double last_beat_s) {
  const std::size_t n = std::min(frames_, down_.size());
  if (tempo_bpm > 0 && last_beat_s >= 0 && n > 0) {
    // Frame f of the stream is at f / fps; the window holds frames [total - n, total).
    const double period = 60.0 / tempo_bpm * options_.fps;
    const double newest = std::min(static_cast<double>(total_) - 1, now_s * options_.fps);
    const double oldest = static_cast<double>(total_ - n);
    double beat = last_beat_s * options_.fps;
    // The grid from the last beat backwards, within the window (a beat after now_s is not heard).
    while (beat > newest) beat -= period;
    at_beat_.clear();
    for (; beat >= oldest + 2; beat -= period) {
      const auto centre = static_cast<long>(std::lround(beat));
      float peak = 0;
      for (long f = centre - 2; f <= centre + 2; ++f)
        if (f >= static_cast<long>(oldest) && f <= static_cast<long>(newest))
          peak = std::max(peak, down_[static_cast<std::size_t>(f) % down_.size()]);
      at_beat_.push_back(peak);
    }
    if (static_cast<int>(at_beat_.size()) >= options_.min_beats) {
      std::array<float, 3> now{};
      for (int m = 2; m <= 4; ++m) {
        // Whole bars only, so each phase has as many beats as the others.
        const std::size_t used = at_beat_.size() / static_cast<std::size_t>(m) * static_cast<std::size_t>(m);
        float total = 0, best = 0;
        for (int phase = 0; phase < m; ++phase) {
          float s = 0;
          for (std::size_t k = static_cast<std::size_t>(phase); k < used; k += static_cast<std::size_t>(m)) s += at_beat_[k];
          total += s;
          best = std::max(best, s);
        }
        const auto bars = static_cast<float>(used / static_cast<std::size_t>(m));
        // The best phase's mean beat against the mean of the others.
        now[static_cast<std::size_t>(m - 2)] = best / bars - (total - best) / (bars * static_cast<float>(m - 1));
      }
      if (!have_) smoothed_ = now, have_ = true;
      for (std::size_t i = 0; i < 3; ++i) smoothed_[i] += options_.smoothing * (now[i] - smoothed_[i]);
    }
  }
  Meter out;
  out.contrast = smoothed_;
  if (!have_) return out;
  const float duple = std::max(smoothed_[0], smoothed_[2]), triple = smoothed_[1];
  const float best = std::max(duple, triple);
  if (best < options_.min_contrast) return out;
  const bool is_triple = triple > duple + options_.margin;
  out.beats_per_bar = is_triple ? 3 : (smoothed_[2] >= smoothed_[0] ? 4 : 2);
  out.confidence = std::clamp(std::abs(triple - duple) / best, 0.0f, 1.0f);
  return out;
}

}  // namespace dancecraft::analysis
