#pragma once
// What the benchmark compares and the synthesizer calls: something that fills a gap in a
// window of motion given the frames before and after it.
#include <string>

#include "dancecraft/motion/motion.hpp"

namespace dancecraft::inbetween {

class Inbetweener {
 public:
  virtual ~Inbetweener() = default;
  virtual std::string name() const = 0;
  // `window` is on the canonical skeleton, prepared by canonical_window(). Frames [0, past)
  // and [past + count, num_frames) are known; the method overwrites the local rotations and
  // root translations of frames [past, past + count). Those frames hold NaN on entry when the
  // benchmark calls, so a method that reads the truth shows up as NaN in its scores.
  virtual void fill(motion::Motion& window, int past, int count) const = 0;
};

}  // namespace dancecraft::inbetween
