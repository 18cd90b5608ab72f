#pragma once
// Seam blending: a generated transition, corrected so that it leaves the past and joins the
// target with the pose and velocity each of them has there. Whatever makes the in-between
// (the network or SLERP), its first frame rarely continues the past's motion exactly, nor
// does its last lead into the target's first frame; each such mismatch is a jolt at a seam.
//
// For every joint's rotation (as a rotation vector of the difference) and the root's
// position, the offset that would make the seam smooth (the frame predicted from the other
// side's velocity, minus the generated one; and the difference of velocities) is added at
// the seam and eased out over `frames` frames with a cubic Hermite curve that reaches zero
// with zero slope, so the correction itself adds no kink (an offset blend, as in
// inertialization).
#include "dancecraft/motion/motion.hpp"

namespace dancecraft::inbetween {

struct SeamBlendOptions {
  int frames = 10;  // over how many frames each seam's correction fades (2 to half the gap)
};

// `past` and `target`: at least 2 frames each, with the gap's joints; `gap` is corrected in
// place. Throws Error when the sizes disagree.
void blend_seams(const motion::Motion& past, motion::Motion& gap, const motion::Motion& target,
                 SeamBlendOptions options = {});

}  // namespace dancecraft::inbetween
