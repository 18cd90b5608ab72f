#pragma once
// Sample-rate conversion of mono float signals through libsoxr (high quality, linear phase).
// The analyzers need fixed rates: 16 kHz for YAMNet, 22050 Hz for BeatNet.
#include <memory>
#include <span>
#include <vector>

namespace dancecraft::audio {

// The whole signal at once: out has mono.size() * out_rate / in_rate samples (to within one),
// aligned with the input (soxr compensates its filter delay). Equal rates return a copy.
// Throws Error unless both rates are finite and positive.
std::vector<float> resample(std::span<const float> mono, double in_rate, double out_rate);

// The same conversion block by block, for live input. The concatenation of everything push()
// and flush() append equals resample() of the concatenated input, whatever the block sizes.
class StreamResampler {
 public:
  StreamResampler(double in_rate, double out_rate);
  ~StreamResampler();
  StreamResampler(StreamResampler&&) noexcept;
  StreamResampler& operator=(StreamResampler&&) noexcept;
  StreamResampler(const StreamResampler&) = delete;
  StreamResampler& operator=(const StreamResampler&) = delete;

  // Appends to `out` what the input so far determines; the rest is held back (see delay).
  void push(std::span<const float> in, std::vector<float>& out);
  // Ends the stream: appends the held-back tail. The resampler is then ready for a new
  // stream with the same rates.
  void flush(std::vector<float>& out);
  // Output samples held back inside the filter right now, i.e. how far what push() has
  // appended lags behind the input pushed so far. 0 for equal rates.
  double delay_samples() const;

  double in_rate() const { return in_rate_; }
  double out_rate() const { return out_rate_; }

 private:
  struct Impl;
  double in_rate_;
  double out_rate_;
  std::unique_ptr<Impl> impl_;  // null for equal rates: a copy needs no filter
};

}  // namespace dancecraft::audio
