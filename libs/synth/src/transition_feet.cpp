#include "dancecraft/synth/transition_feet.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/foot_lock.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::synth {

namespace canon = motion::canonical;

namespace {

float horizontal(const Vec3& a, const Vec3& b) { return std::hypot(a.x() - b.x(), a.z() - b.z()); }

// Sets goal k to `pin` at weight w unless a stronger goal is there already; y stays the gap's.
void offer(std::vector<motion::FootGoal>& goals, int k, const Vec3& pin, float w, float free_y) {
  if (k < 0 || k >= static_cast<int>(goals.size()) ||
      w <= goals[static_cast<std::size_t>(k)].weight)
    return;
  goals[static_cast<std::size_t>(k)] = {Vec3(pin.x(), free_y, pin.z()), w};
}

}  // namespace

void plant_transition_feet(const motion::Motion& past, motion::Motion& gap,
                           const motion::Motion& target, const TransitionFeetOptions& o) {
  constexpr int J = canon::kJointCount;
  if (past.num_joints != J || gap.num_joints != J || target.num_joints != J ||
      past.num_frames < 2 || target.num_frames < 2 || gap.num_frames < 1)
    fail("transition feet", "needs canonical past, gap and target (2+ frames around the gap)");
  const auto& sk = canon::skeleton();
  const int n = gap.num_frames;
  const motion::Motion before = past.slice(past.num_frames - 2, past.num_frames);
  const motion::Motion after = target.slice(0, 2);
  const std::vector<Vec3> pb = motion::joint_positions(sk, before),
                          pa = motion::joint_positions(sk, after);
  const std::vector<Vec3> pg = motion::joint_positions(sk, gap);
  const auto at = [](const std::vector<Vec3>& p, int f, int j) {
    return p[static_cast<std::size_t>(f) * J + j];
  };
  // The floor: the lowest toe in the two frames either side of the gap. (The lowest over all
  // 130 frames around it was tried: far fewer feet counted as down, and skating near seams
  // rose from 6.1x to 15.4x the mocap's. A jump into a jump can put this floor in the air.)
  float floor = 1e9f;
  for (int toes : {canon::kLeftToes, canon::kRightToes})
    for (int f = 0; f < 2; ++f) floor = std::min({floor, at(pb, f, toes).y(), at(pa, f, toes).y()});
  std::vector<motion::FootGoal> goals[2] = {
      std::vector<motion::FootGoal>(static_cast<std::size_t>(n)),
      std::vector<motion::FootGoal>(static_cast<std::size_t>(n))};
  const int fade = std::max(1, o.blend_frames);
  for (int side = 0; side < 2; ++side) {
    const int toes = side == 0 ? canon::kLeftToes : canon::kRightToes;
    const Vec3 left_at = at(pb, 1, toes), joins_at = at(pa, 0, toes);
    const bool past_planted = left_at.y() < floor + o.height_m &&
                              horizontal(left_at, at(pb, 0, toes)) < o.planted_speed_m;
    const bool target_planted = joins_at.y() < floor + o.height_m &&
                                horizontal(joins_at, at(pa, 1, toes)) < o.planted_speed_m;
    auto& g = goals[side];
    const auto y = [&](int k) { return at(pg, std::clamp(k, 0, n - 1), toes).y(); };
    // Holds a pin over [f, e) at full weight, fading over `fade` frames on either side within
    // the gap. The gap's first frame is pinned only to where the past left the foot, and its
    // last only to where the target needs it (`keep_start`, `keep_end`): otherwise the pin
    // starts (ends) fade + 1 frames in, so the seams stay as blended onto the past and target.
    // `pin(b)`: the pin, given the first frame held.
    const auto place = [&](int f, int e, bool keep_start, bool keep_end, const auto& pin) {
      const int b = f == 0 && !keep_start ? fade + 1 : f,
                c = e == n && !keep_end ? n - fade - 1 : e;
      if (c - b < 1) return;
      const Vec3 p = pin(b);
      for (int k = b; k < c; ++k) offer(g, k, p, 1.0f, y(k));
      for (int d = 1; d <= fade; ++d) {
        const float w = 1.0f - static_cast<float>(d) / static_cast<float>(fade + 1);
        offer(g, b - d, p, w, y(b - d));
        offer(g, c - 1 + d, p, w, y(c - 1 + d));
      }
    };
    const auto past_pin = [&](int) { return left_at; };
    const auto target_pin = [&](int) { return joins_at; };
    for (int f = 0; f < n;) {
      if (!(at(pg, f, toes).y() < floor + o.height_m)) {
        ++f;
        continue;
      }
      int e = f;
      while (e < n && at(pg, e, toes).y() < floor + o.height_m) ++e;
      const bool from_past = f == 0 && past_planted, to_target = e == n && target_planted;
      if (from_past && to_target && horizontal(left_at, joins_at) < o.same_pin_m) {
        // One plant through the whole gap: drift from where it was to where it must be.
        for (int k = 0; k < n; ++k) {
          const float t = n > 1 ? static_cast<float>(k) / static_cast<float>(n - 1) : 0.0f;
          offer(g, k, left_at + t * (joins_at - left_at), 1.0f, y(k));
        }
      } else if (from_past && to_target) {
        // Two plants: the past's, then the target's; the foot moves in between, unpinned.
        place(0, n / 2 - fade - 1, true, false, past_pin);
        place(n / 2 + fade + 1, n, false, true, target_pin);
      } else if (from_past) {
        place(f, e, true, false, past_pin);
      } else if (to_target) {
        place(f, e, false, true, target_pin);
      } else if (e - f >= 3) {
        // Touches down in the gap: stays where it lands.
        place(f, e, false, false, [&](int b) { return at(pg, b, toes); });
      }
      f = e;
    }
  }
  motion::pin_feet(sk, gap, goals[0], goals[1]);
}

}  // namespace dancecraft::synth
