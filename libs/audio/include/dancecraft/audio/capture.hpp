#pragma once
// Live sound from the machine's input device, through PulseAudio's simple API (PipeWire's
// pulse server works too). Optional at build time: without libpulse the type still exists
// and its constructor throws, so callers need no #ifdefs.
#include <cstddef>
#include <memory>
#include <span>
#include <string>

namespace dancecraft::audio {

// Whether this build has a capture backend compiled in. It says nothing about whether a
// sound server is running: only constructing a DeviceCapture finds that out.
bool device_capture_available();

// Mono float capture at `rate` Hz; the server converts from the device's own rate and
// channel count. Throws Error naming the device when it cannot be opened (no server, no
// such source, built without PulseAudio).
class DeviceCapture {
 public:
  // `device` is a PulseAudio source name ("alsa_input.usb-...", "default.monitor"); empty
  // means the server's default source.
  explicit DeviceCapture(int rate, std::string device = "");
  ~DeviceCapture();
  DeviceCapture(DeviceCapture&&) noexcept;
  DeviceCapture& operator=(DeviceCapture&&) noexcept;
  DeviceCapture(const DeviceCapture&) = delete;
  DeviceCapture& operator=(const DeviceCapture&) = delete;

  // Blocks until `out` is full; returns out.size(). Throws Error if the stream breaks.
  std::size_t read(std::span<float> out);

  int rate() const { return rate_; }
  // The device's name as given, or "default source".
  const std::string& device() const { return device_; }

 private:
  struct Impl;
  int rate_;
  std::string device_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dancecraft::audio
