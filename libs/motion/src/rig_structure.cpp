#include "dancecraft/motion/rig_structure.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/humanoid_names.hpp"

// A port of web/src/rig-structure.js: the same steps in the same order (subtree walks,
// stable sorts and first-wins ties included), in double precision as JavaScript computes.

namespace dancecraft::motion {

using namespace canonical;

namespace {

using P = std::array<double, 3>;

P sub(const P& a, const P& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const P& a, const P& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
P cross(const P& a, const P& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const P& a) { return std::hypot(a[0], a[1], a[2]); }
P unit(const P& a) {
  const double n = norm(a);
  return n > 0 ? P{a[0] / n, a[1] / n, a[2] / n} : P{0, 0, 0};
}
double dist(const P& a, const P& b) { return norm(sub(a, b)); }
int sign(double v) { return v > 0 ? 1 : v < 0 ? -1 : 0; }

// A leg or spine chain reaches at least this share of the body's height away from the hips.
constexpr double kLimbReach = 0.15;
// An arm reaches at least this share of the height sideways from the spine.
constexpr double kArmReach = 0.12;
// An ankle stands at most this share of the leg's length above the floor (a knee, about half).
constexpr double kAnkleHeight = 0.2;
// Fingers: a wrist has at least this many children (UE4, Mixamo, Rigify hands).
constexpr std::size_t kFingers = 3;
// The elbow's place along shoulder-to-wrist, and the hand's length (wrist to the chain's tip)
// over shoulder-to-wrist, for the canonical arm (canonical.cpp: 0.28 + 0.25 m, a hand of
// about 0.18 m).
constexpr double kElbowAt = 0.53;
constexpr double kHandShare = 0.34;
// A bone from the wrist to the fingers' root shorter than this share of the fingers' length
// is a palm bone (VALID's FingerBase), not the hand.
constexpr double kPalmBone = 0.3;
// A collarbone's root lies less than this share as far out from the spine as the shoulder
// joint it carries (UE4 rigs: 0.13; Quaternius' monk: 0.39; a hand-written VRM: 0.5).
constexpr double kCollarbone = 0.55;

// The order mapRig's structure map holds its joints in (the order mapByStructure puts them),
// which is the order it fills the joints the names miss.
constexpr int kFillOrder[] = {
    kHips,          kSpine,         kChest,         kUpperChest,   kNeck,          kHead,
    kLeftUpperLeg,  kLeftLowerLeg,  kLeftFoot,      kLeftToes,     kRightUpperLeg, kRightLowerLeg,
    kRightFoot,     kRightToes,     kLeftShoulder,  kLeftUpperArm, kLeftLowerArm,  kLeftHand,
    kRightShoulder, kRightUpperArm, kRightLowerArm, kRightHand};

[[noreturn]] void refuse(std::string_view source, const std::string& why) {
  fail(source, "not a humanoid skeleton (" + why + ")");
}

struct Leg {
  int upper = -1, lower = -1, foot = -1, toes = -1;
};
struct Arm {
  int shoulder = -1, upper = -1, lower = -1, hand = -1;
};

// A leg's chain from the hip down to its lowest joint.
Leg map_leg(const std::vector<int>& path, const std::vector<P>& pos) {
  const auto at = [&](std::size_t k) -> const P& { return pos[static_cast<std::size_t>(path[k])]; };
  Leg out;
  out.upper = path[0];
  if (path.size() == 2) {
    out.lower = path[1];
    return out;
  }
  const double floor = at(path.size() - 1)[1];
  const double length = at(0)[1] - floor;
  // The ankle: walking up from the chain's end, past the toes. A joint is a toe when the joint
  // before it is down at the foot too, or when it runs more forward than down from it.
  std::size_t ankle = path.size() - 1;
  while (ankle > 1) {
    const P& a = at(ankle - 1);
    const P& b = at(ankle);
    const bool low = a[1] - floor < kAnkleHeight * length;
    if (low || std::hypot(b[0] - a[0], b[2] - a[2]) >= a[1] - b[1])
      --ankle;
    else
      break;
  }
  out.foot = path[ankle];
  if (ankle + 1 < path.size()) out.toes = path[ankle + 1];
  // The knee: of the joints between hip and ankle, the one nearest half way down.
  const double mid = (at(0)[1] + pos[static_cast<std::size_t>(out.foot)][1]) / 2;
  std::size_t knee = 0;  // none
  for (std::size_t k = 1; k < ankle; ++k)
    if (knee == 0 || std::abs(at(k)[1] - mid) < std::abs(at(knee)[1] - mid)) knee = k;
  if (knee == 0) {
    out.lower = out.foot;
    out.foot = out.toes;
    out.toes = -1;
  } else {
    out.lower = path[knee];
  }
  return out;
}

// An arm's chain from the spine out to its farthest joint, or nullopt when it is too short to
// be an arm. `lateral(i)`: joint i's distance from the spine along the body's left axis.
template <class Kids, class Lateral>
std::optional<Arm> map_arm(const std::vector<int>& path, const std::vector<P>& pos,
                           const Kids& kids, const Lateral& lateral) {
  if (path.size() < 3) return std::nullopt;
  const auto at = [&](std::size_t k) -> const P& { return pos[static_cast<std::size_t>(path[k])]; };
  std::vector<double> along{0.0};
  for (std::size_t k = 1; k < path.size(); ++k)
    along.push_back(along[k - 1] + dist(at(k), at(k - 1)));
  const double tip = along.back();
  // The wrist, where the fingers branch, if they do (not the chain's first two joints).
  std::ptrdiff_t wrist = -1;
  for (std::size_t k = 2; k < path.size() && wrist < 0; ++k)
    if (kids(path[k]).size() >= kFingers) wrist = static_cast<std::ptrdiff_t>(k);
  if (wrist >= 0) {
    const auto w = static_cast<std::size_t>(wrist);
    const double bone = along[w] - along[w - 1];
    const std::vector<int>& fingers = kids(path[w]);
    double reach = 0;
    for (const int c : fingers) reach += dist(pos[static_cast<std::size_t>(c)], at(w));
    reach /= static_cast<double>(fingers.size());
    const P& first = pos[static_cast<std::size_t>(fingers[0])];
    const bool one_point = std::all_of(fingers.begin(), fingers.end(), [&](int c) {
      return dist(pos[static_cast<std::size_t>(c)], first) < 0.1 * reach;
    });
    if (bone < kPalmBone * (tip - along[w]) && w >= 3) {
      --wrist;  // a short palm bone: its parent is the wrist
    } else if (reach > 0.5 * bone && one_point) {
      // The fingers all start at one point a forearm away: the branching bone is the forearm
      // and there is no hand bone (Quaternius' orc).
      return Arm{path[w - 2], path[w - 1], path[w], -1};
    }
  }
  // A first joint near the spine (at most about half as far out as the next) is a collarbone.
  const bool collarbone = lateral(path[0]) < kCollarbone * lateral(path[1]);
  double best = std::numeric_limits<double>::infinity();
  std::optional<Arm> out;
  const std::size_t h_from = wrist >= 0 ? static_cast<std::size_t>(wrist) : 2;
  const std::size_t h_to = wrist >= 0 ? static_cast<std::size_t>(wrist) + 1 : path.size();
  for (std::size_t h = h_from; h < h_to; ++h)
    for (std::size_t u = 0; u <= 1; ++u)
      for (std::size_t l = u + 1; l < h; ++l) {
        const double span = along[h] - along[u];
        if (!(span > 0)) continue;
        const double elbow = (along[l] - along[u]) / span, hand = (tip - along[h]) / span;
        const double cost = std::abs(elbow - kElbowAt) + 0.5 * std::abs(hand - kHandShare) +
                            (collarbone == (u == 0) ? 0.3 : 0);
        if (cost < best) {
          best = cost;
          out = Arm{u == 1 ? path[0] : -1, path[u], path[l], path[h]};
        }
      }
  return out;
}

}  // namespace

RigMap map_by_structure(std::span<const RigJoint> joints, std::string_view source) {
  if (joints.empty()) refuse(source, "no joints");
  if (joints.size() > kMaxStructureJoints)
    refuse(source, std::to_string(joints.size()) + " joints, more than " +
                       std::to_string(kMaxStructureJoints));
  const std::size_t n = joints.size();
  const int ni = static_cast<int>(n);
  std::vector<P> pos(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = joints[i].position;
    if (!p.allFinite()) refuse(source, "joint " + std::to_string(i) + " has no finite position");
    pos[i] = {p.x(), p.y(), p.z()};
  }
  const auto y = [&](int i) { return pos[static_cast<std::size_t>(i)][1]; };
  std::vector<int> parent(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int p = joints[i].parent;
    parent[i] = p >= 0 && p < ni ? p : -1;
  }
  const auto up = [&](int i) { return parent[static_cast<std::size_t>(i)]; };
  // A parent chain that loops (a hostile file) has no root: cut it.
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t steps = 0;
    for (int p = parent[i]; p >= 0; p = up(p))
      if (++steps > n) {
        parent[i] = -1;
        break;
      }
  }
  // Kept: joints whose subtree skins something (all of them when no weights are known).
  const bool any_weights =
      std::any_of(joints.begin(), joints.end(), [](const RigJoint& j) { return !j.weighted; });
  std::vector<char> keep(n, any_weights ? 0 : 1);
  if (any_weights)
    for (std::size_t i = 0; i < n; ++i)
      if (joints[i].weighted)
        for (int p = static_cast<int>(i); p >= 0 && !keep[static_cast<std::size_t>(p)]; p = up(p))
          keep[static_cast<std::size_t>(p)] = 1;
  const auto kept_joint = [&](int i) { return keep[static_cast<std::size_t>(i)] != 0; };
  std::vector<std::vector<int>> kid_list(n);
  for (std::size_t i = 0; i < n; ++i)
    if (parent[i] >= 0 && keep[i])
      kid_list[static_cast<std::size_t>(parent[i])].push_back(static_cast<int>(i));
  const auto kids = [&](int i) -> const std::vector<int>& {
    return kid_list[static_cast<std::size_t>(i)];
  };
  // Joint i and all below it, depth first (a stack: the last child first).
  const auto subtree = [&](int i) {
    std::vector<int> out, stack{i};
    while (!stack.empty()) {
      const int k = stack.back();
      stack.pop_back();
      out.push_back(k);
      for (const int c : kids(k)) stack.push_back(c);
    }
    return out;
  };
  std::vector<int> kept;
  for (int i = 0; i < ni; ++i)
    if (kept_joint(i)) kept.push_back(i);
  if (kept.size() < 8) refuse(source, std::to_string(kept.size()) + " skinning joints");
  double top = -std::numeric_limits<double>::infinity(),
         bottom = std::numeric_limits<double>::infinity();
  for (const int i : kept) top = std::max(top, y(i)), bottom = std::min(bottom, y(i));
  const double height = top - bottom;
  if (!(height > 0)) refuse(source, "no height");
  // Each kept joint's subtree size and lowest and highest joints, children before parents.
  std::vector<int> size(n, 1), low(n), high(n);
  for (int i = 0; i < ni; ++i)
    low[static_cast<std::size_t>(i)] = high[static_cast<std::size_t>(i)] = i;
  std::vector<int> order;
  for (const int r : kept)
    if (up(r) < 0 || !kept_joint(up(r))) {
      const std::vector<int> s = subtree(r);
      order.insert(order.end(), s.begin(), s.end());
    }
  for (auto o = order.rbegin(); o != order.rend(); ++o) {
    const int i = *o, p = up(i);
    if (p < 0 || !kept_joint(p)) continue;
    const auto pi = static_cast<std::size_t>(p), ii = static_cast<std::size_t>(i);
    size[pi] += size[ii];
    if (y(low[ii]) < y(low[pi])) low[pi] = low[ii];
    if (y(high[ii]) > y(high[pi])) high[pi] = high[ii];
  }
  const auto lowest = [&](int i) { return low[static_cast<std::size_t>(i)]; };
  const auto highest = [&](int i) { return high[static_cast<std::size_t>(i)]; };
  // The chain from `from` down to `to`, both included.
  const auto path_down = [&](int from, int to) {
    std::vector<int> p;
    for (int k = to; k >= 0; k = up(k)) {
      p.push_back(k);
      if (k == from) break;
    }
    std::reverse(p.begin(), p.end());
    return p;
  };

