#pragma once
// The metre: how many beats make a bar (3 for a waltz, 4 or 2 for most else), read from
// BeatNet's downbeat activation on the tempo tracker's beat grid. A waltz is danced to triple
// time, and triple time is not danced with 4/4 steps when a fitting segment exists, so the
// synthesizer matches segments on it (segment_lookup.hpp).
//
// Each hop, the newest `window_s` of four signals is read at every beat of the tracked grid
// (the peak within a frame or two of it): BeatNet's downbeat and beat activations, and the
// kick and bass flux (bass_onsets.hpp). For a bar of m beats, the beats of each of the m phases
// are averaged; a view's contrast is the best phase's mean less the mean of the other phases,
// over the mean of all (so a quiet bass line counts as much as a loud one). The views' weighted
// mean is the bar's contrast. A bar of 3 and one of 4 (or 2) then compete: triple time when 3's
// contrast beats the best of 2 and 4's by `margin`. The evidence is smoothed over hops (a bar
// is 1.5-3 s, a hop 0.3 s) and forgotten at silence or a new song.
//
// Why four views: BeatNet's downbeat output is trained mostly on 4/4 and, on many waltzes,
// peaks about equally on every beat; the accompaniment still says where the bar starts (the
// bass note or kick on one, the chords on two and three). The downbeat alone misses many of the
// training split's triple-time clips; bench_tempo_tune --meter-items gives the figures
// (docs/analysis.md).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace dancecraft::analysis {

struct MeterOptions {
  double fps = 50;
  double window_s = 12.0;   // 4 bars of 3 at 60 BPM, 8 bars of 4 at 160
  int min_beats = 9;        // beats in the window before the metre is read at all
  float smoothing = 0.25f;  // EMA weight of the newest hop's contrasts
  float margin = 0.02f;     // triple must lead duple by this much contrast
  // Duple's contrast is the larger of 2's and four_scale times 4's. A bar of 4 has more phases
  // to pick the best of, and a 12 s window of triple time fills its 4 phases unevenly, so 4's
  // contrast reads above 0 on a waltz where 2's does not.
  float four_scale = 0.8f;
  float min_contrast = 0.05f;  // below this for every bar length, the metre is unknown
  // Weights of the views: downbeat, beat, kick flux, bass flux (the flux views count only once
  // flux has been pushed). 0 leaves a view out.
  std::array<float, 4> weights{1, 1, 1, 1};
};

struct Meter {
  std::uint8_t beats_per_bar = 0;   // 2, 3 or 4; 0 while unknown
  float confidence = 0;             // 0..1: how far the winner's contrast leads the runner-up's
  std::array<float, 3> contrast{};  // smoothed contrast of bars of 2, 3 and 4 beats
};

// The views, in MeterOptions::weights' order.
enum class MeterView : std::uint8_t { kDownbeat, kBeat, kKick, kBass };
inline constexpr std::size_t kMeterViews = 4;

class MeterTracker {
 public:
  explicit MeterTracker(MeterOptions options = {});

  // Frames of beat and downbeat activation (equal sizes), at options.fps, and optionally the
  // kick and bass flux of the same frames (both empty, or the same size).
  void push(std::span<const float> beat, std::span<const float> downbeat,
            std::span<const float> kick = {}, std::span<const float> bass = {});
  // The metre at stream time now_s, given the tracker's tempo and last beat (either <= 0 /
  // < 0: unknown; the evidence then holds).
  Meter update(double now_s, float tempo_bpm, double last_beat_s);
  // A new piece (silence, a song cut): forget the frames and the evidence.
  void restart();

 private:
  MeterOptions options_;
  // Rings of the last window_s of each view (MeterView order).
  std::array<std::vector<float>, kMeterViews> rings_;
  std::size_t frames_ = 0;       // frames pushed since the last restart
  std::size_t flux_frames_ = 0;  // of them, frames that came with flux
  std::size_t total_ = 0;
  std::array<float, 3> smoothed_{};
  bool have_ = false;
  std::array<std::vector<float>, kMeterViews>
      at_beat_;  // scratch: each view at each beat, newest first
};

}  // namespace dancecraft::analysis
