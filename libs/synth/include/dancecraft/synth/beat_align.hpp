#pragma once
// The beat-align score (BAS) of AIST++ (Li et al. 2021) as Bailando computes it: for every
// music beat, exp(-d^2 / (2 sigma^2)) with d the distance to the nearest kinematic beat,
// averaged over the music beats. 1 when every music beat has a motion beat on it.
#include <span>

namespace dancecraft::synth {

// AIST++'s sigma: 3 frames at its 60 fps (sigma^2 = 9 frames^2), as seconds.
inline constexpr double kBeatAlignSigmaSeconds = 3.0 / 60.0;

// Beat times in seconds, each list in any order. 0 when either list is empty.
double beat_align_score(std::span<const double> music_beats_s,
                        std::span<const double> motion_beats_s,
                        double sigma_s = kBeatAlignSigmaSeconds);

}  // namespace dancecraft::synth
