// YAMNet front end with an exact FFT and the exact float mel matrix. The tflite graph does the
// STFT with int8 cos/sin matrices, which raises the noise floor (a pure tone's mean log-mel goes
// from -5.0 to -3.1), so this port follows the formula instead (ARCHITECTURE.md, section 1).
#include "dancecraft/analysis/yamnet.hpp"

#include <fftw3.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <memory>

#include "dancecraft/core/error.hpp"
#include "fftw_planner.hpp"

namespace dancecraft::analysis {

// The 512-point real FFT, by FFTW in double precision. A float32 FFT's rounding noise (~1e-7
// of the frame's energy in every bin) is not small next to the 0.001 offset of the log: on a
// full-scale tone it moves the near-empty bands' log-mel by up to 4e-3 (1.05e-3 on GOLDEN.md's
// sine1k), past the 1e-3 the golden vectors allow; in double the error is below float32's
// resolution. Each frontend owns its plan and the plan's arrays (in: 512 reals, samples
// 400..511 zero; out: 257 complex bins) and executes it on them with fftw_execute, which is
// thread-safe; planning and destroying take the library-wide planner lock. FFTW_ESTIMATE: no
// timing runs, so the same plan (and rounding) on every run.
struct YamnetFrontend::Fft {
  double* in = nullptr;
  fftw_complex* out = nullptr;
  fftw_plan plan = nullptr;

  Fft() {
    in = fftw_alloc_real(kFftLength);
    out = fftw_alloc_complex(kBins);
    if (!in || !out) {
      release();
      fail("yamnet frontend", "out of memory for FFT buffers");
    }
    {
      const detail::FftwPlannerLock lock;
      plan = fftw_plan_dft_r2c_1d(kFftLength, in, out, FFTW_ESTIMATE);
    }
    if (!plan) {
      release();
      fail("yamnet frontend", "FFTW could not plan a 512-point real FFT");
    }
    // After planning (a planner may scribble on the arrays); an out-of-place r2c execution
    // preserves its input, so the zero tail stays.
    std::fill(in, in + kFftLength, 0.0);
  }
  ~Fft() { release(); }
  Fft(const Fft&) = delete;
  Fft& operator=(const Fft&) = delete;

  void release() {
    if (plan) {
      const detail::FftwPlannerLock lock;
      fftw_destroy_plan(plan);
      plan = nullptr;
    }
    fftw_free(in);
    fftw_free(out);
    in = nullptr;
    out = nullptr;
  }

  // Transforms `in` (the windowed frame, already written) and writes |X[k]| for k = 0..256.
  void magnitude(double* mag) {
    fftw_execute(plan);
    for (int k = 0; k < kBins; ++k) mag[k] = out[k][0] * out[k][0] + out[k][1] * out[k][1];
    // The square roots as packets: one scalar sqrt per bin was a fifth of the front end.
    Eigen::Map<Eigen::ArrayXd> m(mag, kBins);
    m = m.sqrt();
  }
};

namespace {

double hz_to_mel(double hz) { return 1127.0 * std::log(1.0 + hz / 700.0); }

}  // namespace

YamnetFrontend::YamnetFrontend()
    : window_(kFrameLength),
      mel_(std::size_t{kBands} * kBins, 0.0f),
      mel_d_(std::size_t{kBands} * kBins, 0.0),
      magnitude_(kBins),
      fft_(std::make_unique<Fft>()) {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  for (int n = 0; n < kFrameLength; ++n)
    window_[n] = 0.5 - 0.5 * std::cos(kTwoPi * n / kFrameLength);

  // 66 edges evenly spaced in HTK mel between 125 and 7500 Hz; band b is the triangle on
  // edges b, b+1, b+2 peaking at 1. Computed in double like the reference.
  constexpr int kEdges = kBands + 2;
  const double lo = hz_to_mel(125.0), hi = hz_to_mel(7500.0);
  std::array<double, kEdges> edge{};
  for (int i = 0; i < kEdges; ++i) edge[i] = lo + (hi - lo) * i / (kEdges - 1);
  for (int b = 0; b < kBands; ++b) {
    band_begin_[b] = kBins;
    band_end_[b] = 0;
    for (int k = 1; k < kBins; ++k) {  // the DC bin gets no weight
      const double m = hz_to_mel(k * (kSampleRate / 2.0) / (kBins - 1));
      const double up = (m - edge[b]) / (edge[b + 1] - edge[b]);
      const double down = (edge[b + 2] - m) / (edge[b + 2] - edge[b + 1]);
      const double w = std::max(0.0, std::min(up, down));
      if (w > 0) {
        mel_[std::size_t(b) * kBins + k] = static_cast<float>(w);
        mel_d_[std::size_t(b) * kBins + k] = w;
        band_begin_[b] = std::min(band_begin_[b], k);
        band_end_[b] = k + 1;
      }
    }
    if (band_end_[b] == 0) band_begin_[b] = 0;  // empty band (does not happen at 16 kHz)
  }
}

YamnetFrontend::~YamnetFrontend() = default;

std::size_t YamnetFrontend::frame_count(std::size_t samples) {
  return samples < std::size_t{kFrameLength} ? 0 : 1 + (samples - kFrameLength) / kHop;
}

void YamnetFrontend::log_mel_frames(std::span<const float> wave, std::vector<float>& out) {
  const std::size_t frames = frame_count(wave.size());
  const std::size_t base = out.size();
  out.resize(base + frames * kBands);
  double* frame = fft_->in;  // samples 400..511 stay zero
  double* mag = magnitude_.data();
  for (std::size_t f = 0; f < frames; ++f) {
    const float* x = wave.data() + f * kHop;
    for (int n = 0; n < kFrameLength; ++n) frame[n] = x[n] * window_[n];
    fft_->magnitude(mag);
    float* row = out.data() + base + f * kBands;
    for (int b = 0; b < kBands; ++b) {
      const double* w = mel_d_.data() + std::size_t(b) * kBins;
      double s = 0.0;
      for (int k = band_begin_[b]; k < band_end_[b]; ++k) s += w[k] * mag[k];
      row[b] = static_cast<float>(std::log(s + 0.001));
    }
  }
}

}  // namespace dancecraft::analysis
