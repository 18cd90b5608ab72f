#include "dancecraft/analysis/descriptor.hpp"

#include <gtest/gtest.h>

namespace dancecraft::analysis {
namespace {

TEST(Descriptor, NamesEveryTypeAndReason) {
  EXPECT_EQ(to_string(MusicType::kFast), "fast");
  EXPECT_EQ(to_string(MusicType::kSlow), "slow");
  EXPECT_EQ(to_string(NoneReason::kSpeech), "speech");
  EXPECT_EQ(to_string(NoneReason::kBadInput), "bad-input");
}

TEST(Descriptor, GenreAndMoodTablesPointAtAudioSetMusicClasses) {
  // AudioSet's music genres are classes 211..276 of YAMNet's class map.
  for (int c : kGenreClasses) {
    EXPECT_GE(c, 211);
    EXPECT_LE(c, 276);
  }
  for (int c : kMoodClasses) {
    EXPECT_GE(c, 271);
    EXPECT_LE(c, 276);
  }
}

}  // namespace
}  // namespace dancecraft::analysis
