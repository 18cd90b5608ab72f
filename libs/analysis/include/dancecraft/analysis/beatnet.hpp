#pragma once
// BeatNet (Heydari, Cwitkowitz, Duan, ISMIR 2021) in C++: madmom's log-filtered spectrogram
// front end (BeatNetFeatures) and the CRNN (BeatNetModel). The formulas, the tensor map and the
// quirks copied from madmom are in shared/models/beatnet/ARCHITECTURE.md; the beat decoder that
// BeatNet's offline mode runs on the CRNN output is in beat_dbn.hpp.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

namespace dancecraft::analysis {

// 272 features per frame at 50 frames/s from mono 22 050 Hz audio: 136 log10(1 + x) log-filtered
// magnitude bands, then their positive first difference. Frame i is centred on sample i*441.
// Not thread-safe (it owns FFT buffers and the streaming state); use one per stream.
class BeatNetFeatures {
 public:
  static constexpr int kSampleRate = 22050;
  static constexpr int kHop = 441;
  static constexpr int kFrameLength = 1411;
  static constexpr int kBins = 705;
  static constexpr int kBands = 136;
  static constexpr int kFeatures = 2 * kBands;
  static constexpr double kFps = 50.0;
  // Samples after a frame's centre that must have arrived before push() can emit it (32 ms).
  static constexpr int kLookahead = kFrameLength / 2;

  BeatNetFeatures();
  ~BeatNetFeatures();
  BeatNetFeatures(BeatNetFeatures&&) noexcept;
  BeatNetFeatures& operator=(BeatNetFeatures&&) noexcept;
  BeatNetFeatures(const BeatNetFeatures&) = delete;
  BeatNetFeatures& operator=(const BeatNetFeatures&) = delete;

  // Whole signal at once: `out` is replaced by ceil(N / 441) frames x 272 values (zeros outside
  // the signal, as madmom). Leaves the streaming state alone.
  void compute(std::span<const float> wave, std::vector<float>& out);

  // Streaming: appends 272 values to `out_frames` for each frame whose window is now complete.
  // The frames equal compute()'s for the same signal; only the last ceil(705 / 441) frames,
  // whose windows reach past the end, wait for flush().
  void push(std::span<const float> samples, std::vector<float>& out_frames);
  // Emits the frames that compute() would still produce (window padded with zeros), then resets.
  void flush(std::vector<float>& out_frames);
  void reset();
  std::int64_t frames_emitted() const { return next_frame_; }
  std::int64_t samples_pushed() const { return pushed_; }

  // The filterbank, for tests: the 138 unique FFT bins and the 136 column sums (about 1 each).
  static std::span<const int> filterbank_bins();
  static std::vector<float> filterbank_column_sums();

 private:
  struct Fft;
  // One frame of kFrameLength samples -> 272 features; `prev_log` holds the previous frame's
  // log bands (updated), `have_prev` is false for frame 0, whose difference is 0.
  void frame_features(const float* frame, float* prev_log, bool have_prev, float* out);
  void emit_ready(std::vector<float>& out_frames);

  std::unique_ptr<Fft> fft_;
  // Streaming state: buf_[0] is absolute sample buf_origin_ (negative before the signal starts,
  // those samples are zeros); buf_ has a fixed capacity so push() never allocates.
  std::vector<float> buf_;
  std::size_t buf_len_ = 0;
  std::int64_t buf_origin_ = 0;
  std::int64_t pushed_ = 0;
  std::int64_t next_frame_ = 0;
  std::array<float, kBands> stream_prev_{};
  std::array<float, kBands> offline_prev_{};
};

// LSTM state of the CRNN, owned by the caller (one per stream). BeatNet keeps it in the model
// object and starts every call from the previous call's end state; zero = a fresh BeatNet.
struct BeatNetState {
  static constexpr int kLayers = 2;
  static constexpr int kHidden = 150;
  alignas(32) std::array<std::array<float, kHidden>, kLayers> h{};
  alignas(32) std::array<std::array<float, kHidden>, kLayers> c{};
  void reset() { *this = BeatNetState{}; }
};

// Per-frame outputs. Classes: 0 = beat (not a downbeat), 1 = downbeat, 2 = no beat.
struct BeatNetOutput {
  std::array<float, 3> logits{};
  std::array<float, 3> softmax{};
};

// Intermediate values of one frame, for tests against the golden tensors.
struct BeatNetTrace {
  std::array<float, 2 * 263> conv_relu{};  // [channel][263]
  std::array<float, 2 * 131> pool{};       // [channel][131], flattened channel-major
  std::array<float, 150> linear0{};
  std::array<float, 150> lstm{};  // top-layer h_t
};

// Reusable buffers for BeatNetModel::run (they grow to the longest sequence seen).
struct BeatNetRunScratch;

// The CRNN: conv1d(1->2, k10) + ReLU + maxpool 2 -> linear 262->150 -> 2-layer LSTM(150) ->
// linear 150->3 -> softmax. Immutable after loading: one instance can serve any number of
// streams and threads at once.
class BeatNetModel {
 public:
  static constexpr int kInput = BeatNetFeatures::kFeatures;
  static constexpr int kConvOut = 263;
  static constexpr int kPooled = 131;
  static constexpr int kFlat = 2 * kPooled;
  static constexpr int kHidden = BeatNetState::kHidden;
  static constexpr int kGates = 4 * kHidden;
  static constexpr int kClasses = 3;

  // Throws Error naming the file if it is missing, corrupt or has a tensor of the wrong shape.
  explicit BeatNetModel(const std::filesystem::path& safetensors);
  ~BeatNetModel();
  BeatNetModel(BeatNetModel&&) noexcept;
  BeatNetModel& operator=(BeatNetModel&&) noexcept;

  // models_dir/beatnet/beatnet_model_N.safetensors, N = 1, 2 or 3.
  static std::filesystem::path file_in(const std::filesystem::path& models_dir, int model);

  // One frame, carrying `state` over; no allocation.
  void step(std::span<const float, kInput> feature, BeatNetState& state, BeatNetOutput& out,
            BeatNetTrace* trace = nullptr) const;

  // T = features.size() / 272 frames (a multiple of 272, else Error). `softmax_out` (and
  // `logits_out` if given) are replaced by T x 3 values. Batches the input-side matrix products
  // over the frames, so it is faster per frame than step() and agrees with it to float rounding.
  void run(std::span<const float> features, BeatNetState& state, std::vector<float>& softmax_out,
           std::vector<float>* logits_out = nullptr) const;
  void run(std::span<const float> features, BeatNetState& state, std::vector<float>& softmax_out,
           std::vector<float>* logits_out, BeatNetRunScratch& scratch) const;

 private:
  struct Weights;
  std::unique_ptr<const Weights> w_;
};

struct BeatNetRunScratch {
  BeatNetRunScratch();
  ~BeatNetRunScratch();
  struct Buffers;
  std::unique_ptr<Buffers> b;
};

}  // namespace dancecraft::analysis
