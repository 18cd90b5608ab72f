#pragma once
// PCM blocks from the audio socket, mixed down to the mono the analyzer hears. Private to the
// server (and its fuzzer).
#include <cstddef>
#include <span>
#include <vector>

#include "json_input.hpp"

namespace dancecraft::server {

// `bytes` of interleaved PCM (`channels`, `format`, little endian) as mono floats into
// `mono`; float samples are clamped to [-4, 4] and non-finite ones count as 0. Throws Error
// when the bytes are not whole frames.
void mix_to_mono(std::span<const std::byte> bytes, int channels, SampleFormat format,
                 std::vector<float>& mono);

}  // namespace dancecraft::server
