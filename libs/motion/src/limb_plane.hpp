#pragma once
// How far a limb must bend before its plane, and so its twist, is trusted: shared by the
// solver (retarget.cpp) and the twist calibration (pose_targets.cpp), which must agree on it.
#include <algorithm>

namespace dancecraft::motion::detail {

// sin(~20 degrees): at or above, trust the limb plane.
inline constexpr float kBendFull = 0.35f;

// 0 below 0, 1 above 1, smooth between: blends the limb plane in as the bend grows.
inline float smooth01(float x) {
  x = std::clamp(x, 0.0f, 1.0f);
  return x * x * (3 - 2 * x);
}

}  // namespace dancecraft::motion::detail
