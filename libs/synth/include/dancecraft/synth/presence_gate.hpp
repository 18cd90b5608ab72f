#pragma once
// Hysteresis between what the analyzer hears and what the dancer does. The analyzer's music
// type is decided hop by hop; on a sparse groove, a quiet bar or a noisy room it flickers
// between music and none for a hop or two. Followed as it is, the dancer walks off to idle
// and back every second. The gate starts the dance on music that holds, stops it on silence
// that holds, and keeps each state for a minimum dwell, so flickering input changes the
// dancer's activity at most once per dwell.
#include <array>
#include <cstdint>

#include "dancecraft/analysis/descriptor.hpp"

namespace dancecraft::synth {

struct PresenceGateOptions {
  // false: the gate passes every hop's music type through unchanged.
  bool enabled = true;
  // Music starts when `start_hops` of the last `start_window` hops heard it, or on one hop
  // whose probability of music (1 - p(none)) reaches `sure_music`.
  int start_hops = 2;
  int start_window = 3;
  float sure_music = 0.9f;
  // Music stops after `stop_hops` hops in a row without it (0.9 s), or `silence_hops` in a
  // row of silence proper (NoneReason::kSilence: the sound itself stopped).
  int stop_hops = 3;
  int silence_hops = 2;
  // Hops a state holds before the gate may change it again (7 hops: 2.1 s).
  int dwell_hops = 7;
};

class PresenceGate {
 public:
  explicit PresenceGate(PresenceGateOptions options = {}) : options_(options) {}

  // Takes one hop's descriptor and returns it as the dancer should read it: while the gate
  // holds music, a hop that heard none keeps the last music type and its probabilities; while
  // it holds none, a hop that heard music reads as none (reason kNoise unless it was
  // silence). Everything else (tempo, beats, energy, genre, cut) is passed through.
  analysis::Descriptor apply(const analysis::Descriptor& d);

  bool music() const { return music_; }
  // Hops since the gated state last changed (or since the gate was made).
  int hops_in_state() const { return hops_in_state_; }
  // Gated changes of state so far.
  int changes() const { return changes_; }

 private:
  PresenceGateOptions options_;
  bool music_ = false;
  int hops_in_state_ = 0;
  int changes_ = 0;
  int none_run_ = 0;          // hops in a row without music
  int silence_run_ = 0;       // hops in a row of silence proper
  std::uint32_t recent_ = 0;  // bit i: the hop i hops ago heard music
  analysis::MusicType last_music_type_ = analysis::MusicType::kFast;
  std::array<float, 3> last_music_probability_{0, 0, 1};
};

}  // namespace dancecraft::synth
