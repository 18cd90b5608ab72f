#pragma once
// Small canonical clips built in the tests.
#include <cmath>
#include <string>

#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/library.hpp"

namespace dancecraft::synth::test {

// Arms flapping with `period_s` (two pauses a period) at `amplitude` radians, standing; or
// walking forward at `travel` m/s.
inline motion::Motion flapping(float period_s, float seconds, float amplitude = 0.8f,
                               float travel = 0.0f) {
  const int frames = static_cast<int>(seconds * 30.0f);
  motion::Motion m = motion::Motion::with_size(frames, motion::canonical::kJointCount, 30.0f);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < m.num_joints; ++j) m.rotation(f, j) = Quat::Identity();
    const float t = f / 30.0f;
    const float a = period_s > 0 ? amplitude * std::sin(2.0f * kPi * t / period_s) : 0.0f;
    m.rotation(f, motion::canonical::kLeftUpperArm) = Quat(Eigen::AngleAxisf(a, Vec3::UnitZ()));
    m.rotation(f, motion::canonical::kRightUpperArm) = Quat(Eigen::AngleAxisf(-a, Vec3::UnitZ()));
    m.root_translation[static_cast<std::size_t>(f)] = Vec3(0, 0.95f, travel * t);
  }
  return m;
}

inline motion::LibraryClip clip(std::string name, motion::ClipKind kind, std::string style,
                                motion::Motion m) {
  motion::LibraryClip c;
  c.info.name = std::move(name);
  c.info.kind = kind;
  c.info.style = std::move(style);
  c.motion = std::move(m);
  return c;
}

}  // namespace dancecraft::synth::test
