#pragma once
// Makes decoded or received samples safe for the analyzers: NaN and infinities (float WAVs,
// broken encoders, a peer's f32 stream) become silence, and everything is clamped to [-1, 1]
// (lossy decoders overshoot). The counts let callers report a damaged or clipped input.
#include <cstddef>
#include <cstdint>
#include <span>

namespace dancecraft::audio {

struct SampleHealth {
  std::uint32_t non_finite = 0;  // NaN or +-inf, replaced by 0
  std::uint32_t clipped = 0;     // finite samples with |x| >= kClipLevel (then clamped)
  std::size_t samples = 0;       // samples looked at

  double clipped_fraction() const {
    return samples > 0 ? static_cast<double>(clipped) / static_cast<double>(samples) : 0.0;
  }
};

// Full scale less 0.1 %: a sample this loud was at, or pushed against, the ceiling.
inline constexpr float kClipLevel = 0.999f;

// In place, no allocation. The counts saturate at 2^32 - 1.
SampleHealth sanitize(std::span<float> samples);

}  // namespace dancecraft::audio
