#include "dancecraft/audio/audio_buffer.hpp"

#include <gtest/gtest.h>

namespace dancecraft::audio {
namespace {

TEST(AudioBuffer, MixesChannelsToMono) {
  AudioBuffer b{48000, 2, {1.0f, 0.0f, -0.5f, 0.5f, 0.25f, 0.75f}};
  EXPECT_EQ(b.frames(), 3u);
  EXPECT_DOUBLE_EQ(b.duration_s(), 3.0 / 48000);
  EXPECT_EQ(to_mono(b), (std::vector<float>{0.5f, 0.0f, 0.5f}));
  EXPECT_TRUE(to_mono(AudioBuffer{}).empty());
}

}  // namespace
}  // namespace dancecraft::audio
