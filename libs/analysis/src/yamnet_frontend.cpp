// YAMNet front end with an exact FFT and the exact float mel matrix. The tflite graph does the
// STFT with int8 cos/sin matrices, which raises the noise floor (a pure tone's mean log-mel goes
// from -5.0 to -3.1), so this port follows the formula instead (ARCHITECTURE.md, section 1).
#include "dancecraft/analysis/yamnet.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <memory>

namespace dancecraft::analysis {

// 512-point real FFT in double precision. FFTW is linked in single precision only, and a
// float32 FFT's rounding noise (~1e-7 of the frame's energy in every bin) is not small next
// to the 0.001 offset of the log: on a full-scale tone it moves the near-empty bands' log-mel
// by up to 4e-3 (1.05e-3 on GOLDEN.md's sine1k), past the 1e-3 the golden vectors allow.
// In double the error is 2.5e-7. Done as one 256-point complex FFT of the even/odd samples
// (radix 2 on split re/im arrays, vectorised with Eigen's double packets) plus the usual
// real-input split.
struct YamnetFrontend::Fft {
  static constexpr int kHalf = kFftLength / 2;  // 256
  using Packet = Eigen::internal::packet_traits<double>::type;
  static constexpr int kLanes = Eigen::internal::packet_traits<double>::size;
  std::array<double, kHalf> re{}, im{};  // the complex work array
  // Twiddles of every stage laid out contiguously (stage with half-length h starts at h - 1),
  // so the butterflies of a stage read them as whole packets: e^{-2 pi i j / (2h)}, j < h.
  std::array<double, kHalf> tw_re{}, tw_im{};
  std::array<double, kHalf + 1> split_re{}, split_im{};  // e^{-2 pi i k / 512}, k <= 256
  std::array<int, kHalf> bitrev{};

  Fft() {
    constexpr double kTwoPi = 6.283185307179586476925286766559;
    for (int h = 1; h < kHalf; h *= 2)
      for (int j = 0; j < h; ++j) {
        tw_re[h - 1 + j] = std::cos(kTwoPi * j / (2 * h));
        tw_im[h - 1 + j] = -std::sin(kTwoPi * j / (2 * h));
      }
    for (int k = 0; k <= kHalf; ++k) {
      split_re[k] = std::cos(kTwoPi * k / kFftLength);
      split_im[k] = -std::sin(kTwoPi * k / kFftLength);
    }
    for (int i = 0; i < kHalf; ++i) {
      int r = 0;
      for (int b = 0; b < 8; ++b) r |= ((i >> b) & 1) << (7 - b);
      bitrev[i] = r;
    }
  }

  // x: 512 real samples (in double). Writes |X[k]| for k = 0..256.
  void magnitude(const double* x, double* mag) {
    using namespace Eigen::internal;
    for (int n = 0; n < kHalf; ++n) {
      re[bitrev[n]] = x[2 * n];
      im[bitrev[n]] = x[2 * n + 1];
    }
    for (int half = 1; half < kHalf; half *= 2) {
      const double* wr_s = tw_re.data() + half - 1;
      const double* wi_s = tw_im.data() + half - 1;
      for (int i = 0; i < kHalf; i += 2 * half) {
        int j = 0;
        if (half >= kLanes) {
          for (; j < half; j += kLanes) {
            double *ar = re.data() + i + j, *ai = im.data() + i + j;
            double *br = ar + half, *bi = ai + half;
            const Packet wr = ploadu<Packet>(wr_s + j), wi = ploadu<Packet>(wi_s + j);
            const Packet vbr = ploadu<Packet>(br), vbi = ploadu<Packet>(bi);
            const Packet tr = psub(pmul(wr, vbr), pmul(wi, vbi));
            const Packet ti = padd(pmul(wr, vbi), pmul(wi, vbr));
            const Packet var = ploadu<Packet>(ar), vai = ploadu<Packet>(ai);
            pstoreu(br, psub(var, tr));
            pstoreu(bi, psub(vai, ti));
            pstoreu(ar, padd(var, tr));
            pstoreu(ai, padd(vai, ti));
          }
        }
        for (; j < half; ++j) {
          const int a = i + j, b = a + half;
          const double tr = wr_s[j] * re[b] - wi_s[j] * im[b];
          const double ti = wr_s[j] * im[b] + wi_s[j] * re[b];
          re[b] = re[a] - tr;
          im[b] = im[a] - ti;
          re[a] += tr;
          im[a] += ti;
        }
      }
    }
    // X[k] = E[k] + W^k O[k], with E, O the spectra of the even and odd samples:
    // E = (Z[k] + conj Z[-k]) / 2, O = (Z[k] - conj Z[-k]) / 2i.
    for (int k = 0; k <= kHalf; ++k) {
      const int kk = k % kHalf, nk = (kHalf - k) % kHalf;
      const double er = 0.5 * (re[kk] + re[nk]), ei = 0.5 * (im[kk] - im[nk]);
      const double or_ = 0.5 * (im[kk] + im[nk]), oi = -0.5 * (re[kk] - re[nk]);
      const double xr = er + split_re[k] * or_ - split_im[k] * oi;
      const double xi = ei + split_re[k] * oi + split_im[k] * or_;
      mag[k] = xr * xr + xi * xi;
    }
    // The square roots as packets: one scalar sqrt per bin was a fifth of the front end.
    int k = 0;
    for (; k + kLanes <= kBins; k += kLanes) pstoreu(mag + k, psqrt(ploadu<Packet>(mag + k)));
    for (; k < kBins; ++k) mag[k] = std::sqrt(mag[k]);
  }
};

namespace {

double hz_to_mel(double hz) { return 1127.0 * std::log(1.0 + hz / 700.0); }

}  // namespace

YamnetFrontend::YamnetFrontend()
    : window_(kFrameLength),
      mel_(std::size_t{kBands} * kBins, 0.0f),
      mel_d_(std::size_t{kBands} * kBins, 0.0),
      frame_(kFftLength, 0.0),  // samples 400..511 stay zero
      magnitude_(kBins),
      fft_(std::make_unique<Fft>()) {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  for (int n = 0; n < kFrameLength; ++n) window_[n] = 0.5 - 0.5 * std::cos(kTwoPi * n / kFrameLength);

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
  double* frame = frame_.data();
  double* mag = magnitude_.data();
  for (std::size_t f = 0; f < frames; ++f) {
    const float* x = wave.data() + f * kHop;
    for (int n = 0; n < kFrameLength; ++n) frame[n] = x[n] * window_[n];
    fft_->magnitude(frame, mag);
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
