#include "dancecraft/audio/audio_buffer.hpp"

namespace dancecraft::audio {

std::vector<float> to_mono(const AudioBuffer& buffer) {
  const std::size_t n = buffer.frames();
  const auto c = static_cast<std::size_t>(buffer.channels);
  std::vector<float> out(n);
  if (c == 0) return out;
  const float scale = 1.0f / static_cast<float>(c);
  for (std::size_t i = 0; i < n; ++i) {
    float s = 0;
    for (std::size_t k = 0; k < c; ++k) s += buffer.samples[i * c + k];
    out[i] = s * scale;
  }
  return out;
}

}  // namespace dancecraft::audio
