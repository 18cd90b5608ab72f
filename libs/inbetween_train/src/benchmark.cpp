#include "dancecraft/inbetween_train/benchmark.hpp"

#include <atomic>
#include <chrono>
#include <limits>
#include <string>
#include <thread>

#include "dancecraft/core/error.hpp"
#include "dancecraft/inbetween/window.hpp"

namespace dancecraft::inbetween {

Setting lafan_setting() { return Setting{.name = "lafan1-bandai2"}; }

Setting dance_setting() {
  return Setting{.name = "dance-65+30+65",
                 .stats_length = 160,
                 .stats_stride = 40,
                 .test_length = 160,
                 .test_stride = 40,
                 .past = 65,
                 .future = 65,
                 .gaps = {30}};
}

BenchmarkData prepare_benchmark(const motion::Library& library, const Setting& setting,
                                Split (*split)(const motion::ClipInfo&)) {
  BenchmarkData data;
  data.setting = setting;
  PositionStatsBuilder stats;
  for (const motion::LibraryClip& clip : library.clips) {
    const Split side = split(clip.info);
    if (side == Split::kTrain) {
      data.train_clips += 1;
      for (int begin :
           window_starts(clip.motion.num_frames, setting.stats_length, setting.stats_stride)) {
        const motion::Motion w =
            canonical_window(clip.motion, begin, setting.stats_length, setting.past - 1);
        stats.add(global_poses(w, 0, w.num_frames));
        data.stats_windows += 1;
      }
    } else if (side == Split::kTest) {
      data.test_clips += 1;
      for (int begin :
           window_starts(clip.motion.num_frames, setting.test_length, setting.test_stride))
        data.test_windows.push_back(
            canonical_window(clip.motion, begin, setting.test_length, setting.past - 1));
    }
  }
  data.stats = stats.finish();
  return data;
}

std::vector<BenchmarkRow> run_benchmark(
    const BenchmarkData& data, std::span<const Inbetweener* const> methods, unsigned threads,
    const std::function<void(std::size_t, std::size_t)>& progress) {
  const Setting& s = data.setting;
  threads = std::max(1u, threads);
  const std::size_t W = data.test_windows.size();
  const std::size_t total = W * s.gaps.size() * methods.size();
  std::atomic<std::size_t> done{0};
  std::vector<BenchmarkRow> rows;
  for (const Inbetweener* method : methods) {
    for (int gap : s.gaps) {
      const int used = s.past + gap + s.future;
      if (used > s.test_length)
        fail(s.name, "gap " + std::to_string(gap) + " needs " + std::to_string(used) +
                         " frames, windows have " + std::to_string(s.test_length));
      // One accumulator per window, summed in window order at the end: the figures are then
      // the same doubles for any thread count (per-thread sums would depend on which thread
      // took which window, and differ in the last bits from run to run).
      std::vector<MetricAccumulator> accumulators(W, MetricAccumulator(data.stats));
      std::vector<double> seconds(threads, 0.0);
      std::atomic<std::size_t> next{0};
      auto work = [&](unsigned t) {
        for (std::size_t i; (i = next.fetch_add(1)) < W;) {
          const motion::Motion& window = data.test_windows[i];
          const motion::Motion truth = window.slice(0, used);
          motion::Motion input = truth;
          // The gap holds NaN on entry: a method that reads it scores NaN.
          const float nan = std::numeric_limits<float>::quiet_NaN();
          for (int f = s.past; f < s.past + gap; ++f) {
            for (Quat& q : input.frame(f)) q.coeffs().setConstant(nan);
            input.root_translation[static_cast<std::size_t>(f)].setConstant(nan);
          }
          const auto start = std::chrono::steady_clock::now();
          method->fill(input, s.past, gap);
          seconds[t] +=
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          accumulators[i].add(global_poses(input, s.past, gap), global_poses(truth, s.past, gap));
          done.fetch_add(1);
        }
      };
      // Workers on their own threads; the calling thread reports progress until they end.
      std::atomic<unsigned> running{threads};
      std::vector<std::thread> pool;
      for (unsigned t = 0; t < threads; ++t)
        pool.emplace_back([&, t] {
          work(t);
          running.fetch_sub(1);
        });
      while (progress && running.load() > 0) {
        progress(done.load(), total);
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
      for (std::thread& t : pool) t.join();
      BenchmarkRow row{.setting = s.name,
                       .method = method->name(),
                       .gap = gap,
                       .metrics = {},
                       .ms_per_window = 0};
      MetricAccumulator all(data.stats);
      double secs = 0;
      for (const MetricAccumulator& a : accumulators) all.merge(a);
      for (double t : seconds) secs += t;
      row.metrics = all.result();
      row.ms_per_window = row.metrics.windows > 0 ? 1e3 * secs / row.metrics.windows : 0.0;
      rows.push_back(row);
    }
  }
  if (progress) progress(total, total);
  return rows;
}

}  // namespace dancecraft::inbetween
