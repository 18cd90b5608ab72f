#pragma once
// YAMNet (Google's AudioSet classifier, MobileNet v1 on 96x64 log-mel patches) in float32.
// The weights in ../shared/models/yamnet are int8 with per-tensor scales; they are dequantized
// once at load, because the int8 TFLite runtime (which also quantizes activations) mislabels
// white noise as speech (shared/models/yamnet/ARCHITECTURE.md, section 4).
//
// Threading: a YamnetModel is immutable after construction and shared between threads; each
// thread owns its YamnetFrontend and YamnetWorkspace, so run() and log_mel_frames() allocate
// nothing (beyond growing the caller's output vector) and take no locks.
#include <array>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <new>
#include <span>
#include <string>
#include <vector>

namespace dancecraft::analysis {

namespace detail {
// Cache-line aligned storage for activations, so the SIMD kernels use aligned loads that
// never straddle two lines.
template <class T>
struct CacheAligned {
  using value_type = T;
  static constexpr std::align_val_t kAlign{64};
  CacheAligned() = default;
  template <class U>
  CacheAligned(const CacheAligned<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kAlign)); }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, kAlign); }
  template <class U>
  bool operator==(const CacheAligned<U>&) const noexcept {
    return true;
  }
};
using AlignedFloats = std::vector<float, CacheAligned<float>>;
}  // namespace detail

// Waveform (16 kHz mono, [-1, 1]) -> log-mel frames: 400-sample periodic Hann frames every
// 160 samples, 512-point FFT magnitude, 64 HTK mel bands 125..7500 Hz, ln(mel + 0.001).
// The constants are computed from that formula, so no weight file is needed. The spectrum is
// computed in double (see yamnet_frontend.cpp for why float32 is not accurate enough).
class YamnetFrontend {
 public:
  static constexpr int kSampleRate = 16000;
  static constexpr int kFrameLength = 400;
  static constexpr int kHop = 160;
  static constexpr int kFftLength = 512;
  static constexpr int kBins = kFftLength / 2 + 1;  // 257
  static constexpr int kBands = 64;
  static constexpr int kPatchFrames = 96;
  static constexpr int kPatchHopFrames = 48;                                      // 0.48 s
  static constexpr int kPatchSamples = kFrameLength + (kPatchFrames - 1) * kHop;  // 15600

  YamnetFrontend();
  ~YamnetFrontend();
  YamnetFrontend(const YamnetFrontend&) = delete;
  YamnetFrontend& operator=(const YamnetFrontend&) = delete;

  // Frames in a waveform of n samples: 1 + floor((n - 400) / 160), 0 if n < 400.
  static std::size_t frame_count(std::size_t samples);

  // Appends frame_count(wave.size()) * 64 values, row-major [frame][band].
  void log_mel_frames(std::span<const float> wave, std::vector<float>& out);

  // The float mel matrix [64][257] this frontend uses (tests compare it with the file's).
  const std::vector<float>& mel_matrix() const { return mel_; }

 private:
  struct Fft;
  std::vector<double> window_;            // periodic Hann, 400
  std::vector<float> mel_;                // [64][257], float copy for inspection
  std::vector<double> mel_d_;             // [64][257], what the product uses
  std::array<int, kBands> band_begin_{};  // nonzero bin range of each band, so the
  std::array<int, kBands> band_end_{};    // product skips the zeros of the triangles
  std::vector<double> magnitude_;         // scratch, 257
  std::unique_ptr<Fft> fft_;              // FFTW plan and its arrays (the windowed frame)
};

struct YamnetOutput {
  static constexpr int kEmbedding = 1024;
  static constexpr int kClasses = 521;
  std::array<float, kEmbedding> embedding{};  // global average of layer14
  std::array<float, kClasses> logits{};
  std::array<float, kClasses> scores{};  // sigmoid(logits): multi-label, not a distribution
};

// Preallocated activations for one run() at a time. layer1/layer6/layer14 keep their own
// buffers (the other layers share two ping-pong buffers), so after run() they hold those
// layers' outputs (after ReLU, HWC) at no extra cost; tests compare them with golden vectors.
class YamnetWorkspace {
 public:
  YamnetWorkspace();
  std::span<const float> layer1() const { return layer1_; }    // [48][32][32]
  std::span<const float> layer6() const { return layer6_; }    // [12][8][256]
  std::span<const float> layer14() const { return layer14_; }  // [3][2][1024]

 private:
  friend class YamnetModel;
  detail::AlignedFloats a_, b_;  // ping-pong, each large enough for the largest activation
  detail::AlignedFloats layer1_, layer6_, layer14_;
  detail::AlignedFloats logits_;  // classifier output padded to the kernel's column panels
};

class YamnetModel {
 public:
  static constexpr int kInputFrames = YamnetFrontend::kPatchFrames;
  static constexpr int kInputBands = YamnetFrontend::kBands;
  static constexpr int kPatchValues = kInputFrames * kInputBands;  // 6144

  // Loads yamnet.safetensors. Throws Error naming the file if it is missing, corrupt, or a
  // tensor is absent or has the wrong shape.
  explicit YamnetModel(const std::filesystem::path& safetensors_file);
  ~YamnetModel();
  YamnetModel(YamnetModel&&) noexcept;
  YamnetModel& operator=(YamnetModel&&) noexcept;

  // patch: 96 x 64 log-mel values, row-major [frame][band]. Throws Error if the size is wrong.
  void run(std::span<const float> patch, YamnetOutput& out, YamnetWorkspace& ws) const;

 private:
  struct Weights;
  std::unique_ptr<Weights> w_;
};

// Reads yamnet_class_map.csv (index,mid,display_name; quoted names may hold commas).
// Throws Error naming the file and line unless it has exactly 521 rows numbered 0..520.
std::vector<std::string> load_yamnet_class_names(const std::filesystem::path& csv);

// A whole clip the way the original Python model does it: zero-pad at the end to at least
// 15600 samples with (n - 15600) a multiple of 7680, then one patch every 48 frames.
struct YamnetClip {
  std::size_t frames = 0;
  std::vector<float> log_mel;         // [frames][64]
  std::vector<YamnetOutput> patches;  // patch p covers frames 48p .. 48p + 95
};
YamnetClip yamnet_clip(const YamnetModel& model, std::span<const float> wave16k);

}  // namespace dancecraft::analysis
