#pragma once
// Raw PCM as a client streams it (the WebSocket audio input): little-endian frames of
// interleaved samples, no header. Converted to mono float for the analyzers.
#include <string_view>
#include <vector>

namespace dancecraft::audio {

enum class PcmFormat {
  kS16LE,  // signed 16-bit, scaled by 1/32768 into [-1, 1)
  kF32LE,  // 32-bit IEEE float, kept as sent (NaN included: sanitize() handles it)
};

// "s16le" or "f32le" (lower case, as in the client protocol). Throws Error otherwise.
PcmFormat parse_pcm_format(std::string_view name);
// The protocol name of a format.
std::string_view pcm_format_name(PcmFormat format);
// Bytes of one sample.
int pcm_sample_bytes(PcmFormat format);

// Appends one mono sample per frame (the mean of its channels) to `out`. Throws Error,
// leaving `out` unchanged, unless channels is in 1..64 and `bytes` holds whole frames.
void pcm_to_mono(std::string_view bytes, PcmFormat format, int channels, std::vector<float>& out);

}  // namespace dancecraft::audio