  // The hips: two chains down and one up, the two that reach lowest being the legs (a skirt's
  // bones stop short of the floor). Of the joints that qualify, the one with the most below it
  // (nearest the root) whose upward chain has the arms on it: hanging arms make a chest look
  // like hips too.
  // How far child c's subtree reaches sideways (on the floor plane) from c's parent; each
  // child is asked about once per candidate, so remembered.
  std::vector<double> sideways_of(n, -1.0);
  const auto sideways = [&](int c) {
    double& s = sideways_of[static_cast<std::size_t>(c)];
    if (s >= 0) return s;
    const P& at = pos[static_cast<std::size_t>(up(c))];
    s = 0;
    for (const int k : subtree(c)) {
      const P& q = pos[static_cast<std::size_t>(k)];
      s = std::max(s, std::hypot(q[0] - at[0], q[2] - at[2]));
    }
    return s;
  };
  struct Candidate {
    int hips;
    std::array<int, 2> legs;
    int up;
    int size;
  };
  std::vector<Candidate> candidates;
  for (const int i : kept) {
    std::vector<int> ups;
    for (const int c : kids(i))
      if (y(highest(c)) > y(i) + kLimbReach * height) ups.push_back(c);
    if (ups.empty()) continue;
    std::stable_sort(ups.begin(), ups.end(),
                     [&](int a, int b) { return y(highest(a)) > y(highest(b)); });
    std::vector<int> down;
    for (const int c : kids(i))
      if (c != ups[0] && y(lowest(c)) < y(i) - kLimbReach * height &&
          size[static_cast<std::size_t>(c)] >= 2)
        down.push_back(c);
    if (down.size() < 2) continue;
    std::stable_sort(down.begin(), down.end(),
                     [&](int a, int b) { return y(lowest(a)) < y(lowest(b)); });
    candidates.push_back({i, {down[0], down[1]}, ups[0], size[static_cast<std::size_t>(i)]});
  }
  if (candidates.empty()) refuse(source, "no joint with two legs below it and a spine above");
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.size > b.size; });
  const Candidate* found = nullptr;
  std::vector<int> spine_path;
  std::size_t branch = 0;
  std::array<int, 2> arms{};
  for (const Candidate& c : candidates) {
    // The spine: hips to the highest joint; the arms branch where two chains reach sideways.
    spine_path = path_down(c.up, highest(c.up));
    for (std::size_t s = 0; s < spine_path.size() && !found; ++s) {
      const int at = spine_path[s];
      const int next = s + 1 < spine_path.size() ? spine_path[s + 1] : -1;
      std::vector<int> lateral;
      for (const int k : kids(at))
        if (k != next && sideways(k) > kArmReach * height) lateral.push_back(k);
      if (lateral.size() < 2) continue;
      std::stable_sort(lateral.begin(), lateral.end(),
                       [&](int a, int b) { return sideways(a) > sideways(b); });
      found = &c;
      branch = s;
      arms = {lateral[0], lateral[1]};
    }
    if (found) break;
  }
  if (!found) refuse(source, "no two arms reaching out from a spine above two legs");
  const int hips = found->hips;

  RigMap out;
  out.bone.fill(-1);
  out.by = MappedBy::kStructure;
  const auto put = [&](int joint, int i) {
    if (i >= 0) out.bone[static_cast<std::size_t>(joint)] = i;
  };
  put(kHips, hips);
  // Spine joints up to the branch (inclusive), then the neck and head above it.
  const std::vector<int> torso(spine_path.begin(),
                               spine_path.begin() + static_cast<std::ptrdiff_t>(branch) + 1);
  if (torso.size() == 1) {
    put(kSpine, torso[0]);
  } else if (torso.size() == 2) {
    put(kSpine, torso[0]);
    put(kChest, torso[1]);
  } else {
    put(kSpine, torso[0]);
    put(kChest, torso[torso.size() - 2]);
    put(kUpperChest, torso[torso.size() - 1]);
  }
  const std::vector<int> above(spine_path.begin() + static_cast<std::ptrdiff_t>(branch) + 1,
                               spine_path.end());
  if (above.empty()) refuse(source, "nothing above the arms");
  // The head: above the neck, the first joint that branches (eyes, jaw, hair, an end bone);
  // with none, the top but for an end bone past a neck and a head.
  std::size_t head_at = above.size();
  for (std::size_t i = 1; i < above.size(); ++i)
    if (kids(above[i]).size() >= 2) {
      head_at = i;
      break;
    }
  if (head_at == above.size())
    head_at = above.size() >= 3 && kids(above.back()).empty() ? above.size() - 2 : above.size() - 1;
  if (head_at >= 1) put(kNeck, above[0]);
  put(kHead, above[head_at]);

  // Left and right: forward from the toes, else +Z; left = up x forward.
  // Each leg's chain runs to its toe: of the joints down at the floor, the one farthest along
  // the chain from the hip (a heel bone is shorter than the foot and toes).
  const auto chain_length = [&](int from, int to) {
    double l = 0;
    for (int k = to; k != from && k >= 0 && up(k) >= 0; k = up(k))
      l += dist(pos[static_cast<std::size_t>(k)], pos[static_cast<std::size_t>(up(k))]);
    return l;
  };
  const auto toe_of = [&](int c) {
    const double floor_y = y(lowest(c)), reach = y(c) - floor_y;
    int best = -1;
    double best_length = 0;
    for (const int k : subtree(c)) {
      if (!(y(k) - floor_y < kAnkleHeight * 0.5 * reach)) continue;
      const double l = chain_length(c, k);
      if (best < 0 || l > best_length) best = k, best_length = l;
    }
    // (web/src/rig-structure.js throws a TypeError here: reduce of an empty list)
    if (best < 0) refuse(source, "a leg with no joint down at the floor");
    return best;
  };
  const std::array<std::vector<int>, 2> leg_paths = {
      path_down(found->legs[0], toe_of(found->legs[0])),
      path_down(found->legs[1], toe_of(found->legs[1]))};
  const std::array<Leg, 2> leg_joints = {map_leg(leg_paths[0], pos), map_leg(leg_paths[1], pos)};
  P forward{0, 0, 0};
  for (const Leg& l : leg_joints)
    if (l.toes >= 0) {
      P d = sub(pos[static_cast<std::size_t>(l.toes)], pos[static_cast<std::size_t>(l.foot)]);
      d[1] = 0;
      for (std::size_t k = 0; k < 3; ++k) forward[k] += d[k];
    }
  forward = norm(forward) > 1e-6 * height ? unit(forward) : P{0, 0, 1};
  const P up_dir = unit(
      sub(pos[static_cast<std::size_t>(spine_path.back())], pos[static_cast<std::size_t>(hips)]));
  const P left = unit(cross(up_dir, forward));
  const auto side_of = [&](int i) {
    return dot(sub(pos[static_cast<std::size_t>(i)], pos[static_cast<std::size_t>(hips)]), left);
  };
  // {left, right} of a pair of limbs, each placed by its `end` joint.
  const auto sides = [&](int end_a, int end_b) {
    const double sa = side_of(end_a), sb = side_of(end_b);
    if (sign(sa) == sign(sb) || sa == sb) refuse(source, "both limbs of a pair on one side");
    return sa > sb ? std::array<int, 2>{0, 1} : std::array<int, 2>{1, 0};
  };
  const std::array<int, 2> leg_sides = sides(leg_paths[0].back(), leg_paths[1].back());
  const struct {
    int upper, lower, foot, toes;
  } leg_slots[2] = {{kLeftUpperLeg, kLeftLowerLeg, kLeftFoot, kLeftToes},
                    {kRightUpperLeg, kRightLowerLeg, kRightFoot, kRightToes}};
  for (std::size_t s = 0; s < 2; ++s) {
    const Leg& l = leg_joints[static_cast<std::size_t>(leg_sides[s])];
    put(leg_slots[s].upper, l.upper);
    put(leg_slots[s].lower, l.lower);
    put(leg_slots[s].foot, l.foot);
    put(leg_slots[s].toes, l.toes);
  }
  const int at = spine_path[branch];
  const P& at_pos = pos[static_cast<std::size_t>(at)];
  std::array<std::vector<int>, 2> arm_paths;
  for (std::size_t k = 0; k < 2; ++k) {
    const std::vector<int> s = subtree(arms[k]);
    int far = s[0];
    for (const int b : s)
      if (dist(pos[static_cast<std::size_t>(b)], at_pos) >
          dist(pos[static_cast<std::size_t>(far)], at_pos))
        far = b;
    arm_paths[k] = path_down(arms[k], far);
  }
  const std::array<int, 2> arm_sides = sides(arm_paths[0].back(), arm_paths[1].back());
  const auto lateral = [&](int i) {
    return std::abs(dot(sub(pos[static_cast<std::size_t>(i)], at_pos), left));
  };
  const struct {
    const char* side;
    int shoulder, upper, lower, hand;
  } arm_slots[2] = {{"left", kLeftShoulder, kLeftUpperArm, kLeftLowerArm, kLeftHand},
                    {"right", kRightShoulder, kRightUpperArm, kRightLowerArm, kRightHand}};
  for (std::size_t s = 0; s < 2; ++s) {
    const std::vector<int>& path = arm_paths[static_cast<std::size_t>(arm_sides[s])];
    const std::optional<Arm> a = map_arm(path, pos, kids, lateral);
    if (!a)
      refuse(source, std::string("the ") + arm_slots[s].side + " arm has " +
                         std::to_string(path.size()) + " joints");
    put(arm_slots[s].shoulder, a->shoulder);
    put(arm_slots[s].upper, a->upper);
    put(arm_slots[s].lower, a->lower);
    put(arm_slots[s].hand, a->hand);
  }
  std::string lacking;
  for (const int j : required_humanoid_joints())
    if (out.bone[static_cast<std::size_t>(j)] < 0)
      lacking += (lacking.empty() ? "" : ", ") + std::string(joint_name(j));
  if (!lacking.empty()) refuse(source, "no bone for " + lacking);
  for (int j = 0; j < kJointCount; ++j)
    if (out.bone[static_cast<std::size_t>(j)] < 0) out.missing.push_back(j);
  return out;
}

