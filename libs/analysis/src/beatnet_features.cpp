// BeatNet's madmom front end: centred 1411-sample frames every 441 samples, symmetric Hann,
// 1411-point FFT, 705 magnitude bins, 24-band-per-octave log filterbank (136 bands),
// log10(1 + x), positive difference to the previous frame (ARCHITECTURE.md, section 1).
#include "dancecraft/analysis/beatnet.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <numbers>

#include "dancecraft/core/error.hpp"
#include "fftw_planner.hpp"

namespace dancecraft::analysis {

namespace {

constexpr int kHalf = BeatNetFeatures::kFrameLength / 2;  // 705 samples each side of the centre
// Streaming buffer: one window plus room for pushes in chunks, so push() never reallocates.
constexpr std::size_t kBufCapacity = BeatNetFeatures::kFrameLength + 4096;

// madmom's LogarithmicFilterbank(bands_per_octave 24, fmin 30, fmax 17000, fref 440,
// norm_filters, unique_filters) on the bins of a 705-bin spectrum, stored sparsely: each band
// is a triangle over bins [start, stop).
struct Filterbank {
  std::vector<int> bins;       // 138 unique centre bins
  std::vector<int> start;      // per band
  std::vector<int> offset;     // per band, into weights; offset[b + 1] - offset[b] = width
  std::vector<float> weights;  // normalised to unit sum per band, as madmom (float32)
};

Filterbank build_filterbank() {
  constexpr int kBpo = 24;
  constexpr double kFmin = 30.0, kFmax = 17000.0, kFref = 440.0;
  // madmom log_frequencies: fref * 2^(j / bpo) for j in [floor(.), ceil(.)), then clipped to
  // [fmin, fmax].
  const double left = std::floor(std::log2(kFmin / kFref) * kBpo);
  const double right = std::ceil(std::log2(kFmax / kFref) * kBpo);
  std::vector<double> freqs;
  for (double j = left; j < right; j += 1.0) {
    const double f = kFref * std::pow(2.0, j / kBpo);
    if (f >= kFmin && f <= kFmax) freqs.push_back(f);
  }
  // Bin frequencies as madmom's fft_frequencies: fftfreq(2 * 705, 1 / sr)[:705], i.e.
  // k * 22050 / 1410 although the FFT has 1411 points (a quirk BeatNet inherits; copied).
  constexpr int kBins = BeatNetFeatures::kBins;
  std::vector<double> bin_freq(kBins);
  const double val = 1.0 / (2.0 * kBins * (1.0 / BeatNetFeatures::kSampleRate));
  for (int k = 0; k < kBins; ++k) bin_freq[static_cast<std::size_t>(k)] = k * val;
  // frequencies2bins: nearest bin (ties go up), then unique.
  Filterbank fb;
  for (double f : freqs) {
    auto it = std::lower_bound(bin_freq.begin(), bin_freq.end(), f);
    int i = static_cast<int>(it - bin_freq.begin());
    i = std::clamp(i, 1, kBins - 1);
    const double lo = bin_freq[static_cast<std::size_t>(i - 1)];
    const double hi = bin_freq[static_cast<std::size_t>(i)];
    if (f - lo < hi - f) --i;
    fb.bins.push_back(i);
  }
  fb.bins.erase(std::unique(fb.bins.begin(), fb.bins.end()), fb.bins.end());  // already sorted
  // TriangularFilter: rising linspace(0, 1, c - s, endpoint=False), falling
  // linspace(1, 0, e - c, endpoint=False) from the centre; float32, divided by its float32 sum.
  fb.offset.push_back(0);
  for (std::size_t b = 0; b + 2 < fb.bins.size(); ++b) {
    const int s = fb.bins[b], c = fb.bins[b + 1], e = fb.bins[b + 2];
    std::vector<float> data(static_cast<std::size_t>(e - s));
    const double rise = 1.0 / (c - s), fall = -1.0 / (e - c);
    for (int n = 0; n < c - s; ++n)
      data[static_cast<std::size_t>(n)] = static_cast<float>(n * rise);
    for (int m = 0; m < e - c; ++m)
      data[static_cast<std::size_t>(c - s + m)] = static_cast<float>(m * fall + 1.0);
    float sum = 0.0f;
    for (float v : data) sum += v;
    for (float& v : data) v /= sum;
    fb.start.push_back(s);
    fb.weights.insert(fb.weights.end(), data.begin(), data.end());
    fb.offset.push_back(static_cast<int>(fb.weights.size()));
  }
  return fb;
}

const Filterbank& filterbank() {
  static const Filterbank fb = build_filterbank();
  return fb;
}

// numpy.hanning(1411): 0.5 - 0.5 cos(2 pi n / 1410), computed in double like numpy.
const std::array<float, BeatNetFeatures::kFrameLength>& hann_window() {
  static const auto w = [] {
    std::array<float, BeatNetFeatures::kFrameLength> a{};
    for (int n = 0; n < BeatNetFeatures::kFrameLength; ++n)
      a[static_cast<std::size_t>(n)] = static_cast<float>(
          0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * n / (BeatNetFeatures::kFrameLength - 1)));
    return a;
  }();
  return w;
}

// FFTW's planner is not thread-safe; executing a plan is. One plan is made once for the
// process (under call_once, and under the library-wide planner lock of fftw_planner.hpp, which
// yamnet_frontend.cpp's planning also takes) and never destroyed, and each BeatNetFeatures
// executes it on its own fftwf_malloc'd arrays (same alignment as the planning arrays, as
// FFTW's new-array execute requires).
fftwf_plan shared_plan() {
  static std::once_flag once;
  static fftwf_plan plan = nullptr;
  std::call_once(once, [] {
    float* in = fftwf_alloc_real(BeatNetFeatures::kFrameLength);
    fftwf_complex* out = fftwf_alloc_complex(BeatNetFeatures::kBins + 1);
    // FFTW_ESTIMATE: no timing runs, so the same plan (and rounding) on every run.
    if (in && out) {
      const detail::FftwPlannerLock lock;
      plan = fftwf_plan_dft_r2c_1d(BeatNetFeatures::kFrameLength, in, out, FFTW_ESTIMATE);
    }
    fftwf_free(in);
    fftwf_free(out);
  });
  if (!plan) fail("beatnet features", "FFTW could not plan a 1411-point real FFT");
  return plan;
}

}  // namespace

