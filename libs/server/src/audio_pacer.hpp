#pragma once
// Audio may arrive a little faster than it plays (a browser's blocks come in bursts after a
// stall), but not for long: a source that pushes faster than `speed` times real time beyond a
// burst of `burst_s` seconds has the excess dropped and counted, never queued, so a flood can
// neither grow memory nor drag the dance ahead of the music. A token bucket in samples, on
// the caller's clock (the audio socket's thread). Private to the server.
#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>

namespace dancecraft::server {

class AudioPacer {
 public:
  using Clock = std::chrono::steady_clock;
  AudioPacer(double rate, double speed = 1.5, double burst_s = 1.0) { reset(rate, speed, burst_s); }
  void reset(double rate, double speed = 1.5, double burst_s = 1.0) {
    rate_ = rate;
    speed_ = speed;
    burst_ = std::max(1.0, rate * burst_s);
    tokens_ = burst_;
    last_ = {};
  }
  // How many of `frames` frames arriving at `now` may go on; the rest are dropped.
  std::size_t admit(std::size_t frames, Clock::time_point now) {
    if (last_ != Clock::time_point{}) {
      const double dt = std::chrono::duration<double>(now - last_).count();
      tokens_ = std::min(burst_, tokens_ + std::max(0.0, dt) * rate_ * speed_);
    }
    last_ = now;
    const auto allowed = static_cast<std::size_t>(
        std::min<double>(static_cast<double>(frames), std::max(0.0, tokens_)));
    tokens_ -= static_cast<double>(allowed);
    dropped_ += frames - allowed;
    return allowed;
  }
  std::uint64_t dropped() const { return dropped_; }

 private:
  double rate_ = 0, speed_ = 1.5, burst_ = 1, tokens_ = 0;
  Clock::time_point last_{};
  std::uint64_t dropped_ = 0;
};

}  // namespace dancecraft::server
