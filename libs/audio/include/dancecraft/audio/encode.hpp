#pragma once
// Sound out: a buffer written as 16-bit PCM WAV through libsndfile (test fixtures, a fake
// microphone for the browser tests, excerpts for people). Throws Error naming the file.
#include <filesystem>

#include "dancecraft/audio/audio_buffer.hpp"

namespace dancecraft::audio {

// Samples beyond [-1, 1] are clipped, NaN/inf written as 0. Written atomically (temp + rename).
void write_wav(const std::filesystem::path& path, const AudioBuffer& buffer);

}  // namespace dancecraft::audio
