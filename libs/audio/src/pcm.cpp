#include "dancecraft/audio/pcm.hpp"

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>

#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::audio {
namespace {

// Assembling from bytes is endian-independent and compiles to a plain load on x86/ARM.
inline std::uint16_t load_u16le(const unsigned char* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t load_u32le(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

inline float sample_at(const unsigned char* p, PcmFormat format) {
  if (format == PcmFormat::kS16LE) {
    return static_cast<float>(static_cast<std::int16_t>(load_u16le(p))) * (1.0f / 32768.0f);
  }
  return std::bit_cast<float>(load_u32le(p));
}

}  // namespace

PcmFormat parse_pcm_format(std::string_view name) {
  if (name == "s16le") return PcmFormat::kS16LE;
  if (name == "f32le") return PcmFormat::kF32LE;
  fail("pcm", "unknown sample format '" + std::string(name) + "'; use s16le or f32le");
}

std::string_view pcm_format_name(PcmFormat format) {
  return format == PcmFormat::kS16LE ? "s16le" : "f32le";
}

int pcm_sample_bytes(PcmFormat format) { return format == PcmFormat::kS16LE ? 2 : 4; }

void pcm_to_mono(std::string_view bytes, PcmFormat format, int channels, std::vector<float>& out) {
  if (channels < 1 || channels > kMaxChannels) {
    fail("pcm", std::to_string(channels) + " channels; 1.." + std::to_string(kMaxChannels) +
                    " are supported");
  }
  const auto width = static_cast<std::size_t>(pcm_sample_bytes(format));
  const auto c = static_cast<std::size_t>(channels);
  const std::size_t frame_bytes = width * c;
  if (bytes.size() % frame_bytes != 0) {
    fail("pcm", std::to_string(bytes.size()) + " bytes is not a whole number of " +
                    std::to_string(frame_bytes) + "-byte frames (" +
                    std::string(pcm_format_name(format)) + ", " + std::to_string(channels) +
                    " channels)");
  }
  const std::size_t frames = bytes.size() / frame_bytes;
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::size_t start = out.size();
  out.resize(start + frames);
  float* dst = out.data() + start;
  if (c == 1) {
    for (std::size_t i = 0; i < frames; ++i) dst[i] = sample_at(p + i * width, format);
    return;
  }
  const float scale = 1.0f / static_cast<float>(c);
  for (std::size_t i = 0; i < frames; ++i) {
    const unsigned char* frame = p + i * frame_bytes;
    float sum = 0.0f;
    for (std::size_t k = 0; k < c; ++k) sum += sample_at(frame + k * width, format);
    dst[i] = sum * scale;
  }
}

}  // namespace dancecraft::audio
