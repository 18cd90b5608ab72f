#include "dancecraft/motion/motion.hpp"

#include <cmath>
#include <string>

#include "dancecraft/core/error.hpp"

namespace dancecraft::motion {

Motion Motion::with_size(int frames, int joints, float fps) {
  Motion m;
  m.fps = fps;
  m.num_frames = frames;
  m.num_joints = joints;
  m.rotations.assign(static_cast<std::size_t>(frames) * joints, Quat::Identity());
  m.root_translation.assign(static_cast<std::size_t>(frames), Vec3::Zero());
  return m;
}

Motion Motion::slice(int begin, int end) const {
  Motion m = with_size(end - begin, num_joints, fps);
  const auto J = static_cast<std::size_t>(num_joints);
  std::copy(rotations.begin() + static_cast<std::ptrdiff_t>(begin * J),
            rotations.begin() + static_cast<std::ptrdiff_t>(end * J), m.rotations.begin());
  std::copy(root_translation.begin() + begin, root_translation.begin() + end,
            m.root_translation.begin());
  if (!joint_translation.empty())
    m.joint_translation.assign(joint_translation.begin() + static_cast<std::ptrdiff_t>(begin * J),
                               joint_translation.begin() + static_cast<std::ptrdiff_t>(end * J));
  return m;
}

void Motion::validate(std::string_view source) const {
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail(source, "frame rate must be positive");
  if (num_frames < 0 || num_joints <= 0) fail(source, "motion has no joints");
  const auto cells = static_cast<std::size_t>(num_frames) * static_cast<std::size_t>(num_joints);
  if (rotations.size() != cells || root_translation.size() != static_cast<std::size_t>(num_frames))
    fail(source, "motion arrays do not match its frame and joint counts");
  if (!joint_translation.empty() && joint_translation.size() != cells)
    fail(source, "per-joint translations do not match the frame and joint counts");
  for (std::size_t i = 0; i < rotations.size(); ++i)
    if (!rotations[i].coeffs().allFinite())
      fail(source, "non-finite rotation at frame " + std::to_string(i / num_joints));
  for (std::size_t i = 0; i < root_translation.size(); ++i)
    if (!root_translation[i].allFinite())
      fail(source, "non-finite root translation at frame " + std::to_string(i));
  for (std::size_t i = 0; i < joint_translation.size(); ++i)
    if (!joint_translation[i].allFinite())
      fail(source, "non-finite joint translation at frame " + std::to_string(i / num_joints));
}

}  // namespace dancecraft::motion
