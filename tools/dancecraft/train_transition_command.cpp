// dancecraft train-transition [--library build/library.dclib] [-o
// models/transition_net.safetensors]
//     [--minutes M] [--threads N] [--seed 1] [--no-transformer]
//     [--checkpoint-dir build/cache/transition] [--resume]
// Trains the transition network G_T on the library's trainable clips (the benchmark's test
// split is never read), on CPU, with a progress bar, checkpoints and resume.
#include <chrono>
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/inbetween_train/training.hpp"
#include "dancecraft/motion/library.hpp"

namespace dancecraft::cli {
namespace {

std::string clock_text(double s) {
  if (s < 0) s = 0;
  const long t = static_cast<long>(s + 0.5);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

}  // namespace

void add_train_transition_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "train-transition", "Train the transition network G_T on the library's training clips");
  static std::string library_path = "build/library.dclib",
                     out = "models/transition_net.safetensors";
  static std::string checkpoint_dir = "build/cache/transition";
  static inbetween::TrainOptions opt;
  static bool no_transformer = false;
  cmd->add_option("--library", library_path, "Dance library (dancecraft library build)");
  cmd->add_option("-o,--out", out, "Weights to write (safetensors)");
  cmd->add_option("--minutes", opt.minutes,
                  "Training time limit in minutes (a resumed run's earlier time counts)");
  cmd->add_option("--steps", opt.max_steps,
                  "Stop after this many steps instead (the schedule then runs on steps)");
  cmd->add_option("--threads", opt.threads, "CPU threads for torch");
  cmd->add_option("--seed", opt.seed, "Random seed (initialisation and window sampling)");
  cmd->add_option("--batch", opt.batch_size, "Windows per step");
  cmd->add_option("--lr", opt.learning_rate, "Peak learning rate (AdamW)");
  cmd->add_flag("--no-transformer", no_transformer,
                "The ablation: temporal conv blocks instead of the transformer");
  cmd->add_option("--checkpoint-dir", checkpoint_dir,
                  "Checkpoint folder (weights, optimizer, step, sampler state)");
  cmd->add_option("--checkpoint-minutes", opt.checkpoint_minutes, "Minutes between checkpoints");
  cmd->add_flag("--resume", opt.resume, "Continue from the checkpoint in --checkpoint-dir");
  cmd->callback([] {
    opt.use_transformer = !no_transformer;
    opt.checkpoint_dir = checkpoint_dir;
    opt.output = out;
    if (opt.minutes <= 0 && opt.max_steps <= 0)
      fail("train-transition", "--minutes or --steps must be positive");
    const motion::Library library = motion::load_library(library_path);
    auto last = std::chrono::steady_clock::now() - std::chrono::seconds(10);
    opt.progress = [&last](const inbetween::TrainProgress& p) {
      const auto now = std::chrono::steady_clock::now();
      if (!p.checkpointed && now - last < std::chrono::seconds(1)) return;
      last = now;
      const double eta = p.fraction > 0 ? p.elapsed_s * (1.0 - p.fraction) / p.fraction : 0.0;
      constexpr int kWidth = 24;
      const int filled = static_cast<int>(p.fraction * kWidth);
      std::string bar(static_cast<std::size_t>(filled), '#');
      bar.resize(kWidth, '.');
      std::fprintf(stderr,
                   "\r[%s] step %ld  %s  loss %.4f (%.2fx placeholders)  lr %.1e  ETA %s   ",
                   bar.c_str(), p.step, clock_text(p.elapsed_s).c_str(), p.loss,
                   p.baseline_loss > 0 ? p.loss / p.baseline_loss : 0.0,
                   static_cast<double>(p.learning_rate), clock_text(eta).c_str());
      if (p.checkpointed) std::fprintf(stderr, "\ncheckpoint at step %ld\n", p.step);
      std::fflush(stderr);
    };
    const auto r = inbetween::train_transition_net(library, opt);
    std::fprintf(stderr, "\n");
    std::printf(
        "%s%ld steps in %s on %d clips (and mirror images)%s; loss %.4f, placeholders %.4f "
        "(%.2fx); wrote %s\n",
        r.resumed ? "resumed; " : "", r.steps, clock_text(r.elapsed_s).c_str(), r.clips,
        opt.use_transformer ? "" : ", no transformer", r.loss, r.baseline_loss,
        r.baseline_loss > 0 ? r.loss / r.baseline_loss : 0.0, out.c_str());
  });
}

}  // namespace dancecraft::cli
