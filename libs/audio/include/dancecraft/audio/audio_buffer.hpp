#pragma once
// Decoded sound: interleaved float samples in [-1, 1] at one rate, any channel count.
#include <cstddef>
#include <vector>

namespace dancecraft::audio {

struct AudioBuffer {
  int sample_rate = 0;
  int channels = 0;
  std::vector<float> samples;  // interleaved, frames * channels

  std::size_t frames() const {
    return channels > 0 ? samples.size() / static_cast<std::size_t>(channels) : 0;
  }
  double duration_s() const {
    return sample_rate > 0 ? static_cast<double>(frames()) / sample_rate : 0.0;
  }
};

// Mean of the channels, frame by frame.
std::vector<float> to_mono(const AudioBuffer& buffer);

}  // namespace dancecraft::audio
