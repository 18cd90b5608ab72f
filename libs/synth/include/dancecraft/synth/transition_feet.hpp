#pragma once
// Planted feet through a transition. The transition network was trained without a contact
// term, and its in-between lets a foot on the floor slide (bench_seams, docs/synth.md "Seams
// and feet"). This pins each foot that is on the floor during the gap: where the
// past left it, when it was planted there as the gap began; where the target needs it, when
// it is planted there as the gap ends; and where it first touches down otherwise. The legs
// reach their pins with two-bone IK (motion/foot_lock.hpp), the feet keeping their world
// orientation; pins fade in and out over a few frames, inside the gap only, so the frames
// around it (already shown, or about to be) are untouched.
#include "dancecraft/motion/motion.hpp"

namespace dancecraft::synth {

struct TransitionFeetOptions {
  float height_m = 0.03f;  // toes within this of the floor around the transition: on it
  float planted_speed_m =
      0.015f;                // past's last / target's first frame: planted below this per frame
  int blend_frames = 4;      // a pin fades in and out over this many frames
  float same_pin_m = 0.05f;  // a foot planted through the whole gap may drift this far
};

// `past` and `target` on the canonical skeleton (at least 2 frames each); `gap` is changed in
// place. Throws Error for other skeletons or sizes.
void plant_transition_feet(const motion::Motion& past, motion::Motion& gap,
                           const motion::Motion& target, const TransitionFeetOptions& options = {});

}  // namespace dancecraft::synth
