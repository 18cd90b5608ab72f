#include "dancecraft/audio/capture.hpp"

#include <cstdint>
#include <string>
#include <utility>

#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/error.hpp"

#ifdef DANCECRAFT_HAVE_PULSE
#include <pulse/error.h>
#include <pulse/simple.h>
#endif

namespace dancecraft::audio {
namespace {

constexpr const char* kDefaultSource = "default source";

std::string source_of(const std::string& device) { return "sound device '" + device + "'"; }

}  // namespace

#ifdef DANCECRAFT_HAVE_PULSE

bool device_capture_available() { return true; }

struct DeviceCapture::Impl {
  pa_simple* stream = nullptr;
  ~Impl() {
    if (stream) pa_simple_free(stream);
  }
};

DeviceCapture::DeviceCapture(int rate, std::string device)
    : rate_(rate), device_(device.empty() ? kDefaultSource : std::move(device)) {
  const std::string source = source_of(device_);
  if (rate < kMinSampleRate || rate > kMaxSampleRate) {
    fail(source, "capture rate " + std::to_string(rate) + " Hz is outside " +
                     std::to_string(kMinSampleRate) + ".." + std::to_string(kMaxSampleRate) +
                     " Hz");
  }
  const pa_sample_spec spec{PA_SAMPLE_FLOAT32NE, static_cast<std::uint32_t>(rate), 1};
  // Fragments of 20 ms: the analyzers work on ~0.5 s windows, so this is latency enough,
  // and the server need not wake us for every few samples.
  pa_buffer_attr attr{};
  attr.maxlength = static_cast<std::uint32_t>(-1);
  attr.tlength = static_cast<std::uint32_t>(-1);
  attr.prebuf = static_cast<std::uint32_t>(-1);
  attr.minreq = static_cast<std::uint32_t>(-1);
  attr.fragsize = static_cast<std::uint32_t>(rate / 50) * sizeof(float);
  int error = 0;
  impl_ = std::make_unique<Impl>();
  impl_->stream = pa_simple_new(nullptr, "DanceCraft", PA_STREAM_RECORD,
                                device_ == kDefaultSource ? nullptr : device_.c_str(),
                                "dance analysis", &spec, nullptr, &attr, &error);
  if (!impl_->stream) {
    fail(source, std::string("cannot open for capture through PulseAudio: ") + pa_strerror(error));
  }
}

std::size_t DeviceCapture::read(std::span<float> out) {
  if (!impl_ || !impl_->stream) fail(source_of(device_), "capture stream is not open");
  if (out.empty()) return 0;
  int error = 0;
  if (pa_simple_read(impl_->stream, out.data(), out.size_bytes(), &error) < 0) {
    fail(source_of(device_), std::string("capture failed: ") + pa_strerror(error));
  }
  return out.size();
}

#else

bool device_capture_available() { return false; }

struct DeviceCapture::Impl {};

DeviceCapture::DeviceCapture(int rate, std::string device)
    : rate_(rate), device_(device.empty() ? kDefaultSource : std::move(device)) {
  fail(source_of(device_), "built without PulseAudio; device capture is unavailable");
}

std::size_t DeviceCapture::read(std::span<float>) {
  fail(source_of(device_), "built without PulseAudio");
}

#endif

DeviceCapture::~DeviceCapture() = default;
DeviceCapture::DeviceCapture(DeviceCapture&&) noexcept = default;
DeviceCapture& DeviceCapture::operator=(DeviceCapture&&) noexcept = default;

}  // namespace dancecraft::audio