RigMap map_rig(std::span<const RigJoint> joints, std::string_view source,
               const MapRigOptions& options) {
  std::vector<std::string> names;
  names.reserve(joints.size());
  for (const RigJoint& j : joints) names.push_back(j.name);
  std::optional<HumanoidGuess> named;
  std::optional<RigMap> shaped;
  std::string why;
  try {
    named = require_humanoid(names, source);
  } catch (const Error& e) {
    why = e.what();
  }
  try {
    shaped = map_by_structure(joints, source);
  } catch (const Error& e) {
    why += (why.empty() ? "" : "; ") + std::string(e.what());
  }
  if (!named && !shaped) throw Error(why);
  if (!named) return *shaped;
  RigMap out;
  out.by = MappedBy::kNames;
  out.bone = named->bone;
  if (shaped) {
    const auto bone = [&](int j) -> int& { return out.bone[static_cast<std::size_t>(j)]; };
    const auto shaped_bone = [&](int j) { return shaped->bone[static_cast<std::size_t>(j)]; };
    const int n = static_cast<int>(joints.size());
    // Whether bone a is bone b or above it.
    const auto carries = [&](int a, int b) {
      int k = b;
      for (int steps = 0; k >= 0 && k < n && steps <= n; ++steps) {
        if (k == a) return true;
        k = joints[static_cast<std::size_t>(k)].parent;
      }
      return false;
    };
    bool legs = false, carried = false;
    for (const int j : {kLeftUpperLeg, kRightUpperLeg})
      if (bone(j) >= 0) {
        legs = true;
        carried = carried || carries(bone(kHips), bone(j));
      }
    if (options.hips_carry_legs && legs && !carried)
      for (const int j : {kHips, kSpine, kChest, kUpperChest}) bone(j) = shaped_bone(j);
    std::vector<char> taken(joints.size(), 0);
    for (const int b : out.bone)
      if (b >= 0) taken[static_cast<std::size_t>(b)] = 1;
    for (const int j : kFillOrder) {
      const int b = shaped_bone(j);
      if (bone(j) >= 0 || b < 0 || taken[static_cast<std::size_t>(b)]) continue;
      bone(j) = b;
      taken[static_cast<std::size_t>(b)] = 1;
    }
  }
  for (int j = 0; j < kJointCount; ++j)
    if (out.bone[static_cast<std::size_t>(j)] < 0) out.missing.push_back(j);
  return out;
}

}  // namespace dancecraft::motion
