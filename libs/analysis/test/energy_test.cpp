#include "dancecraft/analysis/energy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {
namespace {

std::vector<float> sine(double rate, double seconds, double freq, double amp) {
  std::vector<float> out(static_cast<std::size_t>(rate * seconds));
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<float>(amp * std::sin(2 * std::numbers::pi * freq * i / rate));
  return out;
}

TEST(EnergyMeter, FullScaleSineReadsOneAndSilenceZero) {
  EnergyMeter m(48000);
  EXPECT_EQ(m.intensity(), 0.f);
  EXPECT_EQ(m.loudness_lufs(), -70.f);
  m.push(sine(48000, 4, 1000, 1.0));
  EXPECT_NEAR(m.intensity(), 1.0, 0.01);
  EXPECT_NEAR(m.energy(), 1.0, 0.01);
  // EBU R128: a 1 kHz full-scale sine is about -3.0 LUFS (K-weighting adds ~+0.7 dB at 1 kHz).
  EXPECT_NEAR(m.loudness_lufs(), -3.0, 0.3);
}

TEST(EnergyMeter, FollowsTheLevelWithTheStevensExponent) {
  EnergyMeter m(22050);
  m.push(sine(22050, 3.5, 440, 0.1));  // -20 dBFS: intensity 0.01
  EXPECT_NEAR(m.intensity(), 0.01, 0.0005);
  EXPECT_NEAR(m.energy(), std::pow(0.01, 0.67), 0.003);
  const float quiet_lufs = m.loudness_lufs();
  m.push(sine(22050, 3.5, 440, 1.0));  // the old window is forgotten after 3 s
  EXPECT_NEAR(m.intensity(), 1.0, 0.03);
  EXPECT_NEAR(m.loudness_lufs() - quiet_lufs, 20.0, 0.5);
  m.push(std::vector<float>(22050 * 4, 0.f));
  EXPECT_LT(m.intensity(), 1e-6);
  EXPECT_EQ(m.loudness_lufs(), -70.f);
}

TEST(EnergyMeter, BlockSizeDoesNotMatter) {
  const auto s = sine(16000, 5, 300, 0.5);
  EnergyMeter a(16000), b(16000);
  a.push(s);
  for (std::size_t i = 0; i < s.size(); i += 37)
    b.push(std::span<const float>(s).subspan(i, std::min<std::size_t>(37, s.size() - i)));
  EXPECT_FLOAT_EQ(a.intensity(), b.intensity());
  EXPECT_NEAR(a.loudness_lufs(), b.loudness_lufs(), 1e-3);
}

TEST(IntegratedLoudness, ASineReadsAsTheShortTermMeterDoesAndGainMovesItDecibelForDecibel) {
  // As the short-term meter above: a 1 kHz sine of peak 0.1 (-20 dBFS) on one channel reads
  // about -23 LUFS, and 20 dB less gain reads 20 LU less.
  constexpr double kRate = 48000;
  std::vector<float> tone = sine(kRate, 5, 1000, 0.1);
  const float at = integrated_loudness_lufs(tone, kRate);
  EXPECT_NEAR(at, -23.0f, 0.3f);
  for (float& s : tone) s *= 0.1f;
  EXPECT_NEAR(integrated_loudness_lufs(tone, kRate), at - 20.0f, 0.1f);
  EXPECT_EQ(integrated_loudness_lufs(std::vector<float>(48000, 0.0f), kRate), -70.0f);
  EXPECT_THROW(integrated_loudness_lufs(tone, 10), Error);
  // at_loudness sets the level, and leaves silence alone.
  EXPECT_NEAR(integrated_loudness_lufs(at_loudness(tone, kRate, -40.0f), kRate), -40.0f, 0.05f);
  const std::vector<float> quiet(48000, 0.0f);
  EXPECT_EQ(at_loudness(quiet, kRate, -20.0f), quiet);
}

}  // namespace
}  // namespace dancecraft::analysis
