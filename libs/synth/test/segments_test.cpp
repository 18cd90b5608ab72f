#include "dancecraft/synth/segments.hpp"

#include <gtest/gtest.h>

#include <map>

#include "synth_test_clips.hpp"

namespace dancecraft::synth {
namespace {

using motion::ClipKind;

motion::Library small_library() {
  motion::Library lib;
  lib.clips.push_back(test::clip("d/fast", ClipKind::kDance, "salsa", test::flapping(1.0f, 20.0f)));
  lib.clips.push_back(test::clip("i/stand", ClipKind::kIdle, "idle", test::flapping(0.0f, 10.0f)));
  lib.clips.push_back(test::clip("t/walk", ClipKind::kTransitionCorpus, "normal",
                                 test::flapping(1.0f, 10.0f, 0.3f, 1.2f)));
  lib.clips.push_back(test::clip("t/still", ClipKind::kTransitionCorpus, "normal",
                                 test::flapping(4.0f, 10.0f, 0.05f)));
  lib.clips.push_back(test::clip("d/short", ClipKind::kDance, "waltz", test::flapping(1.0f, 3.0f)));
  return lib;
}

TEST(CutSegments, CutsDanceEveryHopWithItsPulseAndStyle) {
  const motion::Library lib = small_library();
  const std::vector<Segment> segments = cut_segments(lib);
  int fast = 0;
  for (const Segment& s : segments) {
    if (s.clip != 0) continue;
    ++fast;
    EXPECT_EQ(s.frames(), 180);
    EXPECT_TRUE(s.begin % 60 == 0 || s.end == 600) << s.begin;
    EXPECT_TRUE(s.dance);
    EXPECT_FALSE(s.idle);
    EXPECT_EQ(s.style, "salsa");
    EXPECT_NEAR(s.pulse_bpm, 120.0f, 2.0f);  // a pause at each end of a 1 s flap
    EXPECT_GE(s.beats.size(), 10u);
    for (int b : s.beats) {
      EXPECT_GE(b, 0);
      EXPECT_LT(b, s.frames());
    }
  }
  EXPECT_EQ(fast, (600 - 180) / 60 + 1);  // 420 is a multiple of 60: the last one ends at 600
}

TEST(CutSegments, OnlyTheLastSegmentOfEachKindInAClipPlaysToItsEnd) {
  const motion::Library lib = small_library();
  const std::vector<Segment> segments = cut_segments(lib);
  std::map<std::pair<int, bool>, int> last_begin, flagged;
  for (const Segment& s : segments) {
    auto& b = last_begin.try_emplace({s.clip, s.idle}, -1).first->second;
    b = std::max(b, s.begin);
  }
  for (const Segment& s : segments) {
    if (s.plays_to_end) {
      ++flagged[{s.clip, s.idle}];
      EXPECT_EQ(s.begin, (last_begin[{s.clip, s.idle}])) << s.clip;
    }
  }
  for (const auto& [key, begin] : last_begin)
    EXPECT_EQ(flagged[key], 1) << key.first << " " << key.second;
  // The 20 s dance's last segment ends at the clip's end; the ones before it do not play on.
  for (const Segment& s : segments)
    if (s.clip == 0) {
      EXPECT_EQ(s.plays_to_end, s.end == 600) << s.begin;
    }
}

TEST(CutSegments, KeepsIdleStretchesAndDropsOtherMotion) {
  const motion::Library lib = small_library();
  const std::vector<Segment> segments = cut_segments(lib);
  int idle_clip = 0, walk = 0, still = 0, short_dance = 0;
  for (const Segment& s : segments) {
    if (s.clip == 1) {
      ++idle_clip;
      EXPECT_TRUE(s.idle);
      EXPECT_FALSE(s.dance);
    }
    walk += s.clip == 2;
    if (s.clip == 3) {
      ++still;
      EXPECT_TRUE(s.idle) << s.energy;  // transition material that barely moves is idle
    }
    if (s.clip == 4) {
      ++short_dance;
      EXPECT_EQ(s.frames(), 90);  // shorter than a segment: the whole clip
    }
  }
  EXPECT_GT(idle_clip, 0);
  EXPECT_EQ(walk, 0);  // walking is neither dance nor idle
  EXPECT_GT(still, 0);
  EXPECT_EQ(short_dance, 1);
}

}  // namespace
}  // namespace dancecraft::synth
