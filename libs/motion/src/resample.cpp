#include "dancecraft/motion/resample.hpp"

#include <cmath>

#include "dancecraft/core/error.hpp"

namespace dancecraft::motion {

Motion resample(const Motion& in, float fps) {
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail("resample", "target frame rate must be positive");
  if (in.num_frames == 0) return Motion::with_size(0, in.num_joints, fps);
  // Frames at k / fps; the small epsilon keeps the last source frame when the rates divide.
  const double duration = static_cast<double>(in.num_frames - 1) / in.fps;
  const int frames = static_cast<int>(std::floor(duration * fps + 1e-6)) + 1;
  Motion out = Motion::with_size(frames, in.num_joints, fps);
  const bool per_joint = !in.joint_translation.empty();
  if (per_joint) out.joint_translation.resize(static_cast<std::size_t>(frames) * in.num_joints);
  const int J = in.num_joints;
  for (int k = 0; k < frames; ++k) {
    const double u = static_cast<double>(k) / fps * in.fps;
    const int a = std::min(static_cast<int>(std::floor(u)), in.num_frames - 1);
    const int b = std::min(a + 1, in.num_frames - 1);
    const float t = static_cast<float>(u - a);
    for (int j = 0; j < J; ++j)
      out.rotation(k, j) = in.rotation(a, j).slerp(t, in.rotation(b, j)).normalized();
    out.root_translation[k] = (1 - t) * in.root_translation[a] + t * in.root_translation[b];
    if (per_joint)
      for (int j = 0; j < J; ++j)
        out.joint_translation[static_cast<std::size_t>(k) * J + j] =
            (1 - t) * in.joint_translation[static_cast<std::size_t>(a) * J + j] +
            t * in.joint_translation[static_cast<std::size_t>(b) * J + j];
  }
  return out;
}

}  // namespace dancecraft::motion
