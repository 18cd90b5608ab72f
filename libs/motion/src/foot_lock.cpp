#include "dancecraft/motion/foot_lock.hpp"

#include <algorithm>
#include <cmath>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::motion {

using namespace canonical;

namespace {

std::vector<bool> contacts_of(const PoseTargets& pt, int toes, float floor,
                              const ContactOptions& o) {
  const int n = pt.num_frames;
  std::vector<bool> c(static_cast<std::size_t>(n), false);
  for (int f = 0; f < n; ++f) {
    const Vec3& p = pt.at(f, toes);
    const Vec3& q = pt.at(std::max(f - 1, 0), toes);
    const Vec3& r = pt.at(std::min(f + 1, n - 1), toes);
    const float speed = 0.5f * (std::hypot(r.x() - q.x(), r.z() - q.z()));
    c[static_cast<std::size_t>(f)] = p.y() < floor + o.height_m && speed < o.speed_m_per_frame;
  }
  // Drop runs that are too short to be a plant.
  for (int f = 0; f < n;) {
    if (!c[static_cast<std::size_t>(f)]) {
      ++f;
      continue;
    }
    int e = f;
    while (e < n && c[static_cast<std::size_t>(e)]) ++e;
    if (e - f < o.min_frames) std::fill(c.begin() + f, c.begin() + e, false);
    f = e;
  }
  return c;
}

// Two-bone IK on one leg: hips stay, the ankle goes to `ankle_goal`, the knee keeps its hinge
// axis, the foot keeps its world rotation.
void solve_leg(const Skeleton& sk, std::span<Quat> local, std::span<const Transform> world,
               int upper, const Vec3& ankle_goal) {
  const int lower = upper + 1, foot = upper + 2;
  const int parent = sk.parents[upper];
  const Vec3 hip = world[upper].translation;
  const float l1 = sk.offsets[lower].norm();
  const float l2 = sk.offsets[foot].norm();
  Vec3 to_goal = ankle_goal - hip;
  const float d = std::clamp(to_goal.norm(), std::abs(l1 - l2) + 1e-4f, l1 + l2 - 1e-4f);
  const Vec3 u = to_goal.norm() > 1e-9f ? Vec3(to_goal.normalized()) : Vec3(-Vec3::UnitY());
  // The knee's hinge axis is the upper leg's rest x axis, as the fit built it.
  Vec3 axis = world[upper].rotation * Vec3::UnitX();
  axis = (axis - axis.dot(u) * u);
  if (axis.norm() < 1e-6f) return;
  axis.normalize();
  const float cos_a = std::clamp((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1.0f, 1.0f);
  const Vec3 forward = u.cross(axis);  // the side the knee bends to
  const Vec3 knee = hip + l1 * (cos_a * u + std::sqrt(1 - cos_a * cos_a) * forward);
  const Vec3 ankle = hip + u * d;
  const Vec3 rest_dir = -Vec3::UnitY();  // canonical upper and lower legs point down at rest
  const Quat w_upper = align_two_axes(rest_dir, Vec3::UnitX(), knee - hip, axis);
  const Quat w_lower = align_two_axes(rest_dir, Vec3::UnitX(), ankle - knee, axis);
  local[upper] = (world[parent].rotation.conjugate() * w_upper).normalized();
  local[lower] = (w_upper.conjugate() * w_lower).normalized();
  local[foot] = (w_lower.conjugate() * world[foot].rotation).normalized();
}

}  // namespace

FootContacts detect_contacts(const PoseTargets& pt, const ContactOptions& o) {
  std::vector<float> lows(static_cast<std::size_t>(pt.num_frames));
  for (int f = 0; f < pt.num_frames; ++f)
    lows[static_cast<std::size_t>(f)] = std::min(pt.at(f, kLeftToes).y(), pt.at(f, kRightToes).y());
  float floor = 0;
  if (!lows.empty()) {
    auto k = lows.begin() + static_cast<std::ptrdiff_t>(lows.size() / 20);
    std::nth_element(lows.begin(), k, lows.end());
    floor = *k;
  }
  return {contacts_of(pt, kLeftToes, floor, o), contacts_of(pt, kRightToes, floor, o)};
}

void lock_feet(const Skeleton& sk, Motion& m, const FootContacts& c, const FootLockOptions& o) {
  if (m.num_joints != kJointCount) fail("foot lock", "motion is not on the canonical skeleton");
  if (c.left.size() != static_cast<std::size_t>(m.num_frames) || c.right.size() != c.left.size())
    fail("foot lock", "contact labels do not match the frame count");
  const int n = m.num_frames;
  const auto free_pos = joint_positions(sk, m);  // before any change
  auto at = [&](int f, int j) { return free_pos[static_cast<std::size_t>(f) * kJointCount + j]; };
  // Per foot and frame: where the toes should be, and how strongly (0 free .. 1 locked).
  using Goal = FootGoal;
  std::vector<Goal> goals[2] = {std::vector<Goal>(static_cast<std::size_t>(n)),
                                std::vector<Goal>(static_cast<std::size_t>(n))};
  for (int side = 0; side < 2; ++side) {
    const auto& con = side == 0 ? c.left : c.right;
    const int toes = side == 0 ? kLeftToes : kRightToes;
    auto& g = goals[side];
    for (int f = 0; f < n;) {
      if (!con[static_cast<std::size_t>(f)]) {
        ++f;
        continue;
      }
      int e = f;
      while (e < n && con[static_cast<std::size_t>(e)]) ++e;
      // Pin at the run's mean ball position on the floor plane.
      Vec3 pin = Vec3::Zero();
      for (int k = f; k < e; ++k) pin += at(k, toes);
      pin /= static_cast<float>(e - f);
      for (int k = std::max(0, f - o.blend_frames); k < std::min(n, e + o.blend_frames); ++k) {
        const int dist = k < f ? f - k : (k >= e ? k - e + 1 : 0);
        const float w = 1.0f - static_cast<float>(dist) / static_cast<float>(o.blend_frames + 1);
        if (w <= g[static_cast<std::size_t>(k)].weight) continue;
        g[static_cast<std::size_t>(k)] = {Vec3(pin.x(), at(k, toes).y(), pin.z()), w};
      }
      f = e;
    }
  }
  pin_feet(sk, m, goals[0], goals[1]);
}

void pin_feet(const Skeleton& sk, Motion& m, std::span<const FootGoal> left,
              std::span<const FootGoal> right) {
  if (m.num_joints != kJointCount) fail("foot pin", "motion is not on the canonical skeleton");
  const int n = m.num_frames;
  if (left.size() != static_cast<std::size_t>(n) || right.size() != left.size())
    fail("foot pin", "one goal per frame and foot expected");
  const std::span<const FootGoal> goals[2] = {left, right};
  std::vector<Transform> world(kJointCount);
  for (int f = 0; f < n; ++f) {
    for (int side = 0; side < 2; ++side) {
      const FootGoal& g = goals[side][static_cast<std::size_t>(f)];
      if (g.weight <= 0) continue;
      forward_kinematics(sk, m, f, world);
      const int upper = side == 0 ? kLeftUpperLeg : kRightUpperLeg;
      const int toes = upper + 3;
      const Vec3 free_toes = world[toes].translation;
      const Vec3 goal_toes = free_toes + g.weight * (g.toes - free_toes);
      // Move the ankle by what the ball must move; the foot keeps its orientation.
      solve_leg(sk, m.frame(f), world, upper,
                world[upper + 2].translation + (goal_toes - free_toes));
    }
  }
}

}  // namespace dancecraft::motion