struct BeatNetFeatures::Fft {
  fftwf_plan plan = nullptr;
  float* in = nullptr;
  fftwf_complex* out = nullptr;
  std::array<float, BeatNetFeatures::kBins> mag{};

  Fft() : plan(shared_plan()) {
    in = fftwf_alloc_real(BeatNetFeatures::kFrameLength);
    // r2c output has n/2 + 1 = 706 complex values; only the first 705 are used (madmom).
    out = fftwf_alloc_complex(BeatNetFeatures::kBins + 1);
    if (!in || !out) {
      fftwf_free(in);
      fftwf_free(out);
      fail("beatnet features", "out of memory for FFT buffers");
    }
  }
  ~Fft() {
    fftwf_free(in);
    fftwf_free(out);
  }
  Fft(const Fft&) = delete;
  Fft& operator=(const Fft&) = delete;
};

BeatNetFeatures::BeatNetFeatures() : fft_(std::make_unique<Fft>()), buf_(kBufCapacity, 0.0f) {
  (void)filterbank();
  (void)hann_window();
  reset();
}
BeatNetFeatures::~BeatNetFeatures() = default;
BeatNetFeatures::BeatNetFeatures(BeatNetFeatures&&) noexcept = default;
BeatNetFeatures& BeatNetFeatures::operator=(BeatNetFeatures&&) noexcept = default;

std::span<const int> BeatNetFeatures::filterbank_bins() { return filterbank().bins; }

std::vector<float> BeatNetFeatures::filterbank_column_sums() {
  const Filterbank& fb = filterbank();
  std::vector<float> sums;
  for (std::size_t b = 0; b + 1 < fb.offset.size(); ++b) {
    float s = 0.0f;
    for (int i = fb.offset[b]; i < fb.offset[b + 1]; ++i)
      s += fb.weights[static_cast<std::size_t>(i)];
    sums.push_back(s);
  }
  return sums;
}

void BeatNetFeatures::frame_features(const float* frame, float* prev_log, bool have_prev,
                                     float* out) {
  const auto& win = hann_window();
  for (int n = 0; n < kFrameLength; ++n) fft_->in[n] = frame[n] * win[static_cast<std::size_t>(n)];
  fftwf_execute_dft_r2c(fft_->plan, fft_->in, fft_->out);
  for (int k = 0; k < kBins; ++k) {
    const float re = fft_->out[k][0], im = fft_->out[k][1];
    fft_->mag[static_cast<std::size_t>(k)] = std::sqrt(re * re + im * im);
  }
  const Filterbank& fb = filterbank();
  for (int b = 0; b < kBands; ++b) {
    const float* w = fb.weights.data() + fb.offset[static_cast<std::size_t>(b)];
    const float* m = fft_->mag.data() + fb.start[static_cast<std::size_t>(b)];
    const int width =
        fb.offset[static_cast<std::size_t>(b) + 1] - fb.offset[static_cast<std::size_t>(b)];
    float acc = 0.0f;
    for (int i = 0; i < width; ++i) acc += w[i] * m[i];
    const float l = std::log10(1.0f + acc);
    out[b] = l;
    out[kBands + b] = have_prev ? std::max(0.0f, l - prev_log[b]) : 0.0f;
    prev_log[b] = l;
  }
}

