#pragma once
// Left/right mirroring of canonical motion about the character's sagittal (YZ) plane.
#include "dancecraft/motion/motion.hpp"

namespace dancecraft::motion {

// Swaps left and right joints and reflects every rotation and the root path across x = 0.
Motion mirror_canonical(const Motion& motion);

}  // namespace dancecraft::motion
