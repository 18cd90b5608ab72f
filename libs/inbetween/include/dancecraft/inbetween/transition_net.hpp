#pragma once
// The learned transition network G_T (paper sections 4.3.4-4.3.5): a skeleton-aware encoder
// (skeletal convolution + pooling, after Aberman et al. 2020), a transformer over the latent
// frames and a mirrored decoder, predicting a residual over the SLERP placeholders. libtorch
// stays behind this header (pimpl), so users of the synthesizer never include torch.
#include <filesystem>
#include <memory>
#include <string>

#include "dancecraft/inbetween/inbetweener.hpp"

namespace dancecraft::inbetween {

// Weights loaded for inference. fill() may be called on one net from any number of threads
// at once, and gives each the bits one thread would get: the network's forward runs under a
// process-wide lock (the system BLAS is not thread-safe), the rest of a call in parallel.
class TransitionNet final : public Inbetweener {
 public:
  // Throws Error naming the file when it is missing, truncated or not this network's weights.
  static std::unique_ptr<TransitionNet> load(const std::filesystem::path& weights);
  ~TransitionNet() override;
  std::string name() const override;
  void fill(motion::Motion& window, int past, int count) const override;

  struct Impl;

 private:
  explicit TransitionNet(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The synthesizer's entry point: 65 past frames and 65 target frames in, 30 frames out, all
// on the canonical skeleton at 30 fps in the caller's world frame. With missing or corrupt
// weights it warns once (warning()) and falls back to SLERP; it never throws for them.
// Immutable after construction: one generator serves every session's worker thread at once.
class TransitionGenerator {
 public:
  static constexpr int kPast = 65;
  static constexpr int kGap = 30;
  static constexpr int kFuture = 65;

  explicit TransitionGenerator(const std::filesystem::path& weights);
  ~TransitionGenerator();
  TransitionGenerator(TransitionGenerator&&) noexcept;
  TransitionGenerator& operator=(TransitionGenerator&&) noexcept;

  bool learned() const { return net_ != nullptr; }
  const std::string& warning() const { return warning_; }
  // past.num_frames == kPast and target.num_frames == kFuture, else Error.
  motion::Motion generate(const motion::Motion& past, const motion::Motion& target) const;

 private:
  std::unique_ptr<TransitionNet> net_;
  std::string warning_;
};

// The weights that ship with the repository (models/transition_net.safetensors).
std::filesystem::path default_transition_weights();

}  // namespace dancecraft::inbetween
