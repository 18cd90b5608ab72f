#pragma once
// The LAFAN1 benchmark's two baselines.
#include "dancecraft/inbetween/inbetweener.hpp"

namespace dancecraft::inbetween {

// Holds the last known past frame (frame past - 1) through the gap.
class ZeroVelocity final : public Inbetweener {
 public:
  std::string name() const override { return "zero-velocity"; }
  void fill(motion::Motion& window, int past, int count) const override;
};

// LERP of the root translation and SLERP of every local rotation between the last past
// frame (past - 1) and the first future frame (past + count), at t = (i + 1) / (count + 1).
class Interpolation final : public Inbetweener {
 public:
  std::string name() const override { return "interpolation"; }
  void fill(motion::Motion& window, int past, int count) const override;
};

}  // namespace dancecraft::inbetween
