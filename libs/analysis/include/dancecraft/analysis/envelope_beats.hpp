#pragma once
// Beats of a recording known only by its onset-strength envelope (the Dance-with-Melody
// sequences), by Ellis' dynamic-programming beat tracker (Ellis 2007, "Beat tracking by
// dynamic programming"; the algorithm of librosa.beat.beat_track): each beat is rewarded for
// onset strength where it falls and penalised by tightness * log(interval / period)^2 for
// straying from the tempo.
#include <span>
#include <vector>

namespace dancecraft::analysis {

struct EnvelopeBeatOptions {
  double tightness = 100.0;  // librosa's default
};

// Beat frames (indices into `envelope`), ascending, for a tempo already known (e.g. from
// envelope_tempo). Empty when the envelope is silent or too short for two beats.
std::vector<int> envelope_beats(std::span<const float> envelope, double fps, double bpm,
                                const EnvelopeBeatOptions& options = {});

}  // namespace dancecraft::analysis
