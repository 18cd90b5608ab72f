#include "dancecraft/audio/encode.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "dancecraft/audio/decode.hpp"
#include "dancecraft/testing/error_of.hpp"

namespace dancecraft::audio {
namespace {

namespace fs = std::filesystem;

TEST(WriteWav, RoundTripsThroughTheDecoderAndCleansBadSamples) {
  AudioBuffer b;
  b.sample_rate = 22050;
  b.channels = 2;
  for (int i = 0; i < 2205; ++i) {
    b.samples.push_back(0.5f * std::sin(0.05f * static_cast<float>(i)));
    b.samples.push_back(i == 10 ? NAN : (i == 11 ? 3.0f : -0.25f));
  }
  const fs::path p = fs::temp_directory_path() / "dancecraft_encode_test.wav";
  write_wav(p, b);
  const AudioBuffer back = decode_file(p);
  EXPECT_EQ(back.sample_rate, 22050);
  EXPECT_EQ(back.channels, 2);
  ASSERT_EQ(back.samples.size(), b.samples.size());
  EXPECT_NEAR(back.samples[200], b.samples[200], 1.0 / 16384);
  EXPECT_EQ(back.samples[21], 0.0f);           // NaN written as silence
  EXPECT_NEAR(back.samples[23], 1.0f, 1e-3f);  // 3.0 clipped
  fs::remove(p);
  EXPECT_NE(testing_support::error_of([&] {
              write_wav("/nonexistent/dir/x.wav", b);
            }).find("/nonexistent/dir/x.wav"),
            std::string::npos);
  EXPECT_NE(testing_support::error_of([&] { write_wav(p, AudioBuffer{}); }), "");
}

}  // namespace
}  // namespace dancecraft::audio
