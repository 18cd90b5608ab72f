#include "dancecraft/audio/sanitize.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dancecraft::audio {

SampleHealth sanitize(std::span<float> samples) {
  std::size_t non_finite = 0;
  std::size_t clipped = 0;
  for (float& x : samples) {
    if (!std::isfinite(x)) {
      x = 0.0f;
      ++non_finite;
      continue;
    }
    const float a = std::fabs(x);
    clipped += a >= kClipLevel ? 1 : 0;
    x = std::clamp(x, -1.0f, 1.0f);
  }
  constexpr std::size_t kMax = std::numeric_limits<std::uint32_t>::max();
  return SampleHealth{static_cast<std::uint32_t>(std::min(non_finite, kMax)),
                      static_cast<std::uint32_t>(std::min(clipped, kMax)), samples.size()};
}

}  // namespace dancecraft::audio
