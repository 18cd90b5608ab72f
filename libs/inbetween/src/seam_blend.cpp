#include "dancecraft/inbetween/seam_blend.hpp"

#include <algorithm>
#include <cmath>

#include "dancecraft/core/error.hpp"

namespace dancecraft::inbetween {

namespace {

// Rotation vector (axis x angle) of q, the short way round.
Vec3 log_map(Quat q) {
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Vec3 v = q.vec();
  const float s = v.norm();
  if (s < 1e-7f) return 2.0f * v;
  return v * (2.0f * std::atan2(s, q.w()) / s);
}

Quat exp_map(const Vec3& r) {
  const float angle = r.norm();
  if (angle < 1e-7f) return Quat(1.0f, 0.5f * r.x(), 0.5f * r.y(), 0.5f * r.z()).normalized();
  return Quat(Eigen::AngleAxisf(angle, r / angle));
}

// Hermite basis from (value x, slope v per frame) at distance 0 to (0, 0) at distance k.
float h00(float s) { return 2 * s * s * s - 3 * s * s + 1; }
float h10(float s) { return s * s * s - 2 * s * s + s; }

}  // namespace

void blend_seams(const motion::Motion& past, motion::Motion& gap, const motion::Motion& target,
                 SeamBlendOptions options) {
  const int n = gap.num_frames, joints = gap.num_joints;
  if (past.num_frames < 2 || target.num_frames < 2 || n < 4 || past.num_joints != joints ||
      target.num_joints != joints || gap.root_translation.size() != static_cast<std::size_t>(n))
    fail("seam blend", "needs 2+ past and target frames, 4+ gap frames, and the same joints");
  // One frame would put the whole offset on the seam frame alone: a jolt of its own.
  const int k = std::clamp(options.frames, 2, n / 2);
  // (The discrete slope at the seam is about 0.8 v: a curve made to hit x + v exactly at the
  // second frame bulges, and measured worse, bench_seams jerk 1.27x against 0.83x.)
  const int a = past.num_frames - 2, b = past.num_frames - 1, last = n - 1;
  for (int j = 0; j < joints; ++j) {
    // Start: the past's velocity continued one frame, against the gap's first frame.
    const Quat vp = (past.rotation(b, j) * past.rotation(a, j).inverse()).normalized();
    const Quat g0 = gap.rotation(0, j), g1 = gap.rotation(1, j);
    // The slope in offset space: the offset frame 1 would need to continue the past two
    // frames on, less frame 0's (right for rotations about any axes, not just one).
    const Vec3 x0 = log_map(vp * past.rotation(b, j) * g0.inverse());
    const Vec3 v0 = log_map(vp * vp * past.rotation(b, j) * g1.inverse()) - x0;
    // End: the target's velocity run backwards one frame, against the gap's last frame.
    const Quat vt = (target.rotation(1, j) * target.rotation(0, j).inverse()).normalized();
    const Quat ge = gap.rotation(last, j), gp = gap.rotation(last - 1, j);
    const Vec3 xe = log_map(vt.inverse() * target.rotation(0, j) * ge.inverse());
    const Vec3 ve =
        xe - log_map(vt.inverse() * vt.inverse() * target.rotation(0, j) * gp.inverse());
    for (int i = 0; i < n; ++i) {
      Vec3 offset = Vec3::Zero();
      if (i < k)
        offset += h00(static_cast<float>(i) / k) * x0 + h10(static_cast<float>(i) / k) * k * v0;
      if (last - i < k) {
        const float u = static_cast<float>(last - i) / k;
        offset += h00(u) * xe - h10(u) * k * ve;
      }
      if (offset.squaredNorm() > 0)
        gap.rotation(i, j) = (exp_map(offset) * gap.rotation(i, j)).normalized();
    }
  }
  // The root's position, the same way.
  const Vec3 pb = past.root_translation[static_cast<std::size_t>(b)];
  const Vec3 vp = pb - past.root_translation[static_cast<std::size_t>(a)];
  const Vec3 x0 = pb + vp - gap.root_translation[0];
  const Vec3 v0 = vp - (gap.root_translation[1] - gap.root_translation[0]);
  const Vec3 vt = target.root_translation[1] - target.root_translation[0];
  const Vec3 xe =
      target.root_translation[0] - vt - gap.root_translation[static_cast<std::size_t>(last)];
  const Vec3 ve = vt - (gap.root_translation[static_cast<std::size_t>(last)] -
                        gap.root_translation[static_cast<std::size_t>(last - 1)]);
  for (int i = 0; i < n; ++i) {
    Vec3& p = gap.root_translation[static_cast<std::size_t>(i)];
    if (i < k) p += h00(static_cast<float>(i) / k) * x0 + h10(static_cast<float>(i) / k) * k * v0;
    if (last - i < k) {
      const float u = static_cast<float>(last - i) / k;
      p += h00(u) * xe - h10(u) * k * ve;
    }
  }
}

}  // namespace dancecraft::inbetween
