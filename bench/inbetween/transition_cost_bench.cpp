// Cost of one transition as the synthesizer asks for it (65 past + 65 target frames in, 30
// out), on one thread: the transition network, its no-transformer ablation and the SLERP
// fallback, side by side on the same inputs cut from the library's held-out dance.
// Usage: bench_transition_cost [--library build/library.dclib] [--runs N] [--json]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/inbetween/split.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/motion/library.hpp"

using namespace dancecraft;
using namespace dancecraft::inbetween;
using Clock = std::chrono::steady_clock;

namespace {

struct Stats {
  double median_ms = 0, p95_ms = 0, max_ms = 0;
};

Stats time_runs(const TransitionGenerator& g, const std::vector<motion::Motion>& past,
                const std::vector<motion::Motion>& target, int runs) {
  (void)g.generate(past[0], target[0]);  // warm up: first-call allocations, page-in
  std::vector<double> ms;
  for (int i = 0; i < runs; ++i) {
    const std::size_t k = static_cast<std::size_t>(i) % past.size();
    const auto t0 = Clock::now();
    const motion::Motion out = g.generate(past[k], target[k]);
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    if (out.num_frames != TransitionGenerator::kGap) fail("bench", "wrong transition length");
  }
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], ms[std::min(ms.size() - 1, ms.size() * 95 / 100)], ms.back()};
}

}  // namespace

int main(int argc, char** argv) {
  std::string library_path = "build/library.dclib";
  int runs = 300;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--library") && i + 1 < argc) library_path = argv[++i];
    else if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--json")) json = true;
    else {
      std::cerr << "usage: bench_transition_cost [--library FILE] [--runs N] [--json]\n";
      return 2;
    }
  }
  try {
    const motion::Library library = motion::load_library(library_path);
    // Inputs: 160-frame stretches of held-out dance, every 160 frames.
    std::vector<motion::Motion> past, target;
    const int P = TransitionGenerator::kPast, G = TransitionGenerator::kGap,
              F = TransitionGenerator::kFuture;
    for (const motion::LibraryClip& clip : library.clips) {
      if (dance_split(clip.info) != Split::kTest) continue;
      for (int b = 0; b + P + G + F <= clip.motion.num_frames && past.size() < 64; b += P + G + F) {
        past.push_back(clip.motion.slice(b, b + P));
        target.push_back(clip.motion.slice(b + P + G, b + P + G + F));
      }
    }
    if (past.empty()) fail(library_path, "no held-out dance to cut transitions from");
    const std::filesystem::path dir = default_transition_weights().parent_path();
    struct Entry {
      std::string name;
      std::filesystem::path weights;
    };
    const Entry entries[] = {{"transition net", dir / "transition_net.safetensors"},
                             {"no-transformer ablation", dir / "transition_net_notransformer.safetensors"},
                             {"SLERP fallback", "/nonexistent/slerp-fallback"}};
    nlohmann::json out = nlohmann::json::array();
    if (!json) std::printf("%-26s %10s %10s %10s  %s\n", "method (1 thread)", "median ms", "p95 ms", "max ms", "weights");
    for (const Entry& e : entries) {
      const TransitionGenerator g(e.weights);
      if (!g.learned() && e.name != "SLERP fallback") {
        std::cerr << "bench: " << e.name << ": " << g.warning() << "\n";
        continue;
      }
      const Stats s = time_runs(g, past, target, runs);
      out.push_back({{"method", e.name}, {"median_ms", s.median_ms}, {"p95_ms", s.p95_ms},
                     {"max_ms", s.max_ms}, {"runs", runs}, {"learned", g.learned()}});
      if (!json)
        std::printf("%-26s %10.3f %10.3f %10.3f  %s\n", e.name.c_str(), s.median_ms, s.p95_ms,
                    s.max_ms, g.learned() ? e.weights.filename().c_str() : "(none)");
    }
    if (json) std::cout << out.dump(2) << "\n";
  } catch (const Error& e) {
    std::cerr << "bench_transition_cost: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
