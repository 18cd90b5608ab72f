#include "pcm.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "dancecraft/core/error.hpp"

namespace dancecraft::server {

void mix_to_mono(std::span<const std::byte> bytes, int channels, SampleFormat format,
                 std::vector<float>& mono) {
  const std::size_t sample_bytes = format == SampleFormat::kS16 ? 2 : 4;
  const std::size_t frame_bytes = sample_bytes * static_cast<std::size_t>(channels);
  if (channels < 1 || bytes.size() % frame_bytes != 0)
    fail("audio", "a block of " + std::to_string(bytes.size()) + " bytes is not whole " +
                      std::to_string(channels) + "-channel frames");
  const std::size_t frames = bytes.size() / frame_bytes;
  mono.assign(frames, 0.0f);
  for (std::size_t i = 0; i < frames; ++i) {
    float sum = 0;
    for (int c = 0; c < channels; ++c) {
      const std::byte* p =
          bytes.data() + i * frame_bytes + static_cast<std::size_t>(c) * sample_bytes;
      if (format == SampleFormat::kS16) {
        std::int16_t v;
        std::memcpy(&v, p, 2);
        sum += static_cast<float>(v) / 32768.0f;
      } else {
        float v;
        std::memcpy(&v, p, 4);
        sum += std::isfinite(v) ? std::clamp(v, -4.0f, 4.0f) : 0.0f;
      }
    }
    mono[i] = sum / static_cast<float>(channels);
  }
}

}  // namespace dancecraft::server
