#pragma once
// The in-betweening benchmark: the LAFAN1 protocol on Bandai-Namco dataset-2 (the LAFAN1
// substitute here), and the paper's own setting (65 past + 30 gap + 65 future) on held-out
// dance. Windows are cut once per setting; every method fills the same windows.
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "dancecraft/inbetween/inbetweener.hpp"
#include "dancecraft/inbetween_train/metrics.hpp"
#include "dancecraft/inbetween_train/split.hpp"
#include "dancecraft/motion/library.hpp"

namespace dancecraft::inbetween {

struct Setting {
  std::string name;
  // Statistics windows (training split): length, stride.
  int stats_length = 50;
  int stats_stride = 20;
  // Test windows: length, stride; each is canonicalised over its whole length, facing at
  // frame past - 1, and for a gap of n only its first past + n + future frames are used.
  int test_length = 65;
  int test_stride = 40;
  int past = 10;
  int future = 10;
  std::vector<int> gaps{5, 15, 30, 45};
};
// LAFAN1 (Harvey et al. 2020) exactly, on the Bandai-2 split.
Setting lafan_setting();
// The paper's transition: 160-frame windows of held-out dance, every 40 frames.
Setting dance_setting();

// The windows of a setting, cut from a library.
struct BenchmarkData {
  Setting setting;
  std::vector<motion::Motion> test_windows;  // canonicalised, test_length frames
  PositionStats stats;
  std::size_t stats_windows = 0;
  std::size_t train_clips = 0;
  std::size_t test_clips = 0;
};
// `split` picks each clip's side (bandai_split or dance_split).
BenchmarkData prepare_benchmark(const motion::Library& library, const Setting& setting,
                                Split (*split)(const motion::ClipInfo&));

struct BenchmarkRow {
  std::string setting;
  std::string method;
  int gap = 0;
  Metrics metrics;
  double ms_per_window = 0;  // wall time of fill() per window, one thread
};

// Fills every test window for every gap with every method on `threads` threads, and scores
// the gap frames. `progress(done, total)` is called from the calling thread.
std::vector<BenchmarkRow> run_benchmark(
    const BenchmarkData& data, std::span<const Inbetweener* const> methods, unsigned threads,
    const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace dancecraft::inbetween
