#pragma once
// Low-frequency onsets for the comb tempo tracker.
//
// BeatNet's beat activation decides the tracker's tempo octave poorly where the pulse is
// ambiguous: a 12/8 ballad pulses on every triplet eighth, a fast merengue on every eighth.
// The kick drum and the bass line usually mark the beat level there, and their onsets are
// cheap to read from BeatNet's own input: the positive band differences (spectral flux) of its
// log-filtered spectrogram. Below about 530 Hz each of its bands is a single FFT bin (band b is
// bin b + 3 of 15.64 Hz), so bands 0-5 span 47-125 Hz (kick) and bands 6-15 141-281 Hz (bass).
// Each sum is divided by its own causal peak (decaying over decay_s, so only the last seconds
// set the scale), weighted, and added to the beat activation the tracker combs. Chosen on the
// corpus' training split with bench_tempo_tune (the gain it gave: docs/CHANGES.md, 2026-12-18).
//
// The boost is gated by BeatNet: it is added only while BeatNet's beat activation has itself
// passed `gate` recently. That peak decays like the others, so after a beat of height h the
// gate stays open for decay_s * ln(h / gate): 3.6 s after 0.5, 5.7 s after 1.0. Room tone,
// speech and noise alone therefore do not become "beats".
#include <array>
#include <span>

namespace dancecraft::analysis {

// The flux bands, [begin, end) in BeatNet's 136 log bands.
inline constexpr std::array<int, 2> kKickBands = {0, 6};   // 47-125 Hz
inline constexpr std::array<int, 2> kBassBands = {6, 16};  // 141-281 Hz

struct BassOnsetOptions {
  float kick_weight = 0.3f;  // kick-band flux over its peak (>= 0); 0 with bass_weight 0: off
  float bass_weight = 0.3f;  // bass-band flux over its peak (>= 0)
  double decay_s = 3.0;      // time constant of the peak followers
  double fps = 50.0;         // frames per second of the features (BeatNet: 50)
  float gate = 0.15f;  // BeatNet beat activation needed recently (TempoTracker::min_activation)
  bool enabled() const { return kick_weight != 0.f || bass_weight != 0.f; }
};

// Kick and bass flux of one BeatNet feature frame (BeatNetFeatures::kFeatures values: 136
// log bands, then their positive differences). Non-finite values count as 0.
std::array<float, 2> low_band_flux(std::span<const float> frame);

// Per-stream state: the two flux peaks and BeatNet's activation peak.
class BassOnsets {
 public:
  // Throws Error unless the weights and the gate are finite and >= 0, and decay_s and fps
  // finite and > 0.
  explicit BassOnsets(BassOnsetOptions options = {});
  // The beat activation for the tracker: beat + the weighted, peak-normalised flux of this
  // frame (while gated open), at most 1.
  float boost(std::array<float, 2> flux, float beat);
  void reset();
  const BassOnsetOptions& options() const { return options_; }

 private:
  BassOnsetOptions options_;
  float decay_ = 0;
  std::array<float, 2> peak_{};
  float beat_peak_ = 0;
};

}  // namespace dancecraft::analysis
