// libFuzzer target for the audio decoder (libsndfile behind decode_memory). The contract
// (core/error.hpp) is that bad input only ever throws dancecraft::Error, so that is the one
// exception caught; anything else escapes and libFuzzer reports it, as it does crashes and
// sanitizer errors. Note that libsndfile and its codecs are Debian's uninstrumented builds:
// ASan sees their heap use only through the intercepted libc calls, and coverage guidance
// comes from our side of the interface.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/audio/resample.hpp"
#include "dancecraft/audio/sanitize.hpp"
#include "dancecraft/core/error.hpp"

namespace {

// 16 Mi samples (64 MiB): far beyond what a 64 KiB input honestly decodes to, small enough
// that a decompression bomb is refused quickly instead of exhausting the fuzzer's memory.
constexpr std::size_t kFuzzMaxSamples = std::size_t{1} << 24;

std::optional<dancecraft::audio::AudioBuffer> decode(std::string_view bytes) {
  try {
    return dancecraft::audio::decode_memory(bytes, "fuzz.snd", kFuzzMaxSamples);
  } catch (const dancecraft::Error&) {
    return std::nullopt;  // rejected input: the expected outcome for most mutations
  }
}

[[noreturn]] void broken(std::string_view what) {
  // Escapes libFuzzer's callback: it stops and saves the input.
  throw dancecraft::Error(std::string("decode_memory let through: ") + std::string(what));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace dancecraft::audio;
  auto buffer = decode(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!buffer) return 0;
  // What decode_memory accepts must meet its documented limits. Checked outside the try on
  // purpose, like the other fuzzers.
  if (buffer->sample_rate < kMinSampleRate || buffer->sample_rate > kMaxSampleRate) broken("rate");
  if (buffer->channels < 1 || buffer->channels > kMaxChannels) broken("channels");
  if (buffer->samples.empty()) broken("no samples");
  if (buffer->samples.size() % static_cast<std::size_t>(buffer->channels) != 0)
    broken("partial frame");
  if (buffer->samples.size() > kFuzzMaxSamples) broken("over the cap");
  sanitize(buffer->samples);
  for (float x : buffer->samples) {
    if (!(x >= -1.0f && x <= 1.0f)) broken("sanitize left a sample outside [-1, 1]");
  }
  // The pipeline's next step, on a bounded prefix: any accepted rate must resample.
  std::vector<float> mono = to_mono(*buffer);
  if (mono.size() > 8192) mono.resize(8192);
  // Band-limited interpolation of a [-1, 1] signal can overshoot (2.04 was found here, see
  // resample_test's FullScaleInputCanOvershootButStaysFinite), so only a loose bound holds.
  const std::vector<float> out = resample(mono, buffer->sample_rate, 16000.0);
  for (float x : out) {
    if (!(x >= -8.0f && x <= 8.0f)) broken("resampled sample not finite or far out of range");
  }
  return 0;
}
