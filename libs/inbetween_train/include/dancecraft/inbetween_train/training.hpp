#pragma once
// Training of the transition network G_T (dancecraft train-transition) on the library's
// trainable clips (split.hpp: trainable()), on CPU. Windows of P past + n gap + F future
// frames (n in [5, 45]; P = F = 10 in 40 % of the batches as in the benchmark, P = F = 65 in
// 40 % as in the product, P, F in [10, 65] otherwise) are cut at random from the clips and
// their mirror images, canonicalized (canonical_window), and the network learns the gap
// from the LERP/SLERP placeholders. AdamW, linear
// warmup then cosine decay, gradient clipping; fixed seed; periodic checkpoints that --resume
// continues exactly (weights, optimizer state, step, sampler state).
#include <cstdint>
#include <filesystem>
#include <functional>

#include "dancecraft/motion/library.hpp"

namespace dancecraft::inbetween {

struct TrainProgress {
  long step = 0;            // steps done
  long max_steps = 0;       // 0 when the time limit rules
  double elapsed_s = 0;     // training time so far, earlier runs of a resumed job included
  double budget_s = 0;      // the time limit
  double fraction = 0;      // of the schedule done, 0..1
  float loss = 0;           // running mean of the training loss
  float baseline_loss = 0;  // the same loss of the placeholders (Interpolation) on the same windows
  float learning_rate = 0;
  bool checkpointed = false;  // a checkpoint was written after this step
};

struct TrainOptions {
  std::uint64_t seed = 1;
  double minutes = 55;         // stop once this much training time has passed (resume included)
  long max_steps = 0;          // > 0: stop after this many steps; the schedule then runs on steps
  long pause_after_steps = 0;  // > 0: end this run after so many steps of it (checkpoint kept,
                               // schedule unchanged), for --resume to continue later
  int threads = 1;
  int batch_size = 16;
  float learning_rate = 1e-3f;
  float weight_decay = 1e-4f;
  long warmup_steps = 200;
  bool use_transformer = true;
  // Network size (the defaults are the shipped model's; tests use smaller ones).
  int c1 = 16, c2 = 24, layers = 3, heads = 4, ff = 288;
  std::filesystem::path checkpoint_dir;  // empty: no checkpoints
  double checkpoint_minutes = 5;
  bool resume = false;           // continue from checkpoint_dir if it holds one
  std::filesystem::path output;  // final weights (safetensors); empty: none
  std::function<void(const TrainProgress&)> progress;  // after every step
};

struct TrainResult {
  long steps = 0;
  double elapsed_s = 0;
  float loss = 0;           // running mean at the end
  float baseline_loss = 0;  // the placeholders' running mean on the same windows
  int clips = 0;            // trainable clips used
  bool resumed = false;
};

// Throws Error when the library holds no trainable clip long enough, when a checkpoint to
// resume from is unreadable or is another configuration's, or when writing fails.
TrainResult train_transition_net(const motion::Library& library, const TrainOptions& options);

}  // namespace dancecraft::inbetween
