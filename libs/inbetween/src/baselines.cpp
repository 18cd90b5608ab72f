#include "dancecraft/inbetween/baselines.hpp"

#include <cassert>

namespace dancecraft::inbetween {

void ZeroVelocity::fill(motion::Motion& window, int past, int count) const {
  assert(past >= 1 && past + count <= window.num_frames);
  const int J = window.num_joints;
  const auto held = static_cast<std::size_t>(past - 1);
  for (int f = past; f < past + count; ++f) {
    for (int j = 0; j < J; ++j) window.rotation(f, j) = window.rotation(past - 1, j);
    window.root_translation[static_cast<std::size_t>(f)] = window.root_translation[held];
  }
}

void Interpolation::fill(motion::Motion& window, int past, int count) const {
  assert(past >= 1 && past + count < window.num_frames);
  const int J = window.num_joints;
  const int a = past - 1;
  const int b = past + count;
  const Vec3 root_a = window.root_translation[static_cast<std::size_t>(a)];
  const Vec3 root_b = window.root_translation[static_cast<std::size_t>(b)];
  for (int i = 0; i < count; ++i) {
    const float t = static_cast<float>(i + 1) / static_cast<float>(count + 1);
    const int f = past + i;
    // Eigen's slerp takes the shorter arc, as LAFAN1's quat_slerp does.
    for (int j = 0; j < J; ++j)
      window.rotation(f, j) = window.rotation(a, j).slerp(t, window.rotation(b, j)).normalized();
    window.root_translation[static_cast<std::size_t>(f)] = root_a + t * (root_b - root_a);
  }
}

}  // namespace dancecraft::inbetween
