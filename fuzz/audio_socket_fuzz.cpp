// libFuzzer target for the audio socket: the first byte splits the input into a JSON header
// and a PCM block, as a client sends them. The header must be refused with an Error or give
// values in range; the block must be refused or mix to finite mono samples.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string_view>
#include <vector>

#include "../libs/server/src/json_input.hpp"
#include "../libs/server/src/pcm.hpp"
#include "dancecraft/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t split = std::min<std::size_t>(data[0], size - 1);
  const std::string_view text(reinterpret_cast<const char*>(data + 1), split);
  const std::span<const std::byte> pcm(reinterpret_cast<const std::byte*>(data + 1 + split),
                                       size - 1 - split);
  dancecraft::server::AudioHeader h;
  try {
    h = dancecraft::server::parse_audio_header(text);
    if (!(h.rate >= 8000 && h.rate <= 192000) || h.channels < 1 || h.channels > 32) std::abort();
  } catch (const dancecraft::Error&) {
    h.channels = 1 + data[0] % 4;
    h.format = (data[0] & 0x80) ? dancecraft::server::SampleFormat::kS16
                                : dancecraft::server::SampleFormat::kF32;
  }
  std::vector<float> mono;
  try {
    dancecraft::server::mix_to_mono(pcm, h.channels, h.format, mono);
    for (const float v : mono)
      if (!std::isfinite(v) || std::abs(v) > 4.0f) std::abort();
  } catch (const dancecraft::Error&) {
  }
  return 0;
}
