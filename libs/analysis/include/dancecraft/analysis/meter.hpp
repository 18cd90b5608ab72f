#pragma once
// The metre: how many beats make a bar (3 for a waltz, 4 or 2 for most else), read from
// BeatNet's downbeat activation on the tempo tracker's beat grid. A waltz is danced to triple
// time, and triple time is not danced with 4/4 steps when a fitting segment exists, so the
// synthesizer matches segments on it (segment_lookup.hpp).
//
// Each hop, the newest `window_s` of downbeat activation is read at every beat of the
// tracked grid (the peak within a frame or two of it). For a bar of m beats, the beats of
// each of the m phases are averaged; the bar's contrast is the best phase's mean less the
// mean of the other phases. A bar of 3 and one of 4 (or 2) then compete: triple time when
// 3's contrast beats the best of 2 and 4's by `margin`. The evidence is smoothed over hops
// (a bar is 1.5-3 s, a hop 0.3 s) and forgotten at silence or a new song.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace dancecraft::analysis {

struct MeterOptions {
  double fps = 50;
  double window_s = 12.0;  // 4 bars of 3 at 60 BPM, 8 bars of 4 at 160
  int min_beats = 9;       // beats in the window before the metre is read at all
  float smoothing = 0.25f;  // EMA weight of the newest hop's contrasts
  float margin = 0.02f;     // triple must lead duple by this much contrast
  float min_contrast = 0.05f;  // below this for every bar length, the metre is unknown
};

struct Meter {
  std::uint8_t beats_per_bar = 0;  // 2, 3 or 4; 0 while unknown
  float confidence = 0;            // 0..1: how far the winner's contrast leads the runner-up's
  std::array<float, 3> contrast{};  // smoothed contrast of bars of 2, 3 and 4 beats
};

class MeterTracker {
 public:
  explicit MeterTracker(MeterOptions options = {});

  // Frames of beat and downbeat activation (equal sizes), at options.fps.
  void push(std::span<const float> beat, std::span<const float> downbeat);
  // The metre at stream time now_s, given the tracker's tempo and last beat (either <= 0 /
  // < 0: unknown; the evidence then holds).
  Meter update(double now_s, float tempo_bpm, double last_beat_s);
  // A new piece (silence, a song cut): forget the frames and the evidence.
  void restart();

 private:
  MeterOptions options_;
  std::vector<float> down_;  // ring of the last window_s of downbeat activation
  std::size_t frames_ = 0;   // frames pushed since the last restart
  std::size_t total_ = 0;
  std::array<float, 3> smoothed_{};
  bool have_ = false;
  std::vector<float> at_beat_;  // scratch: activation at each beat, newest first
};

}  // namespace dancecraft::analysis
