#include "dancecraft/inbetween/window.hpp"

#include <cmath>
#include <string>

#include "dancecraft/core/error.hpp"

namespace dancecraft::inbetween {

std::vector<int> window_starts(int num_frames, int length, int stride) {
  std::vector<int> starts;
  if (length <= 0 || stride <= 0) return starts;
  for (int i = 0; i + length < num_frames; i += stride) starts.push_back(i);
  return starts;
}

Vec3 facing_direction(const Quat& hips_rotation) {
  Vec3 forward = hips_rotation * Vec3::UnitZ();
  forward.y() = 0.0f;
  const float norm = forward.norm();
  return norm > 1e-6f ? Vec3(forward / norm) : Vec3(Vec3::UnitZ());
}

void apply_yaw_shift(motion::Motion& m, const Quat& yaw, const Vec3& centre) {
  for (int f = 0; f < m.num_frames; ++f) {
    const auto u = static_cast<std::size_t>(f);
    m.root_translation[u] = yaw * (m.root_translation[u] - centre);
    m.rotation(f, 0) = (yaw * m.rotation(f, 0)).normalized();
  }
}

motion::Motion canonical_window(const motion::Motion& clip, int begin, int length,
                                int facing_frame) {
  if (begin < 0 || length <= 0 || begin + length > clip.num_frames || facing_frame < 0 ||
      facing_frame >= length)
    fail("canonical_window", "frames [" + std::to_string(begin) + ", " +
                                 std::to_string(begin + length) + ") facing " +
                                 std::to_string(facing_frame) + " do not fit a clip of " +
                                 std::to_string(clip.num_frames) + " frames");
  motion::Motion w = clip.slice(begin, begin + length);
  // As LAFAN1's BVH reader (remove_quat_discontinuities): each joint's quaternion keeps the
  // hemisphere of the frame before, so that the sign-sensitive L2Q and NPSS and any
  // interpolation see one continuous curve per joint.
  for (int f = 1; f < length; ++f)
    for (int j = 0; j < w.num_joints; ++j)
      w.rotation(f, j) = same_hemisphere(w.rotation(f - 1, j), w.rotation(f, j));
  // Centre: the mean root XZ over the whole window (height is kept).
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : w.root_translation) centre += p;
  centre /= static_cast<float>(length);
  centre.y() = 0.0f;
  // Turn: the yaw taking the facing at `facing_frame` onto +X.
  const Vec3 facing = facing_direction(w.rotation(facing_frame, 0));
  // R_y(theta) maps (cos phi, 0, sin phi) to (cos(phi - theta), 0, sin(phi - theta)), so
  // theta = phi = atan2(z, x) turns the facing onto +X, about Y only.
  const float angle = std::atan2(facing.z(), facing.x());
  apply_yaw_shift(w, Quat(Eigen::AngleAxisf(angle, Vec3::UnitY())), centre);
  return w;
}

}  // namespace dancecraft::inbetween
