// dancecraft bench inbetween: the LAFAN1 in-betweening protocol on Bandai-Namco dataset-2 and
// the paper's 65 + 30 + 65 setting on held-out dance, for the baselines and the network.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "commands.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/inbetween/baselines.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/inbetween_train/benchmark.hpp"
#include "dancecraft/inbetween_train/split.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/library.hpp"
#include "dancecraft/preview/contact_sheet.hpp"

namespace dancecraft::cli {

namespace {

namespace fs = std::filesystem;
using namespace inbetween;

struct InbetweenOptions {
  std::string library = "build/library.dclib";
  std::string setting = "all";
  std::string model;     // "" = the repository's weights when present; "none" = baselines only
  std::string ablation;  // the same for the no-transformer weights
  unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  bool json = false;
  std::string picture;      // PNG comparing the methods on one held-out dance window
  int picture_window = -1;  // which window; -1: the one Interpolation gets most wrong (L2P)
};

void progress_line(const std::string& what, std::size_t done, std::size_t total) {
  static const bool tty = isatty(fileno(stderr));
  if (!tty) return;
  const int width = 30;
  const int filled = static_cast<int>(width * done / std::max<std::size_t>(total, 1));
  std::fprintf(stderr, "\r%-16s [%s%s] %zu/%zu\x1b[K", what.c_str(),
               std::string(static_cast<std::size_t>(filled), '#').c_str(),
               std::string(static_cast<std::size_t>(width - filled), '.').c_str(), done, total);
  if (done == total) std::fputc('\n', stderr);
}

// A network's weights, or nothing (with the reason on stderr) so the baselines still run.
std::unique_ptr<TransitionNet> load_optional(const std::string& flag, const fs::path& fallback) {
  if (flag == "none") return nullptr;
  const fs::path path = flag.empty() ? fallback : fs::path(flag);
  if (flag.empty() && !fs::exists(path)) {
    std::cerr << "bench: no weights at " << path.string() << ": the network is left out\n";
    return nullptr;
  }
  return TransitionNet::load(path);  // an explicit path that fails is an error
}

// Stick figures of the gap (and a frame either side) for the truth and every method, one
// sheet per method, stacked: what the numbers mean, seen.
void draw_picture(const BenchmarkData& data, std::span<const Inbetweener* const> methods,
                  int window, const std::string& path) {
  const Setting& s = data.setting;
  if (data.test_windows.empty()) fail(path, "no test windows to draw");
  if (window < 0) {
    // The window where Interpolation's L2P is largest: where a learned method must do work.
    double worst = -1;
    for (std::size_t i = 0; i < data.test_windows.size(); ++i) {
      motion::Motion m = data.test_windows[i];
      Interpolation{}.fill(m, s.past, s.gaps.front());
      MetricAccumulator acc(data.stats);
      acc.add(global_poses(m, s.past, s.gaps.front()),
              global_poses(data.test_windows[i], s.past, s.gaps.front()));
      if (acc.result().l2p > worst) worst = acc.result().l2p, window = static_cast<int>(i);
    }
  }
  if (window >= static_cast<int>(data.test_windows.size()))
    fail("--picture-window",
         "there are only " + std::to_string(data.test_windows.size()) + " windows");
  const motion::Motion& truth = data.test_windows[static_cast<std::size_t>(window)];
  preview::ContactSheetOptions opt;
  opt.first_frame = s.past - 1;
  opt.last_frame = s.past + s.gaps.front();
  opt.count = 8;
  opt.columns = 8;
  opt.cell_px = 150;
  opt.front_and_side = true;
  std::vector<preview::Image> sheets;
  opt.title = "truth: " + s.name + " window " + std::to_string(window) + ", frames " +
              std::to_string(opt.first_frame) + "-" + std::to_string(opt.last_frame);
  sheets.push_back(preview::render_contact_sheet_image(motion::canonical::skeleton(), truth, opt));
  for (const Inbetweener* m : methods) {
    motion::Motion filled = truth;
    m->fill(filled, s.past, s.gaps.front());
    opt.title = m->name();
    sheets.push_back(
        preview::render_contact_sheet_image(motion::canonical::skeleton(), filled, opt));
  }
  preview::write_png(preview::stack_vertically(sheets), path);
  std::cerr << "bench: wrote " << path << " (window " << window << ")\n";
}

void run(const InbetweenOptions& o) {
  const motion::Library library = motion::load_library(o.library);
  const ZeroVelocity zero;
  const Interpolation interp;
  const fs::path net_default = default_transition_weights();
  const std::unique_ptr<TransitionNet> net = load_optional(o.model, net_default);
  const std::unique_ptr<TransitionNet> ablation = load_optional(
      o.ablation, net_default.parent_path() / "transition_net_notransformer.safetensors");
  std::vector<const Inbetweener*> methods{&zero, &interp};
  if (net) methods.push_back(net.get());
  if (ablation) methods.push_back(ablation.get());

  struct Run {
    Setting setting;
    Split (*split)(const motion::ClipInfo&);
    std::string corpus;
  };
  std::vector<Run> runs;
  if (o.setting == "all" || o.setting == "lafan")
    runs.push_back(
        {lafan_setting(), bandai_split, "bandai-2, test = takes with ((id-1)/3) % 4 == 3"});
  if (o.setting == "all" || o.setting == "dance")
    runs.push_back({dance_setting(), dance_split, "dance clips, test = crc32(name) % 4 == 0"});
  if (runs.empty()) fail("--setting", "must be lafan, dance or all, not " + o.setting);

  nlohmann::json out = nlohmann::json::array();
  for (const Run& r : runs) {
    const BenchmarkData data = prepare_benchmark(library, r.setting, r.split);
    const std::vector<BenchmarkRow> rows = run_benchmark(
        data, methods, o.threads,
        [&](std::size_t done, std::size_t total) { progress_line(r.setting.name, done, total); });
    // Ratios to Interpolation in the same run, per gap (the targets are ratios).
    std::map<int, Metrics> base;
    for (const BenchmarkRow& row : rows)
      if (row.method == interp.name()) base[row.gap] = row.metrics;
    nlohmann::json j{{"setting", r.setting.name},       {"corpus", r.corpus},
                     {"train_clips", data.train_clips}, {"stats_windows", data.stats_windows},
                     {"test_clips", data.test_clips},   {"test_windows", data.test_windows.size()},
                     {"past", r.setting.past},          {"future", r.setting.future},
                     {"rows", nlohmann::json::array()}};
    if (!o.json) {
      std::printf("\n%s — %s\n", r.setting.name.c_str(), r.corpus.c_str());
      std::printf(
          "train: %zu clips, %zu statistics windows of %d frames every %d; "
          "test: %zu clips, %zu windows of %d frames every %d; %d past + n + %d future\n",
          data.train_clips, data.stats_windows, r.setting.stats_length, r.setting.stats_stride,
          data.test_clips, data.test_windows.size(), r.setting.test_length, r.setting.test_stride,
          r.setting.past, r.setting.future);
      std::printf("%-30s %4s %8s %8s %8s %7s %7s %7s %9s\n", "method", "n", "L2Q", "L2P", "NPSS",
                  "L2Q/i", "L2P/i", "NPSS/i", "ms/window");
    }
    for (const BenchmarkRow& row : rows) {
      const Metrics& b = base[row.gap];
      const auto ratio = [](double a, double d) { return d > 0 ? a / d : 0.0; };
      const Metrics& m = row.metrics;
      j["rows"].push_back({{"method", row.method},
                           {"n", row.gap},
                           {"l2q", m.l2q},
                           {"l2p", m.l2p},
                           {"npss", m.npss},
                           {"l2q_ratio", ratio(m.l2q, b.l2q)},
                           {"l2p_ratio", ratio(m.l2p, b.l2p)},
                           {"npss_ratio", ratio(m.npss, b.npss)},
                           {"windows", m.windows},
                           {"ms_per_window", row.ms_per_window}});
      if (!o.json)
        std::printf("%-30s %4d %8.4f %8.4f %8.5f %7.3f %7.3f %7.3f %9.3f\n", row.method.c_str(),
                    row.gap, m.l2q, m.l2p, m.npss, ratio(m.l2q, b.l2q), ratio(m.l2p, b.l2p),
                    ratio(m.npss, b.npss), row.ms_per_window);
    }
    out.push_back(j);
    if (!o.picture.empty() && r.setting.name == dance_setting().name)
      draw_picture(data, methods, o.picture_window, o.picture);
  }
  if (o.json) std::cout << out.dump(2) << "\n";
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "Benchmarks that run on the library");
  bench->require_subcommand(1);
  auto o = std::make_shared<InbetweenOptions>();
  auto* ib = bench->add_subcommand(
      "inbetween", "LAFAN1 in-betweening protocol (Bandai-2) and the 65+30+65 dance setting");
  ib->add_option("--library", o->library, "Library file (dancecraft library build)");
  ib->add_option("--setting", o->setting, "lafan, dance or all");
  ib->add_option("--model", o->model,
                 "Transition network weights (default: models/transition_net.safetensors "
                 "when present; none: leave out)");
  ib->add_option("--ablation", o->ablation, "No-transformer weights (as --model)");
  ib->add_option("--threads", o->threads,
                 "Worker threads (the scores are the same for any number; with more than one, "
                 "ms/window includes waiting for the network's forward lock)");
  ib->add_flag("--json", o->json, "Print JSON instead of the table");
  ib->add_option("--picture", o->picture,
                 "PNG of the truth and every method on one held-out dance window");
  ib->add_option("--picture-window", o->picture_window,
                 "Which dance window to draw (default: Interpolation's worst)");
  ib->callback([o] { run(*o); });
}

}  // namespace dancecraft::cli
