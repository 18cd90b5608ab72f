#include "dancecraft/audio/resample.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "dancecraft/core/error.hpp"

namespace dancecraft::audio {
namespace {

std::vector<float> sine(double rate, std::size_t n, double hz, double amp) {
  std::vector<float> s(n);
  for (std::size_t i = 0; i < n; ++i) {
    s[i] = static_cast<float>(amp *
                              std::sin(2 * std::numbers::pi * hz * static_cast<double>(i) / rate));
  }
  return s;
}

// Largest deviation from the ideal sine at the output rate, away from the edges where the
// filter sees the signal start and stop.
double max_error_vs_ideal(const std::vector<float>& out, double rate, double hz, double amp) {
  const auto margin = static_cast<std::size_t>(rate * 0.05);
  double worst = 0;
  for (std::size_t i = margin; i + margin < out.size(); ++i) {
    const double ideal = amp * std::sin(2 * std::numbers::pi * hz * static_cast<double>(i) / rate);
    worst = std::max(worst, std::fabs(out[i] - ideal));
  }
  return worst;
}

double rms_middle(const std::vector<float>& x, std::size_t margin) {
  double s = 0;
  std::size_t n = 0;
  for (std::size_t i = margin; i + margin < x.size(); ++i, ++n)
    s += static_cast<double>(x[i]) * x[i];
  return n ? std::sqrt(s / static_cast<double>(n)) : 0.0;
}

TEST(Resample, EqualRatesPassThrough) {
  const std::vector<float> x{0.1f, -0.2f, 0.3f, 2.0f};
  EXPECT_EQ(resample(x, 16000, 16000), x);
  StreamResampler r(22050, 22050);
  std::vector<float> out{9.0f};
  r.push(x, out);
  r.flush(out);
  EXPECT_EQ(out, (std::vector<float>{9.0f, 0.1f, -0.2f, 0.3f, 2.0f}));
  EXPECT_EQ(r.delay_samples(), 0.0);
}

TEST(Resample, SineKeepsFrequencyAmplitudeAndAlignmentAtTheAnalyzerRates) {
  const auto in = sine(44100, 44100, 1000, 0.5);
  for (const double rate : {16000.0, 22050.0}) {
    const auto out = resample(in, 44100, rate);
    EXPECT_EQ(out.size(), static_cast<std::size_t>(rate)) << rate;
    // Sample by sample against sin(2 pi 1000 t) at the new rate: the same frequency, the
    // same amplitude and no delay (soxr compensates its filter's latency).
    const double err = max_error_vs_ideal(out, rate, 1000, 0.5);
    EXPECT_LT(err, 1e-3) << rate;
    EXPECT_NEAR(rms_middle(out, 800), 0.5 / std::numbers::sqrt2, 1e-3) << rate;
  }
}

TEST(Resample, ContentAboveTheNewNyquistIsSuppressed) {
  struct Case {
    double rate;
    double hz;  // above rate / 2, below 22050
  };
  for (const Case c : {Case{16000, 10000}, Case{16000, 8500}, Case{22050, 12000}}) {
    const auto in = sine(44100, 44100, c.hz, 0.5);
    const auto out = resample(in, 44100, c.rate);
    // Left unfiltered it would alias back at full level (RMS 0.35); 1e-5 is -91 dB (soxr HQ
    // measures about -140 dB here).
    const double level = rms_middle(out, 800);
    EXPECT_LT(level, 1e-5) << c.hz << " Hz to " << c.rate;
  }
  // Just inside the passband it survives.
  const auto kept = resample(sine(44100, 44100, 7000, 0.5), 44100, 16000);
  EXPECT_NEAR(rms_middle(kept, 800), 0.5 / std::numbers::sqrt2, 0.01);
}

TEST(Resample, StreamingInRandomBlocksEqualsOneShot) {
  std::mt19937 rng(1234);
  std::normal_distribution<float> noise(0.0f, 0.2f);
  std::vector<float> in(3 * 44100);
  for (float& v : in) v = noise(rng);
  for (const auto& [from, to] : {std::pair{44100.0, 16000.0}, std::pair{44100.0, 22050.0},
                                 std::pair{16000.0, 44100.0}, std::pair{48000.0, 22050.0}}) {
    const auto whole = resample(in, from, to);
    StreamResampler r(from, to);
    std::vector<float> streamed;
    std::uniform_int_distribution<std::size_t> size(0, 5000);
    for (std::size_t at = 0; at < in.size();) {
      std::size_t n = std::min(size(rng), in.size() - at);
      if (rng() % 8 == 0) n = std::min<std::size_t>(1, n);  // single samples too
      r.push(std::span<const float>(in).subspan(at, n), streamed);
      at += n;
    }
    r.flush(streamed);
    ASSERT_EQ(streamed.size(), whole.size()) << from << " -> " << to;
    double worst = 0;
    for (std::size_t i = 0; i < whole.size(); ++i)
      worst = std::max(worst, double(std::fabs(streamed[i] - whole[i])));
    EXPECT_LT(worst, 1e-5) << from << " -> " << to;
    EXPECT_NEAR(static_cast<double>(whole.size()), in.size() * to / from, 1.0);
  }
}

TEST(Resample, DelayAccountsForHeldBackOutputAndFlushStartsOver) {
  const auto in = sine(44100, 4410, 1000, 0.5);
  StreamResampler r(44100, 16000);
  std::vector<float> out;
  r.push(in, out);
  const double expected = in.size() * 16000.0 / 44100.0;
  // What came out plus what is held back is what the input determines.
  EXPECT_GT(r.delay_samples(), 1.0);
  EXPECT_NEAR(static_cast<double>(out.size()) + r.delay_samples(), expected, 1.0);
  r.flush(out);
  EXPECT_NEAR(static_cast<double>(out.size()), expected, 1.0);
  // After a flush the same input gives the same output again.
  std::vector<float> again;
  r.push(in, again);
  r.flush(again);
  EXPECT_EQ(again, out);
}

// Found by audio_decode_fuzz: a sanitized 8 kHz u-law file, all samples in [-1, 1], came
// out of 8 kHz -> 16 kHz with a peak of 2.04. That is band-limited interpolation, not a bug:
// a +-1 input whose signs follow the filter's reaches the sum of |h|. Callers that need
// [-1, 1] after resampling must sanitize again. Built here on purpose: the worst case for
// output sample 8001 (halfway between inputs 4000 and 4001).
TEST(Resample, FullScaleInputCanOvershootButStaysFinite) {
  std::vector<float> impulse(8000, 0.0f);
  impulse[4000] = 1.0f;
  const auto h = resample(impulse, 8000, 16000);  // h[t] = kernel(t - 8000)
  ASSERT_EQ(h.size(), 16000u);
  std::vector<float> x(8000, 0.0f);
  for (std::size_t k = 1; k < x.size(); ++k) x[k] = h[16001 - 2 * k] >= 0 ? 1.0f : -1.0f;
  const auto y = resample(x, 8000, 16000);
  double peak = 0;
  bool finite = true;
  for (float v : y) {
    finite = finite && std::isfinite(v);
    peak = std::max(peak, double(std::fabs(v)));
  }
  EXPECT_TRUE(finite);
  EXPECT_GT(y[8001], 1.5f);
  EXPECT_LT(peak, 4.0);
}

TEST(Resample, RefusesBadRates) {
  for (const double bad : {0.0, -16000.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    try {
      StreamResampler r(44100, bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("output rate"), std::string::npos) << e.what();
    }
  }
  const std::vector<float> x(10, 0.0f);
  bool threw = false;
  try {
    resample(x, -1, 16000);
  } catch (const Error& e) {
    threw = std::string(e.what()).find("input rate") != std::string::npos;
  }
  EXPECT_TRUE(threw);
  EXPECT_TRUE(resample({}, 44100, 16000).empty());
}

}  // namespace
}  // namespace dancecraft::audio
