#include "dancecraft/analysis/bass_onsets.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "dancecraft/analysis/beatnet.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {
namespace {

// A peak this small is no signal (digital silence after the log compression).
constexpr float kMinPeak = 1e-3f;

float finite_or_zero(float v) { return std::isfinite(v) ? v : 0.f; }

}  // namespace

std::array<float, 2> low_band_flux(std::span<const float> frame) {
  if (frame.size() != static_cast<std::size_t>(BeatNetFeatures::kFeatures))
    fail("low_band_flux", "expected " + std::to_string(BeatNetFeatures::kFeatures) +
                              " features per frame, got " + std::to_string(frame.size()));
  const auto diff = frame.subspan(static_cast<std::size_t>(BeatNetFeatures::kBands));
  std::array<float, 2> out{};
  for (int b = kKickBands[0]; b < kKickBands[1]; ++b)
    out[0] += finite_or_zero(diff[static_cast<std::size_t>(b)]);
  for (int b = kBassBands[0]; b < kBassBands[1]; ++b)
    out[1] += finite_or_zero(diff[static_cast<std::size_t>(b)]);
  return out;
}

BassOnsets::BassOnsets(BassOnsetOptions options) : options_(options) {
  const auto non_negative = [](float v) { return std::isfinite(v) && v >= 0.f; };
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!non_negative(options_.kick_weight) || !non_negative(options_.bass_weight) ||
      !non_negative(options_.gate) || !positive(options_.decay_s) || !positive(options_.fps))
    fail("BassOnsets",
         "kick_weight, bass_weight and gate must be finite and >= 0, decay_s and fps finite and > "
         "0");
  decay_ = static_cast<float>(std::exp(-1.0 / (options_.decay_s * options_.fps)));
}

float BassOnsets::boost(std::array<float, 2> flux, float beat) {
  beat = finite_or_zero(beat);
  beat_peak_ = std::max(beat, beat_peak_ * decay_);
  const float weight[2] = {options_.kick_weight, options_.bass_weight};
  float add = 0;
  for (std::size_t g = 0; g < 2; ++g) {
    const float v = std::max(0.f, finite_or_zero(flux[g]));
    peak_[g] = std::max(v, peak_[g] * decay_);
    if (peak_[g] > kMinPeak) add += weight[g] * v / peak_[g];
  }
  if (beat_peak_ < options_.gate) return std::min(1.f, beat);
  return std::min(1.f, beat + add);
}

void BassOnsets::reset() {
  peak_ = {};
  beat_peak_ = 0;
}

}  // namespace dancecraft::analysis
