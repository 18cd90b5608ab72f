#pragma once
// A clip: per-frame local joint rotations plus the root's translation, at a fixed rate.
// Arrays are flat and frame-major ([frame * joints + joint]) so a frame is one contiguous span.
#include <span>
#include <string_view>
#include <vector>

#include "dancecraft/core/math.hpp"

namespace dancecraft::motion {

struct Motion {
  float fps = 30.0f;
  int num_frames = 0;
  int num_joints = 0;
  std::vector<Quat> rotations;         // local rotation of each joint, frames x joints
  std::vector<Vec3> root_translation;  // local translation of joint 0, one per frame
  // Optional per-joint local translations (frames x joints), for sources whose every joint
  // has position channels (Bandai). Empty: joints other than the root use rest offsets.
  std::vector<Vec3> joint_translation;

  static Motion with_size(int frames, int joints, float fps);

  float duration_s() const { return num_frames > 0 ? (num_frames - 1) / fps : 0.0f; }
  std::span<Quat> frame(int f) {
    return {rotations.data() + static_cast<std::size_t>(f) * num_joints,
            static_cast<std::size_t>(num_joints)};
  }
  std::span<const Quat> frame(int f) const {
    return {rotations.data() + static_cast<std::size_t>(f) * num_joints,
            static_cast<std::size_t>(num_joints)};
  }
  Quat& rotation(int f, int j) { return rotations[static_cast<std::size_t>(f) * num_joints + j]; }
  const Quat& rotation(int f, int j) const {
    return rotations[static_cast<std::size_t>(f) * num_joints + j];
  }
  // Frames [begin, end) as a new clip.
  Motion slice(int begin, int end) const;
  // Throws Error naming `source` if sizes disagree or any value is not finite.
  void validate(std::string_view source) const;
};

}  // namespace dancecraft::motion
