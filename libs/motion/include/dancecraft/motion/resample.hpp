#pragma once
// Resampling a clip to another frame rate: SLERP for rotations, linear for translations.
#include "dancecraft/motion/motion.hpp"

namespace dancecraft::motion {

// Frames at t = k / fps for every t within the clip's duration.
Motion resample(const Motion& motion, float fps);

}  // namespace dancecraft::motion
