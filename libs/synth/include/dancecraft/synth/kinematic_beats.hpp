#pragma once
// Kinematic beats: the moments a dancer's motion pauses, the local minima of the mean joint
// speed (Kim et al. 2003; the definition AIST++ and Bailando use for the beat-align score).
// A dance's motion tempo is the period of its speed curve.
#include <span>
#include <vector>

#include "dancecraft/motion/motion.hpp"

namespace dancecraft::synth {

// Mean over the canonical joints of each joint's speed (m/s) at every frame; frame 0 takes
// frame 1's value so the curve has one value per frame.
enum class SpeedFrame {
  kWorld,  // joint positions as they are (AIST++ and Bailando)
  kBody,   // relative to the hips' position: a ballroom couple's travel does not hide steps
};
std::vector<float> kinetic_speed(const motion::Motion& m, SpeedFrame frame = SpeedFrame::kWorld);

// scipy.ndimage.gaussian_filter1d: a Gaussian of `sigma` samples truncated at 4 sigma, edges
// reflected (d c b a | a b c d | d c b a).
std::vector<float> gaussian_smooth(std::span<const float> x, float sigma);

// The sigma AIST++ uses, 5 frames at 60 fps, as seconds.
inline constexpr float kBeatSmoothingSeconds = 5.0f / 60.0f;

// Frames that are strict local minima of the smoothed speed (scipy's argrelextrema with
// np.less, order 1): x[i] < x[i - 1] and x[i] < x[i + 1].
std::vector<int> local_minima(std::span<const float> x);

// kinetic_speed, smoothed, then local_minima.
std::vector<int> kinematic_beats(const motion::Motion& m);

struct MotionTempo {
  float bpm = 0;       // 0: no periodicity found
  float strength = 0;  // normalised autocorrelation at the period, in [-1, 1]
};

// The tempo of a speed curve: among the peaks of its normalised autocorrelation at periods
// between 60/max_bpm and 60/min_bpm seconds, the shortest within 15 % of the highest (the
// multiples of a period peak about as high). One beat is one pause of the body, so a
// dancer stepping on every beat of 120 BPM music gives 120.
MotionTempo motion_tempo(std::span<const float> speed, float fps, float min_bpm = 25.0f,
                         float max_bpm = 200.0f);

}  // namespace dancecraft::synth
