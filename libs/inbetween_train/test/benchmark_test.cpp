#include "dancecraft/inbetween_train/benchmark.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "dancecraft/inbetween/baselines.hpp"
#include "dancecraft/inbetween/window.hpp"
#include "dancecraft/inbetween_train/split.hpp"
#include "test_clips.hpp"

namespace dancecraft::inbetween {
namespace {

// Reads the gap instead of filling it; the NaN the benchmark puts there must show.
class Peeking final : public Inbetweener {
 public:
  std::string name() const override { return "peeking"; }
  void fill(motion::Motion&, int, int) const override {}
};

// Real Bandai-2 walks: takes 001..010 give both sides of the split.
const motion::Library& walks() {
  static const motion::Library library = test::bandai_sample(DANCECRAFT_TEST_DATA, 8);
  return library;
}

TEST(Benchmark, CutsLafanWindowsFromEachSideOfTheSplit) {
  const BenchmarkData data = prepare_benchmark(walks(), lafan_setting(), bandai_split);
  EXPECT_GT(data.train_clips, 0u);
  EXPECT_GT(data.test_clips, 0u);
  EXPECT_GT(data.stats_windows, data.test_windows.size());
  ASSERT_FALSE(data.test_windows.empty());
  for (const motion::Motion& w : data.test_windows) {
    ASSERT_EQ(w.num_frames, 65);
    EXPECT_NEAR(facing_direction(w.rotation(9, 0)).x(), 1.0f, 1e-4f);
  }
  // Statistics are of metre-scale canonical positions: the hips stand about 1 m high.
  EXPECT_GT(data.stats.mean[1], 0.7);
  EXPECT_LT(data.stats.mean[1], 1.2);
}

TEST(Benchmark, InterpolationBeatsZeroVelocityAndErrorsGrowWithTheGap) {
  const BenchmarkData data = prepare_benchmark(walks(), lafan_setting(), bandai_split);
  const ZeroVelocity zero;
  const Interpolation interp;
  const Inbetweener* methods[] = {&zero, &interp};
  const std::vector<BenchmarkRow> rows = run_benchmark(data, methods, 2);
  ASSERT_EQ(rows.size(), 8u);
  auto row = [&](const std::string& method, int gap) {
    for (const BenchmarkRow& r : rows)
      if (r.method == method && r.gap == gap) return r.metrics;
    ADD_FAILURE() << method << " " << gap;
    return Metrics{};
  };
  for (int gap : {5, 15, 30, 45}) {
    EXPECT_EQ(row("interpolation", gap).windows, data.test_windows.size());
    EXPECT_EQ(row("interpolation", gap).frames, data.test_windows.size() * gap);
    // A walk moves: holding still loses to interpolating, in positions most of all.
    EXPECT_LT(row("interpolation", gap).l2p, row("zero-velocity", gap).l2p) << gap;
    EXPECT_LT(row("interpolation", gap).l2q, row("zero-velocity", gap).l2q) << gap;
  }
  EXPECT_LT(row("interpolation", 5).l2p, row("interpolation", 45).l2p);
  EXPECT_LT(row("zero-velocity", 5).l2q, row("zero-velocity", 45).l2q);
  EXPECT_GT(row("interpolation", 30).npss, 0.0);
}

TEST(Benchmark, AMethodThatLeavesTheGapScoresNaN) {
  const BenchmarkData data = prepare_benchmark(walks(), lafan_setting(), bandai_split);
  const Peeking peeking;
  const Inbetweener* methods[] = {&peeking};
  const std::vector<BenchmarkRow> rows = run_benchmark(data, methods, 1);
  ASSERT_FALSE(rows.empty());
  EXPECT_TRUE(std::isnan(rows[0].metrics.l2p));
}

TEST(Benchmark, DanceSettingScoresThirtyFramesBetween65And65) {
  const motion::Motion a = test::walking_clip(400, 30.0f, Vec3::Zero());
  motion::Library library;
  for (const char* name : {"x/a", "x/b", "x/c", "x/d", "x/e", "x/f", "x/g", "x/h"}) {
    motion::LibraryClip clip;
    clip.info.name = name;
    clip.info.kind = motion::ClipKind::kDance;
    clip.motion = a;
    library.clips.push_back(clip);
  }
  const BenchmarkData data = prepare_benchmark(library, dance_setting(), dance_split);
  ASSERT_GT(data.test_clips, 0u);
  ASSERT_GT(data.train_clips, 0u);
  // 400 frames hold windows of 160 starting at 0, 40, ..., 200 (240 + 160 == 400 is out).
  EXPECT_EQ(data.test_windows.size(), 6u * data.test_clips);
  const Interpolation interp;
  const Inbetweener* methods[] = {&interp};
  const std::vector<BenchmarkRow> rows = run_benchmark(data, methods, 1);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].gap, 30);
  EXPECT_EQ(rows[0].metrics.frames, 30u * data.test_windows.size());
  EXPECT_GT(rows[0].metrics.l2q, 0.0);
}

}  // namespace
}  // namespace dancecraft::inbetween
