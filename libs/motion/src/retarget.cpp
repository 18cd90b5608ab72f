#include "dancecraft/motion/retarget.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string_view>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "limb_plane.hpp"

namespace dancecraft::motion {

using namespace canonical;

namespace {

using detail::kBendFull;
using detail::smooth01;

Vec3 normalized_or(const Vec3& v, const Vec3& fallback) {
  const float n = v.norm();
  return n > 1e-9f ? Vec3(v / n) : fallback;
}

// Rest direction of each joint's bone, and the rest secondary axis that fixes its twist.
struct RestFrames {
  std::array<Vec3, kJointCount> primary;
  std::array<Vec3, kJointCount> secondary;
};

RestFrames rest_frames(const Skeleton& sk) {
  RestFrames r;
  for (int j = 0; j < kJointCount; ++j) {
    const int c = primary_child_target(j);
    const Vec3 off = c < kSiteBase ? sk.offsets[c] : sk.sites[c - kSiteBase].offset;
    r.primary[j] = normalized_or(off, Vec3::UnitY());
    r.secondary[j] = Vec3::UnitX();
  }
  // A bent elbow's plane normal, (upper arm) x (forearm), with the canonical elbow bending
  // forward (+Z): -Y on the left arm, +Y on the right. A knee bends backward: +X on both.
  for (int j : {kLeftUpperArm, kLeftLowerArm}) r.secondary[j] = -Vec3::UnitY();
  for (int j : {kRightUpperArm, kRightLowerArm}) r.secondary[j] = Vec3::UnitY();
  // A hand's roll is measured as the hinge axis it carries (twist_reference()): the forearm's.
  r.secondary[kLeftHand] = -Vec3::UnitY();
  r.secondary[kRightHand] = Vec3::UnitY();
  return r;
}

struct Limb {
  int upper, lower, end, toes;
  bool leg;
};
constexpr Limb kLimbs[] = {{kLeftUpperArm, kLeftLowerArm, kLeftHand, -1, false},
                           {kRightUpperArm, kRightLowerArm, kRightHand, -1, false},
                           {kLeftUpperLeg, kLeftLowerLeg, kLeftFoot, kLeftToes, true},
                           {kRightUpperLeg, kRightLowerLeg, kRightFoot, kRightToes, true}};

// Solves one frame's world rotations. `limb_secondary` carries each limb's twist axis from
// the previous frame, which is what a nearly straight limb falls back on.
void solve_frame(const PoseTargets& pt, int f, const RestFrames& rest,
                 std::array<Vec3, 4>& limb_secondary, bool first, bool carry_twist,
                 std::array<Quat, kJointCount>& world) {
  auto p = [&](int t) -> const Vec3& { return pt.at(f, t); };
  auto dir = [&](int j) { return Vec3(p(primary_child_target(j)) - p(j)); };
  auto swing = [&](int j, int parent) {
    const Vec3 from = world[parent] * rest.primary[j];
    world[j] =
        (shortest_arc(from.normalized(), normalized_or(dir(j), from)) * world[parent]).normalized();
  };
  // A twist bone points at its tip and, where the source gives its roll, rolls as the source's.
  auto twist_or_swing = [&](int b, int parent) {
    const int j = kTwistJoints[b];
    if (!carry_twist || !pt.has_twist(b)) return swing(j, parent);
    const Vec3 from = world[parent] * rest.primary[j];
    world[j] = align_two_axes(rest.primary[j], rest.secondary[j], normalized_or(dir(j), from),
                              pt.twist_at(f, b));
  };
  const Vec3 hip_line = p(kLeftUpperLeg) - p(kRightUpperLeg);
  // The shoulder joints hang off upperChest by fixed offsets, so their line is its twist.
  const Vec3 shoulder_line = p(kLeftShoulder) - p(kRightShoulder);
  world[kHips] = align_two_axes(rest.primary[kHips], rest.secondary[kHips], dir(kHips), hip_line);
  const float spine_t[] = {1.0f / 3, 2.0f / 3, 1.0f, 1.0f};
  int k = 0;
  for (int j : {kSpine, kChest, kUpperChest, kNeck}) {
    const float t = spine_t[k++];
    world[j] = align_two_axes(rest.primary[j], rest.secondary[j], dir(j),
                              (1 - t) * hip_line.normalized() + t * shoulder_line.normalized());
  }
  twist_or_swing(kTwistHead, kNeck);
  swing(kLeftShoulder, kUpperChest);
  swing(kRightShoulder, kUpperChest);
  for (int i = 0; i < 4; ++i) {
    const Limb& l = kLimbs[i];
    const int parent = skeleton().parents[l.upper];
    const Vec3 a = dir(l.upper);
    const Vec3 b = dir(l.lower);
    const Vec3 n = a.cross(b);
    const float bend = n.norm() / std::max(a.norm() * b.norm(), 1e-12f);
    Vec3 fallback = first ? Vec3(world[parent] * rest.secondary[l.upper]) : limb_secondary[i];
    if (l.leg) {
      // A straight leg takes its twist from the foot, which points forward when the knee's
      // axis points sideways: knee axis ~ -(shin x foot).
      const Vec3 foot = p(l.toes) - p(l.end);
      const Vec3 from_foot = -b.cross(foot);
      const float w_foot =
          smooth01(from_foot.norm() / std::max(b.norm() * foot.norm(), 1e-12f) / kBendFull);
      fallback = normalized_or(
          w_foot * normalized_or(from_foot, fallback) + (1 - w_foot) * fallback, fallback);
    }
    const float w = smooth01(bend / kBendFull);
    const Vec3 s = normalized_or(w * normalized_or(n, fallback) + (1 - w) * fallback, fallback);
    world[l.upper] = align_two_axes(rest.primary[l.upper], rest.secondary[l.upper], a, s);
    const Vec3 hinge = world[l.upper] * rest.secondary[l.upper];
    world[l.lower] = align_two_axes(rest.primary[l.lower], rest.secondary[l.lower], b, hinge);
    limb_secondary[i] = hinge;
    if (l.leg)
      swing(l.end, l.lower);
    else
      twist_or_swing(i == 0 ? kTwistLeftHand : kTwistRightHand, l.lower);
    if (l.toes >= 0) swing(l.toes, l.end);
  }
}

float median(std::vector<float> v) {
  if (v.empty()) return 0.0f;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

float percentile(std::vector<float> v, float q) {
  if (v.empty()) return 0.0f;
  const auto k = static_cast<std::size_t>(q * static_cast<float>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

float target_leg_length(const PoseTargets& pt) {
  std::vector<float> len;
  len.reserve(static_cast<std::size_t>(pt.num_frames) * 2);
  for (int f = 0; f < pt.num_frames; ++f)
    for (int up : {kLeftUpperLeg, kRightUpperLeg})
      len.push_back((pt.at(f, up + 1) - pt.at(f, up)).norm() +
                    (pt.at(f, up + 2) - pt.at(f, up + 1)).norm());
  return median(std::move(len));
}

// The lowest foot point of each frame.
std::vector<float> foot_lows(const Skeleton& sk, const Motion& m) {
  std::vector<float> lows(static_cast<std::size_t>(m.num_frames));
  std::vector<Transform> world(sk.size());
  std::vector<Vec3> sites(sk.sites.size());
  for (int f = 0; f < m.num_frames; ++f) {
    forward_kinematics(sk, m, f, world);
    site_positions(sk, world, sites);
    float lo = std::min({world[kLeftFoot].translation.y(), world[kRightFoot].translation.y(),
                         world[kLeftToes].translation.y(), world[kRightToes].translation.y()});
    lo = std::min({lo, sites[kLeftToesTip].y(), sites[kRightToesTip].y()});
    lows[static_cast<std::size_t>(f)] = lo;
  }
  return lows;
}

}  // namespace

Motion fit_to_targets(const PoseTargets& pt, const FitOptions& opt) {
  pt.validate("fit");
  const Skeleton& sk = opt.skeleton != nullptr ? *opt.skeleton : skeleton();
  if (sk.size() != kJointCount || sk.sites.size() != static_cast<std::size_t>(kSiteCount))
    fail("fit", "the fit skeleton must have the canonical joints and sites");
  const RestFrames rest = rest_frames(sk);
  Motion m = Motion::with_size(pt.num_frames, kJointCount, pt.fps);
  float scale = 1.0f;
  if (opt.scale_root_by_leg_length) {
    const float src = target_leg_length(pt);
    const float dst = sk.offsets[kLeftLowerLeg].norm() + sk.offsets[kLeftFoot].norm();
    if (src > 1e-6f) scale = dst / src;
  }
  std::array<Vec3, 4> limb_secondary{};
  std::array<Quat, kJointCount> world;
  for (int f = 0; f < pt.num_frames; ++f) {
    solve_frame(pt, f, rest, limb_secondary, f == 0, opt.carry_twist, world);
    for (int j = 0; j < kJointCount; ++j) {
      const int parent = sk.parents[j];
      Quat local = parent < 0 ? world[j] : Quat(world[parent].conjugate() * world[j]);
      // One hemisphere frame to frame, so later SLERP and learning see no sign flips.
      if (f > 0) local = same_hemisphere(m.rotation(f - 1, j), local);
      m.rotation(f, j) = local.normalized();
    }
    m.root_translation[f] = pt.at(f, kHips) * scale;
  }
  if (opt.ground_feet) {
    // The rest pose's lowest foot point is the floor contact; put the clip's low feet there.
    Motion rest_m = Motion::with_size(1, kJointCount, pt.fps);
    rest_m.root_translation[0] = sk.offsets[kHips];
    const float rest_low = foot_lows(sk, rest_m)[0];
    const float low = percentile(foot_lows(sk, m), 0.05f);
    for (Vec3& t : m.root_translation) t.y() += rest_low - low;
  }
  return m;
}

namespace {

// Nearest measured ancestor of a measured target, along the canonical hierarchy.
int measured_ancestor(const PoseTargets& pt, int t) {
  const Skeleton& sk = skeleton();
  int a = t < kSiteBase ? sk.parents[t] : sk.sites[t - kSiteBase].parent;
  while (a >= 0 && !pt.measured[a]) a = sk.parents[a];
  return a;
}

// The fitted motion's position of every target at frame f, into a buffer the caller reuses.
void fitted_targets(const Skeleton& sk, const Motion& m, int f, std::vector<Transform>& world,
                    std::vector<Vec3>& out) {
  forward_kinematics(sk, m, f, world);
  for (int j = 0; j < kJointCount; ++j) out[j] = world[j].translation;
  for (int s = 0; s < kSiteCount; ++s)
    out[kSiteBase + s] = world[sk.sites[s].parent] * sk.sites[s].offset;
}

// Mean of term(f, t, fitted) over every frame and measured target t > 0 for which it gives a
// value; the one loop both error measures share.
template <typename Term>
double mean_over_measured(const PoseTargets& pt, const Skeleton& sk, const Motion& m,
                          std::string_view what, int first_target, Term term) {
  if (m.num_frames != pt.num_frames) fail(what, "frame counts differ");
  double sum = 0;
  long n = 0;
  std::vector<Transform> world(sk.size());
  std::vector<Vec3> fit(kTargetCount);
  for (int f = 0; f < m.num_frames; ++f) {
    fitted_targets(sk, m, f, world, fit);
    for (int t = first_target; t < kTargetCount; ++t) {
      if (!pt.measured[t]) continue;
      const std::optional<double> v = term(f, t, fit);
      if (!v) continue;
      sum += *v;
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

}  // namespace

double bone_direction_error_deg(const PoseTargets& pt, const Skeleton& sk, const Motion& m) {
  return mean_over_measured(
      pt, sk, m, "bone direction error", 1,
      [&](int f, int t, const std::vector<Vec3>& fit) -> std::optional<double> {
        const int a = measured_ancestor(pt, t);
        if (a < 0) return std::nullopt;
        return angle_deg(pt.at(f, t) - pt.at(f, a), fit[t] - fit[a]);
      });
}

double joint_position_error_m(const PoseTargets& pt, const Skeleton& sk, const Motion& m) {
  return mean_over_measured(
      pt, sk, m, "joint position error", 0,
      [&](int f, int t, const std::vector<Vec3>& fit) -> std::optional<double> {
        return (pt.at(f, t) - fit[t]).norm();
      });
}

std::array<double, kTwistCount> twist_error_deg(const PoseTargets& pt, const Skeleton& sk,
                                                const Motion& m) {
  if (m.num_frames != pt.num_frames) fail("twist error", "frame counts differ");
  const RestFrames rest = rest_frames(sk);
  std::array<double, kTwistCount> sum{};
  std::vector<Transform> world(sk.size());
  for (int f = 0; f < m.num_frames; ++f) {
    forward_kinematics(sk, m, f, world);
    for (int b = 0; b < kTwistCount; ++b) {
      if (!pt.has_twist(b)) continue;
      const int j = kTwistJoints[b];
      const Vec3 bone = (world[j].rotation * rest.primary[j]).normalized();
      const Vec3 fitted = world[j].rotation * rest.secondary[j];
      const Vec3 source = pt.twist_at(f, b);
      sum[b] += angle_deg(fitted - fitted.dot(bone) * bone, source - source.dot(bone) * bone);
    }
  }
  std::array<double, kTwistCount> out{};
  for (int b = 0; b < kTwistCount; ++b) out[b] = pt.has_twist(b) ? sum[b] / m.num_frames : -1.0;
  return out;
}

FootSkate foot_skate(const std::vector<Vec3>& left, const std::vector<Vec3>& right,
                     float contact_height_m) {
  FootSkate out;
  if (left.size() < 2 || left.size() != right.size()) return out;
  std::vector<float> lows(left.size());
  for (std::size_t f = 0; f < left.size(); ++f) lows[f] = std::min(left[f].y(), right[f].y());
  const float floor = percentile(lows, 0.05f);
  double slide = 0;
  for (const auto* foot : {&left, &right}) {
    for (std::size_t f = 1; f < foot->size(); ++f) {
      const Vec3& a = (*foot)[f - 1];
      const Vec3& b = (*foot)[f];
      if (a.y() > floor + contact_height_m || b.y() > floor + contact_height_m) continue;
      slide += std::hypot(b.x() - a.x(), b.z() - a.z());
      ++out.contact_frames;
    }
  }
  out.mean_slide_cm = out.contact_frames > 0 ? 100.0 * slide / out.contact_frames : 0.0;
  return out;
}

FootSkate foot_skate(const PoseTargets& pt) {
  std::vector<Vec3> l(static_cast<std::size_t>(pt.num_frames)), r(l.size());
  for (int f = 0; f < pt.num_frames; ++f) {
    l[static_cast<std::size_t>(f)] = pt.at(f, kLeftToes);
    r[static_cast<std::size_t>(f)] = pt.at(f, kRightToes);
  }
  return foot_skate(l, r);
}

FootSkate foot_skate(const Skeleton& sk, const Motion& m) {
  const auto p = joint_positions(sk, m);
  std::vector<Vec3> l(static_cast<std::size_t>(m.num_frames)), r(l.size());
  for (int f = 0; f < m.num_frames; ++f) {
    l[static_cast<std::size_t>(f)] = p[static_cast<std::size_t>(f) * sk.size() + kLeftToes];
    r[static_cast<std::size_t>(f)] = p[static_cast<std::size_t>(f) * sk.size() + kRightToes];
  }
  return foot_skate(l, r);
}

}  // namespace dancecraft::motion
