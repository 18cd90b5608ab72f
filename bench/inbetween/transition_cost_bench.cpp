// Cost of one transition as the synthesizer asks for it (65 past + 65 target frames in, 30
// out), on one thread: the transition network, its no-transformer ablation and the SLERP
// fallback, side by side on the same inputs cut from the library's held-out dance. The
// network also runs with its decoder over all 160 frames (the training-time forward), next
// to inference's decoder restricted to the gap's receptive field, and the table names the
// BLAS that libtorch loaded (Debian switches it with update-alternatives: ATLAS is about
// twice as slow as OpenBLAS here).
// Usage: bench_transition_cost [--library build/library.dclib] [--runs N] [--json]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/inbetween/window.hpp"
#include "dancecraft/inbetween_train/split.hpp"
#include "dancecraft/motion/library.hpp"
// The full-decoder baseline needs the model itself (a bench, like the tests, may look inside).
#include "dancecraft/inbetween/transition_net_impl.hpp"

using namespace dancecraft;
using namespace dancecraft::inbetween;
using Clock = std::chrono::steady_clock;

namespace {

struct Stats {
  double median_ms = 0, p95_ms = 0, max_ms = 0;
};

template <class Run>
Stats time_runs(const Run& run, std::size_t inputs, int runs) {
  run(0);  // warm up: first-call allocations, page-in
  std::vector<double> ms;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = Clock::now();
    run(static_cast<std::size_t>(i) % inputs);
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], ms[std::min(ms.size() - 1, ms.size() * 95 / 100)], ms.back()};
}

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_transition_cost",
                 "One transition on one thread: network, ablation and SLERP fallback");
  std::string library_path = "build/library.dclib";
  int runs = 300;
  cli.app.add_option("--library", library_path, "motion library");
  cli.app.add_option("--runs", runs, "timed runs per method (at least 1)");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  runs = std::max(1, runs);
  cli.start(1);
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
    const Entry entries[] = {
        {"transition net", dir / "transition_net.safetensors"},
        {"no-transformer ablation", dir / "transition_net_notransformer.safetensors"},
        {"SLERP fallback", "/nonexistent/slerp-fallback"}};
    const std::string blas = bench::loaded_blas();
    nlohmann::json out = nlohmann::json::array();
    bench::Table table;
    table.text("method (1 thread)", 34).number("median ms", 3, 10).number("p95 ms", 3, 10);
    table.number("max ms", 3, 10).text("weights");
    auto report = [&](const std::string& name, const Stats& s, bool learned,
                      const std::string& weights) {
      out.push_back({{"method", name},
                     {"median_ms", s.median_ms},
                     {"p95_ms", s.p95_ms},
                     {"max_ms", s.max_ms},
                     {"runs", runs},
                     {"learned", learned},
                     {"blas", blas}});
      table.row({name, s.median_ms, s.p95_ms, s.max_ms, weights});
    };
    for (const Entry& e : entries) {
      const TransitionGenerator g(e.weights);
      if (!g.learned() && e.name != "SLERP fallback") {
        std::cerr << "bench: " << e.name << ": " << g.warning() << "\n";
        continue;
      }
      const Stats s = time_runs(
          [&](std::size_t k) {
            if (g.generate(past[k], target[k]).num_frames != G)
              fail("bench", "wrong transition length");
          },
          past.size(), runs);
      report(e.name, s, g.learned(), g.learned() ? e.weights.filename().string() : "(none)");
      if (e.name != "transition net") continue;
      // Baseline: the same network's forward over every frame, as training runs it, on the
      // same canonical windows (features and placeholders included, pose write-back not).
      inbetween::detail::TransitionModel model =
          inbetween::detail::load_weights(e.weights.string());
      model->eval();
      std::vector<motion::Motion> windows;
      for (std::size_t k = 0; k < past.size(); ++k) {
        motion::Motion w = motion::Motion::with_size(P + G + F, past[k].num_joints, past[k].fps);
        for (int f = 0; f < P; ++f) {
          std::copy(past[k].frame(f).begin(), past[k].frame(f).end(), w.frame(f).begin());
          w.root_translation[static_cast<std::size_t>(f)] =
              past[k].root_translation[static_cast<std::size_t>(f)];
        }
        for (int f = 0; f < F; ++f) {
          std::copy(target[k].frame(f).begin(), target[k].frame(f).end(),
                    w.frame(P + G + f).begin());
          w.root_translation[static_cast<std::size_t>(P + G + f)] =
              target[k].root_translation[static_cast<std::size_t>(f)];
        }
        windows.push_back(canonical_window(w, 0, P + G + F, P - 1));
      }
      const Stats full = time_runs(
          [&](std::size_t k) {
            c10::InferenceMode guard;
            motion::Motion w = windows[k];
            inbetween::detail::fill_placeholders(w, P, G);
            const auto batch = inbetween::detail::make_batch({&w}, P, G);
            const auto res = model->forward(batch.input);
            if (res.size(2) != P + G + F) fail("bench", "wrong forward length");
          },
          windows.size(), runs);
      report("  same, decoder on all 160 frames", full, true, e.weights.filename().string());
    }
    if (json) {
      cli.write_json(std::move(out));
    } else {
      table.print();
      std::printf("BLAS loaded by libtorch: %s\n", blas.c_str());
    }
  } catch (const Error& e) {
    std::cerr << "bench_transition_cost: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
