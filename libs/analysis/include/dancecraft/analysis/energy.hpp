#pragma once
// Energy of the last 3 s: intensity (mean square relative to a full-scale sine), Stevens'
// loudness exponent on it, and EBU R128 short-term loudness from libebur128 (whose
// short-term window is 3 s too, so both describe the same stretch of audio).
#include <cstddef>
#include <memory>
#include <span>
#include <vector>

namespace dancecraft::analysis {

// Stevens' power law: perceived loudness grows as intensity^0.67.
inline constexpr float kStevensExponent = 0.67f;

class EnergyMeter {
 public:
  // `rate`: sample rate of the mono samples pushed; `window_s`: the intensity window.
  EnergyMeter(double rate, double window_s = 3.0);
  ~EnergyMeter();
  EnergyMeter(const EnergyMeter&) = delete;
  EnergyMeter& operator=(const EnergyMeter&) = delete;

  // Finite samples only (the analyzer sanitises first). No allocation.
  void push(std::span<const float> samples);

  // Mean square over the window (fewer samples at the start), times 2, so that a
  // full-scale sine reads 1 and silence 0.
  float intensity() const;
  float energy() const;         // intensity()^kStevensExponent
  float loudness_lufs() const;  // short-term loudness, clamped to >= -70 LUFS (silence)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// EBU R128 integrated loudness (gated, libebur128) of mono samples: what a level meter reads
// over a whole excerpt; -70 for silence or too little audio. The benches set an item to a
// level with it ("the same music at -45 and at -10 LUFS").
float integrated_loudness_lufs(std::span<const float> mono, double rate);
// The samples with a gain that brings their integrated loudness to `lufs`, clamped to
// [-1, 1] (louder than full scale clips, as a line input into a limiter would). Unchanged
// when they are silence (below -60 LUFS).
std::vector<float> at_loudness(std::span<const float> mono, double rate, float lufs);

}  // namespace dancecraft::analysis
