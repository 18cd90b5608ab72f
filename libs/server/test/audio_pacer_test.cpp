// Audio pacing: real time and a little over pass, a burst passes, a flood is cut to the
// budget and the excess counted.
#include "audio_pacer.hpp"

#include <gtest/gtest.h>

namespace dancecraft::server {
namespace {

using Clock = AudioPacer::Clock;

// Feeds `seconds` of audio at `speed` x real time in 20 ms blocks; returns the share admitted.
double admitted_share(double speed, double seconds, double limit = 1.5) {
  AudioPacer p(48000, limit);
  const auto t0 = Clock::now();
  const std::size_t block = 960;
  std::size_t in = 0, out = 0;
  const int blocks = static_cast<int>(seconds / 0.02 * speed);
  for (int i = 0; i < blocks; ++i) {
    const auto now = t0 + std::chrono::microseconds(static_cast<long long>(i * 20000 / speed));
    out += p.admit(block, now);
    in += block;
  }
  EXPECT_EQ(p.dropped(), in - out);
  return static_cast<double>(out) / static_cast<double>(in);
}

TEST(AudioPacer, RealTimeAndALittleOverPassWhole) {
  EXPECT_DOUBLE_EQ(admitted_share(1.0, 30), 1.0);
  EXPECT_DOUBLE_EQ(admitted_share(1.4, 30), 1.0);
}

TEST(AudioPacer, AFloodIsCutToTheBudget) {
  // 20x real time for 10 s: 1.5 s per second plus the 1 s burst get through.
  const double share = admitted_share(20.0, 10);
  EXPECT_NEAR(share, (1.5 * 10 + 1.0) / (20.0 * 10), 0.005);
  EXPECT_LT(share, 0.09);
}

TEST(AudioPacer, ABurstAfterAStallPasses) {
  AudioPacer p(48000);
  const auto t0 = Clock::now();
  EXPECT_EQ(p.admit(960, t0), 960u);
  // The browser stalled for 0.5 s and sends what it had at once.
  EXPECT_EQ(p.admit(24000, t0 + std::chrono::milliseconds(500)), 24000u);
  EXPECT_EQ(p.dropped(), 0u);
}

}  // namespace
}  // namespace dancecraft::server
