#pragma once
// Windows cut from clips for the in-betweening benchmark and for training, prepared as the
// LAFAN1 protocol prepares them (Harvey et al. 2020, `extract.py`): centred on the mean root
// XZ over the window, then turned about Y so that the root at the last known past frame faces
// +X. Both steps are rigid, so the metrics compare motions in one frame of reference. As in
// LAFAN1's reader, every joint's quaternions are made continuous in sign over the window.
#include <vector>

#include "dancecraft/motion/motion.hpp"

namespace dancecraft::inbetween {

// First frames of the windows of `length` frames every `stride` that a clip of `num_frames`
// holds. As in LAFAN1 (`while i + window < n`), a window must end before the last frame.
std::vector<int> window_starts(int num_frames, int length, int stride);

// The facing direction of a canonical pose: the hips' forward axis (+Z at rest) projected on
// the floor, unit length; +Z when the hips point straight up or down.
Vec3 facing_direction(const Quat& hips_rotation);

// Frames [begin, begin + length) of `clip` (canonical skeleton, root = joint 0), centred and
// turned so that the root at frame `facing_frame` (relative to begin) faces +X, each joint's
// quaternion in the hemisphere of the frame before. Throws Error
// if the range is outside the clip.
motion::Motion canonical_window(const motion::Motion& clip, int begin, int length,
                                int facing_frame);

// The same turn and shift applied in place to a whole motion: x' = yaw * (x - centre).
void apply_yaw_shift(motion::Motion& m, const Quat& yaw, const Vec3& centre);

}  // namespace dancecraft::inbetween
