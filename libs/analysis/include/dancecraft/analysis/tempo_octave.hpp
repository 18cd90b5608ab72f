#pragma once
// Tempo-octave corrector: a small learned choice of the multiplier m applied to the tempo
// tracker's MAP tempo T (slow grooves counted double, fast ones at half speed, a waltz at a
// third). Softmax regression (softmax_regression.hpp) over features of one hop: log2(T/100),
// the tracker's confidence, beat strength, energy, for each m != 1 the tracker's likelihood
// and posterior mass near T*m relative to T, and the YAMNet embedding (genre: a ballad is
// slow, salsa fast). Trained by `dancecraft train-tempo-octave` on the corpus' training split;
// the class probabilities are smoothed across hops so the reported tempo does not flicker.
// The tracker itself is unchanged: the correction applies to what the Descriptor reports.
#include <array>
#include <filesystem>
#include <span>
#include <string>

#include "dancecraft/analysis/softmax_regression.hpp"

namespace dancecraft::analysis {

class TempoTracker;

inline constexpr std::array<float, 5> kOctaveMultipliers = {1.f / 3, 0.5f, 1.f, 2.f, 3.f};
inline constexpr int kOctaveIdentity = 2;  // index of m = 1
inline constexpr int kOctaveClasses = static_cast<int>(kOctaveMultipliers.size());
inline constexpr int kOctaveExtraFeatures = 4 + 3 * (kOctaveClasses - 1);
inline constexpr int kOctaveFeatures = kOctaveExtraFeatures + 1024;

struct TempoOctaveInput {
  float bpm = 0;  // the tracker's MAP tempo; 0 = unknown
  float confidence = 0;
  float beat_strength = 0;
  float energy = 0;
  std::span<const float> embedding;  // 1024, or empty (zeros)
};

// Writes kOctaveFeatures values, reading the tracker's last observation and posterior.
void tempo_octave_features(const TempoTracker& tracker, const TempoOctaveInput& in,
                           std::span<float> out);

// The class whose multiplier puts bpm within `tolerance` of truth (m = 1 first), or -1.
int octave_label(float bpm, double truth, double tolerance = 0.04);

struct TempoOctaveCorrector {
  SoftmaxRegression model;  // kOctaveFeatures -> kOctaveClasses
  float smoothing = 0.3f;   // EMA weight of the newest hop's probabilities
  std::string trained_on;
};

// JSON (format "dancecraft tempo-octave corrector v1"); load throws Error naming the file if
// it is malformed or its sizes are wrong; save writes atomically.
TempoOctaveCorrector load_tempo_octave(const std::filesystem::path& file);
void save_tempo_octave(const TempoOctaveCorrector& c, const std::filesystem::path& file);

// Per-stream state: the smoothed class probabilities.
class TempoOctaveSmoother {
 public:
  // Feeds this hop's probabilities (kOctaveClasses) and returns the chosen multiplier.
  float update(std::span<const float> probabilities, float alpha);
  void reset() { have_ = false; }
  const std::array<float, kOctaveMultipliers.size()>& smoothed() const { return p_; }

 private:
  std::array<float, kOctaveMultipliers.size()> p_{};
  bool have_ = false;
};

}  // namespace dancecraft::analysis