void BeatNetFeatures::compute(std::span<const float> wave, std::vector<float>& out) {
  const auto n = static_cast<std::int64_t>(wave.size());
  const std::int64_t frames = (n + kHop - 1) / kHop;
  out.resize(static_cast<std::size_t>(frames * kFeatures));
  std::array<float, kFrameLength> frame{};
  for (std::int64_t i = 0; i < frames; ++i) {
    const std::int64_t s0 = i * kHop - kHalf;
    const float* src = nullptr;
    if (s0 >= 0 && s0 + kFrameLength <= n) {
      src = wave.data() + s0;  // fully inside: no copy
    } else {
      for (int k = 0; k < kFrameLength; ++k) {
        const std::int64_t s = s0 + k;
        frame[static_cast<std::size_t>(k)] =
            (s >= 0 && s < n) ? wave[static_cast<std::size_t>(s)] : 0.0f;
      }
      src = frame.data();
    }
    frame_features(src, offline_prev_.data(), i > 0, out.data() + i * kFeatures);
  }
}

void BeatNetFeatures::reset() {
  // The 705 samples before the signal are zeros (madmom pads the first frames).
  std::fill(buf_.begin(), buf_.begin() + kHalf, 0.0f);
  buf_len_ = kHalf;
  buf_origin_ = -kHalf;
  pushed_ = 0;
  next_frame_ = 0;
  stream_prev_.fill(0.0f);
}

void BeatNetFeatures::emit_ready(std::vector<float>& out_frames) {
  // Frame i covers absolute samples [i*441 - 705, i*441 + 706).
  while (true) {
    const std::int64_t s0 = next_frame_ * kHop - kHalf;
    const std::int64_t rel = s0 - buf_origin_;
    if (rel + kFrameLength > static_cast<std::int64_t>(buf_len_)) break;
    const std::size_t at = out_frames.size();
    out_frames.resize(at + kFeatures);
    frame_features(buf_.data() + rel, stream_prev_.data(), next_frame_ > 0, out_frames.data() + at);
    ++next_frame_;
  }
  // Drop what no later frame needs, keeping the buffer's start at the next frame's start.
  const std::int64_t drop = next_frame_ * kHop - kHalf - buf_origin_;
  if (drop > 0) {
    const auto d =
        static_cast<std::size_t>(std::min<std::int64_t>(drop, static_cast<std::int64_t>(buf_len_)));
    std::memmove(buf_.data(), buf_.data() + d, (buf_len_ - d) * sizeof(float));
    buf_len_ -= d;
    buf_origin_ += static_cast<std::int64_t>(d);
  }
}

void BeatNetFeatures::push(std::span<const float> samples, std::vector<float>& out_frames) {
  std::size_t pos = 0;
  while (pos < samples.size()) {
    const std::size_t take = std::min(samples.size() - pos, buf_.size() - buf_len_);
    std::memcpy(buf_.data() + buf_len_, samples.data() + pos, take * sizeof(float));
    buf_len_ += take;
    pushed_ += static_cast<std::int64_t>(take);
    pos += take;
    emit_ready(out_frames);
  }
}

void BeatNetFeatures::flush(std::vector<float>& out_frames) {
  const std::int64_t frames = (pushed_ + kHop - 1) / kHop;
  while (next_frame_ < frames) {
    // Pad with zeros up to the end of the next frame's window, as compute() does.
    const std::int64_t need = next_frame_ * kHop - kHalf + kFrameLength - buf_origin_;
    const auto upto = static_cast<std::size_t>(
        std::min<std::int64_t>(need, static_cast<std::int64_t>(buf_.size())));
    if (upto > buf_len_) {
      std::fill(buf_.begin() + static_cast<std::ptrdiff_t>(buf_len_),
                buf_.begin() + static_cast<std::ptrdiff_t>(upto), 0.0f);
      buf_len_ = upto;
    }
    const std::int64_t before = next_frame_;
    emit_ready(out_frames);
    if (next_frame_ == before) break;  // cannot happen: the window fits in the buffer
    // emit_ready may emit frames past the end when zero padding covers them; stop at `frames`.
    if (next_frame_ > frames) {
      out_frames.resize(out_frames.size() -
                        static_cast<std::size_t>((next_frame_ - frames) * kFeatures));
      next_frame_ = frames;
    }
  }
  reset();
}

}  // namespace dancecraft::analysis
