#include "dancecraft/analysis/meter.hpp"

#include <algorithm>
#include <cmath>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

MeterTracker::MeterTracker(MeterOptions options) : options_(options) {
  if (!(options_.fps > 0) || !(options_.window_s > 0))
    fail("MeterTracker", "fps and window_s must be positive");
  for (float w : options_.weights)
    if (!(w >= 0) || !std::isfinite(w))
      fail("MeterTracker", "view weights must be finite and >= 0");
  for (auto& r : rings_)
    r.assign(static_cast<std::size_t>(std::lround(options_.fps * options_.window_s)), 0.0f);
  for (auto& a : at_beat_) a.reserve(64);
}

void MeterTracker::push(std::span<const float> beat, std::span<const float> downbeat,
                        std::span<const float> kick, std::span<const float> bass) {
  if (beat.size() != downbeat.size())
    fail("MeterTracker", "beat and downbeat spans differ in size");
  const bool flux = !kick.empty() || !bass.empty();
  if (flux && (kick.size() != beat.size() || bass.size() != beat.size()))
    fail("MeterTracker", "kick and bass spans must be empty or the size of the beat span");
  const std::size_t size = rings_[0].size();
  const auto clean = [](float v) { return std::isfinite(v) && v > 0 ? v : 0.0f; };
  for (std::size_t i = 0; i < beat.size(); ++i) {
    const std::size_t slot = total_ % size;
    rings_[static_cast<std::size_t>(MeterView::kDownbeat)][slot] = clean(downbeat[i]);
    rings_[static_cast<std::size_t>(MeterView::kBeat)][slot] = clean(beat[i]);
    rings_[static_cast<std::size_t>(MeterView::kKick)][slot] = flux ? clean(kick[i]) : 0.0f;
    rings_[static_cast<std::size_t>(MeterView::kBass)][slot] = flux ? clean(bass[i]) : 0.0f;
    ++total_;
    ++frames_;
    flux_frames_ += flux;
  }
}

void MeterTracker::restart() {
  frames_ = 0;
  flux_frames_ = 0;
  smoothed_ = {};
  have_ = false;
}

Meter MeterTracker::update(double now_s, float tempo_bpm, double last_beat_s) {
  const std::size_t size = rings_[0].size();
  const std::size_t n = std::min(frames_, size);
  if (tempo_bpm > 0 && last_beat_s >= 0 && n > 0) {
    // Frame f of the stream is at f / fps; the window holds frames [total - n, total).
    const double period = 60.0 / tempo_bpm * options_.fps;
    const double newest = std::min(static_cast<double>(total_) - 1, now_s * options_.fps);
    const double oldest = static_cast<double>(total_ - n);
    double beat = last_beat_s * options_.fps;
    // The grid from the last beat backwards, within the window (a beat after now_s is not heard).
    while (beat > newest) beat -= period;
    for (auto& a : at_beat_) a.clear();
    for (; beat >= oldest + 2; beat -= period) {
      const auto centre = static_cast<long>(std::lround(beat));
      for (std::size_t v = 0; v < kMeterViews; ++v) {
        float peak = 0;
        for (long f = centre - 2; f <= centre + 2; ++f)
          if (f >= static_cast<long>(oldest) && f <= static_cast<long>(newest))
            peak = std::max(peak, rings_[v][static_cast<std::size_t>(f) % size]);
        at_beat_[v].push_back(peak);
      }
    }
    const std::size_t beats = at_beat_[0].size();
    if (static_cast<int>(beats) >= options_.min_beats) {
      // The flux views count once most of the window came with flux.
      const bool flux = 2 * std::min(flux_frames_, size) > n;
      std::array<float, 3> now{};
      float weight_sum = 0;
      for (std::size_t v = 0; v < kMeterViews; ++v) {
        const bool is_flux = v == static_cast<std::size_t>(MeterView::kKick) ||
                             v == static_cast<std::size_t>(MeterView::kBass);
        const float w = options_.weights[v];
        if (w <= 0 || (is_flux && !flux)) continue;
        weight_sum += w;
        for (int m = 2; m <= 4; ++m) {
          // Whole bars only, so each phase has as many beats as the others.
          const std::size_t used =
              beats / static_cast<std::size_t>(m) * static_cast<std::size_t>(m);
          float total = 0, best = 0;
          for (int phase = 0; phase < m; ++phase) {
            float s = 0;
            for (std::size_t k = static_cast<std::size_t>(phase); k < used;
                 k += static_cast<std::size_t>(m))
              s += at_beat_[v][k];
            total += s;
            best = std::max(best, s);
          }
          const auto bars = static_cast<float>(used / static_cast<std::size_t>(m));
          // The best phase's mean beat against the mean of the others, over the mean beat.
          const float mean = total / (bars * static_cast<float>(m));
          const float contrast = best / bars - (total - best) / (bars * static_cast<float>(m - 1));
          now[static_cast<std::size_t>(m - 2)] += w * contrast / (mean + 1e-3f);
        }
      }
      if (weight_sum > 0) {
        for (float& c : now) c /= weight_sum;
        if (!have_) smoothed_ = now, have_ = true;
        for (std::size_t i = 0; i < 3; ++i)
          smoothed_[i] += options_.smoothing * (now[i] - smoothed_[i]);
      }
    }
  }
  Meter out;
  out.contrast = smoothed_;
  if (!have_) return out;
  const float duple = std::max(smoothed_[0], options_.four_scale * smoothed_[2]),
              triple = smoothed_[1];
  const float best = std::max(duple, triple);
  if (best < options_.min_contrast) return out;
  const bool is_triple = triple > duple + options_.margin;
  out.beats_per_bar = is_triple ? 3 : (options_.four_scale * smoothed_[2] >= smoothed_[0] ? 4 : 2);
  out.confidence = std::clamp(std::abs(triple - duple) / best, 0.0f, 1.0f);
  return out;
}

}  // namespace dancecraft::analysis
