#include "dancecraft/audio/pcm.hpp"

#include <gtest/gtest.h>

#include "dancecraft/testing/error_of.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "dancecraft/core/error.hpp"

namespace dancecraft::audio {
namespace {

std::string s16(std::initializer_list<std::int16_t> v) {
  std::string b;
  for (std::int16_t x : v) {
    const auto u = static_cast<std::uint16_t>(x);
    b += static_cast<char>(u & 0xff);
    b += static_cast<char>(u >> 8);
  }
  return b;
}

std::string f32(std::initializer_list<float> v) {
  std::string b;
  for (float x : v) {
    std::uint32_t u = 0;
    std::memcpy(&u, &x, 4);
    for (int i = 0; i < 4; ++i) b += static_cast<char>((u >> (8 * i)) & 0xff);
  }
  return b;
}

using dancecraft::testing_support::error_of;

TEST(Pcm, ParsesFormatNames) {
  EXPECT_EQ(parse_pcm_format("s16le"), PcmFormat::kS16LE);
  EXPECT_EQ(parse_pcm_format("f32le"), PcmFormat::kF32LE);
  EXPECT_EQ(pcm_format_name(PcmFormat::kF32LE), "f32le");
  EXPECT_EQ(pcm_sample_bytes(PcmFormat::kS16LE), 2);
  const std::string e = error_of([] { parse_pcm_format("S16BE"); });
  EXPECT_EQ(e, "pcm: unknown sample format 'S16BE'; use s16le or f32le");
}

TEST(Pcm, S16StereoMixesToMonoAndAppends) {
  std::vector<float> out{7.0f};
  pcm_to_mono(s16({16384, -16384, 32767, 32767, -32768, -32768, 8192, 0}), PcmFormat::kS16LE, 2,
              out);
  EXPECT_EQ(out, (std::vector<float>{7.0f, 0.0f, 32767.0f / 32768, -1.0f, 0.125f}));
  // Mono is taken as is.
  out.clear();
  pcm_to_mono(s16({1, -1}), PcmFormat::kS16LE, 1, out);
  EXPECT_EQ(out, (std::vector<float>{1.0f / 32768, -1.0f / 32768}));
}

TEST(Pcm, F32KeepsValuesIncludingNaN) {
  std::vector<float> out;
  pcm_to_mono(f32({0.25f, -0.75f, 1.5f, NAN}), PcmFormat::kF32LE, 1, out);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0], 0.25f);
  EXPECT_EQ(out[2], 1.5f);
  EXPECT_TRUE(std::isnan(out[3]));
  out.clear();
  pcm_to_mono(f32({0.25f, 0.5f, -0.75f, 1.0f, 0.5f, 0.0f}), PcmFormat::kF32LE, 3, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_FLOAT_EQ(out[0], 0.0f);
  EXPECT_FLOAT_EQ(out[1], 0.5f);
  out.clear();
  pcm_to_mono("", PcmFormat::kF32LE, 2, out);
  EXPECT_TRUE(out.empty());
}

TEST(Pcm, RefusesPartialFramesAndBadChannelCounts) {
  std::vector<float> out{1.0f};
  std::string e = error_of([&] { pcm_to_mono(s16({1, 2, 3}), PcmFormat::kS16LE, 2, out); });
  EXPECT_EQ(e, "pcm: 6 bytes is not a whole number of 4-byte frames (s16le, 2 channels)");
  e = error_of([&] { pcm_to_mono("abc", PcmFormat::kF32LE, 1, out); });
  EXPECT_NE(e.find("3 bytes is not a whole number of 4-byte frames"), std::string::npos) << e;
  e = error_of([&] { pcm_to_mono(s16({1, 2}), PcmFormat::kS16LE, 0, out); });
  EXPECT_EQ(e, "pcm: 0 channels; 1..64 are supported");
  e = error_of([&] { pcm_to_mono(s16({1, 2}), PcmFormat::kS16LE, 65, out); });
  EXPECT_EQ(e, "pcm: 65 channels; 1..64 are supported");
  EXPECT_EQ(out, std::vector<float>{1.0f});  // untouched on error
}

}  // namespace
}  // namespace dancecraft::audio
