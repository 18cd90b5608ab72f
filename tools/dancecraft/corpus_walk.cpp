#include "corpus_walk.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <span>
#include <thread>
#include <vector>

#include "dancecraft/analysis/energy.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::cli {

void walk_item(
    const analysis::CorpusItem& item, const std::shared_ptr<const analysis::AnalyzerModels>& models,
    double block_s,
    const std::function<void(const analysis::Analyzer&, const analysis::Descriptor&)>& on_hop,
    float level_lufs) {
  audio::AudioBuffer b;
  try {
    b = audio::decode_file(item.path);
  } catch (const Error& e) {
    std::fprintf(stderr, "skipping %s\n", e.what());
    return;
  }
  const auto mono = level_lufs == 0
                        ? audio::to_mono(b)
                        : analysis::at_loudness(audio::to_mono(b), b.sample_rate, level_lufs);
  analysis::Analyzer a(models, b.sample_rate);
  std::vector<analysis::Descriptor> hops;
  // floor, with a margin for 0.3 not being exact in binary: 44.1 kHz gives 13 230 samples.
  const auto block = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::floor(b.sample_rate * block_s + 1e-9)));
  for (std::size_t i = 0; i < mono.size(); i += block) {
    hops.clear();
    if (a.push(std::span<const float>(mono).subspan(i, std::min(block, mono.size() - i)), hops) ==
        0)
      continue;
    on_hop(a, hops.back());
  }
}

float extra_level(const analysis::CorpusItem& item, std::span<const float> levels) {
  if (levels.empty()) return 0;
  analysis::CorpusItem by_id;
  by_id.id = item.id;
  return levels[analysis::family_hash(by_id) % levels.size()];
}

void for_each_item(std::size_t n, int jobs, const std::function<void(std::size_t)>& work) {
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex io;
  const auto t0 = std::chrono::steady_clock::now();
  const auto run = [&] {
    for (std::size_t k; (k = next++) < n;) {
      work(k);
      const std::lock_guard<std::mutex> lock(io);
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "\r[%zu/%zu] %.0f s", ++done, n, el);
    }
  };
  std::vector<std::thread> pool;
  for (int j = 0; j < std::max(1, jobs); ++j) pool.emplace_back(run);
  for (auto& th : pool) th.join();
  std::fprintf(stderr, "\n");
}

}  // namespace dancecraft::cli
