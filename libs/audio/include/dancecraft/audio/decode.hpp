#pragma once
// Sound files in, interleaved float out, through libsndfile: WAV, FLAC, OGG/Vorbis,
// OGG/Opus, MP3 and whatever else the installed libsndfile reads. Every failure throws
// dancecraft::Error naming the input; nothing about a file is trusted before it is read.
#include <cstddef>
#include <filesystem>
#include <string_view>

#include "dancecraft/audio/audio_buffer.hpp"

namespace dancecraft::audio {

// Rates and channel counts outside these are refused: nothing real lies outside them, and a
// corrupt header often does.
inline constexpr int kMinSampleRate = 8000;
inline constexpr int kMaxSampleRate = 192000;
inline constexpr int kMaxChannels = 64;
// Upper bound on decoded samples (all channels): 2^31 floats, 8 GiB, about 6 h of 48 kHz
// stereo. The bound is on what was actually decoded, not on what the header claims.
inline constexpr std::size_t kMaxDecodedSamples = std::size_t{1} << 31;

// Decodes a whole file. The file is streamed (not read into memory first), and the format is
// detected from its bytes alone, never from its extension, exactly as decode_memory does.
// Samples are as the decoder gives them: integer formats land in [-1, 1), but lossy and
// float formats may overshoot 1 or hold NaN; sanitize() deals with those.
AudioBuffer decode_file(const std::filesystem::path& path,
                        std::size_t max_samples = kMaxDecodedSamples);

// Decodes an encoded file held in memory (an upload, a fuzz input). `source_name` names it
// in errors.
AudioBuffer decode_memory(std::string_view bytes, std::string_view source_name,
                          std::size_t max_samples = kMaxDecodedSamples);

}  // namespace dancecraft::audio
