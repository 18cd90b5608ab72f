#include "dancecraft/inbetween_train/split.hpp"

#include <gtest/gtest.h>

#include <map>

#include "dancecraft/motion/library_build.hpp"

namespace dancecraft::inbetween {
namespace {

motion::ClipInfo clip(std::string name, std::string source, motion::ClipKind kind,
                      std::string partner = "") {
  motion::ClipInfo info;
  info.name = std::move(name);
  info.source = std::move(source);
  info.kind = kind;
  info.partner = std::move(partner);
  return info;
}

TEST(BandaiSplit, TestsEveryFourthKeptTake) {
  EXPECT_EQ(bandai_take("bandai-2/walk_active_004"), 4);
  EXPECT_EQ(bandai_take("bandai-2/walk_active_x04"), -1);
  EXPECT_EQ(bandai_take("nothing"), -1);
  const auto T = motion::ClipKind::kTransitionCorpus;
  // Kept takes are 1, 4, 7, ...: k = (id - 1) / 3, test iff k % 4 == 3.
  EXPECT_EQ(bandai_split(clip("bandai-2/run_normal_001", "bandai-2", T)), Split::kTrain);
  EXPECT_EQ(bandai_split(clip("bandai-2/run_normal_007", "bandai-2", T)), Split::kTrain);
  EXPECT_EQ(bandai_split(clip("bandai-2/run_normal_010", "bandai-2", T)), Split::kTest);
  EXPECT_EQ(bandai_split(clip("bandai-2/run_normal_022", "bandai-2", T)), Split::kTest);
  EXPECT_EQ(bandai_split(clip("bandai-1/run_normal_010", "bandai-1", T)), Split::kUnused);
  EXPECT_FALSE(trainable(clip("bandai-2/run_normal_010", "bandai-2", T)));
  EXPECT_TRUE(trainable(clip("bandai-2/run_normal_001", "bandai-2", T)));
  EXPECT_TRUE(trainable(clip("bandai-1/run_normal_010", "bandai-1", T)));
  EXPECT_FALSE(trainable(clip("mesh2motion/idle", "mesh2motion", motion::ClipKind::kIdle)));
}

TEST(BandaiSplit, EveryContentAndStyleIsInBothSidesOfTheSharedData) {
  std::map<std::string, std::pair<int, int>> per_pair;  // content_style -> (train, test)
  int test = 0, all = 0;
  for (motion::SourceFile& f : motion::list_sources(DANCECRAFT_TEST_DATA)) {
    if (f.source != "bandai-2") continue;
    f.info.source = f.source;
    const std::string pair = f.info.content + "_" + f.info.style;
    const Split s = bandai_split(f.info);
    ASSERT_NE(s, Split::kUnused) << f.info.name;
    (s == Split::kTest ? per_pair[pair].second : per_pair[pair].first) += 1;
    test += s == Split::kTest;
    all += 1;
  }
  EXPECT_EQ(all, 991);
  EXPECT_EQ(per_pair.size(), 70u);  // 10 contents x 7 styles
  for (const auto& [pair, counts] : per_pair) {
    EXPECT_GT(counts.first, 0) << pair;
    EXPECT_GT(counts.second, 0) << pair;
  }
  EXPECT_NEAR(static_cast<double>(test) / all, 0.25, 0.04);
}

TEST(DanceSplit, KeepsBothDancersOfACoupleOnOneSide) {
  const auto D = motion::ClipKind::kDance;
  int test = 0;
  for (int take = 1; take <= 40; ++take) {
    const std::string lead = "cmu-salsa/60_" + std::to_string(take);
    const std::string follow = "cmu-salsa/61_" + std::to_string(take);
    const Split a = dance_split(clip(lead, "cmu-salsa", D, follow));
    const Split b = dance_split(clip(follow, "cmu-salsa", D, lead));
    EXPECT_EQ(a, b) << take;
    test += a == Split::kTest;
  }
  EXPECT_GT(test, 2);
  EXPECT_LT(test, 20);
  EXPECT_EQ(dance_split(
                clip("bandai-2/walk_normal_001", "bandai-2", motion::ClipKind::kTransitionCorpus)),
            Split::kUnused);
}

}  // namespace
}  // namespace dancecraft::inbetween
