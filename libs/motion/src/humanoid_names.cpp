#include "dancecraft/motion/humanoid_names.hpp"

#include <algorithm>
#include <cctype>
#include <string_view>

#include "dancecraft/core/error.hpp"

namespace dancecraft::motion {

using namespace canonical;

namespace {

bool is_separator(char c) {
  return c == ' ' || c == '\t' || c == '.' || c == '_' || c == '-' || c == ':';
}
char lower(char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); }
bool is_upper(char c) { return std::isupper(static_cast<unsigned char>(c)) != 0; }

std::string squash(std::string_view s) {
  std::string out;
  for (const char c : s)
    if (!is_separator(c) && c != '\n' && c != '\r') out.push_back(lower(c));
  return out;
}

bool iends_with(std::string_view s, std::string_view tail) {
  if (s.size() < tail.size()) return false;
  for (std::size_t i = 0; i < tail.size(); ++i)
    if (lower(s[s.size() - tail.size() + i]) != lower(tail[i])) return false;
  return true;
}

// Unsided joints by base name, synonyms earlier in a list first.
struct Centre {
  int joint;
  std::array<std::string_view, 4> bases;
};
constexpr Centre kCentre[] = {
    {kHips, {"hips", "pelvis", "hip", ""}},
    {kSpine, {"spine", "spine01", "abdomen", ""}},
    {kChest, {"spine1", "spine02", "chest", "torso"}},
    {kUpperChest, {"spine2", "spine03", "upperchest", ""}},
    {kNeck, {"neck", "neck01", "neck1", ""}},
    {kHead, {"head", "", "", ""}},
};
// Sided joints: left joint, right joint, base names.
struct Sided {
  int left, right;
  std::array<std::string_view, 5> bases;
};
constexpr Sided kSided[] = {
    {kLeftShoulder, kRightShoulder, {"shoulder", "clavicle", "", "", ""}},
    {kLeftUpperArm, kRightUpperArm, {"arm", "upperarm", "", "", ""}},
    {kLeftLowerArm, kRightLowerArm, {"forearm", "lowerarm", "", "", ""}},
    {kLeftHand, kRightHand, {"hand", "fist", "wrist", "", ""}},
    {kLeftUpperLeg, kRightUpperLeg, {"upleg", "thigh", "upperleg", "", ""}},
    {kLeftLowerLeg, kRightLowerLeg, {"leg", "calf", "shin", "lowerleg", "knee"}},
    {kLeftFoot, kRightFoot, {"foot", "ankle", "", "", ""}},
    {kLeftToes, kRightToes, {"toebase", "ball", "toe", "toes", ""}},
};
constexpr int kRequired[] = {kHips,         kSpine,         kHead,          kLeftUpperArm,
                             kLeftLowerArm, kRightUpperArm, kRightLowerArm, kLeftUpperLeg,
                             kLeftLowerLeg, kRightUpperLeg, kRightLowerLeg};

}  // namespace

SplitName split_bone_name(std::string_view raw) {
  std::string_view name = raw;
  if (const auto colon = name.rfind(':'); colon != std::string_view::npos)
    name = name.substr(colon + 1);                           // "mixamorig:Hips"
  if (iends_with(name, "_armature")) name.remove_suffix(9);  // Godette's suffix
  SplitName out;
  // The web client's rules, in its order: a lower-case "left"/"right" prefix only before an
  // upper-case letter, a separator or the end ("leftUpperArm", not "leftover"); "Left"/"Right"
  // before anything; ".L" / "_r" / " left" style suffixes.
  const auto prefix_lower = [&](std::string_view p) {
    return name.starts_with(p) &&
           (name.size() == p.size() || is_upper(name[p.size()]) || is_separator(name[p.size()]));
  };
  const auto suffix = [&](std::string_view word) {
    return name.size() > word.size() && iends_with(name, word) &&
           is_separator(name[name.size() - word.size() - 1]);
  };
  enum class Kind { kLowerPrefix, kPrefix, kSuffix };
  struct Rule {
    Kind kind;
    std::string_view word;
    Side side;
  };
  static constexpr Rule kRules[] = {
      {Kind::kLowerPrefix, "left", Side::kLeft}, {Kind::kLowerPrefix, "right", Side::kRight},
      {Kind::kPrefix, "Left", Side::kLeft},      {Kind::kPrefix, "Right", Side::kRight},
      {Kind::kSuffix, "l", Side::kLeft},         {Kind::kSuffix, "r", Side::kRight},
      {Kind::kSuffix, "left", Side::kLeft},      {Kind::kSuffix, "right", Side::kRight},
  };
  for (const Rule& r : kRules) {
    const bool hit = r.kind == Kind::kLowerPrefix ? prefix_lower(r.word)
                     : r.kind == Kind::kPrefix    ? name.starts_with(r.word)
                                                  : suffix(r.word);
    if (!hit) continue;
    out.side = r.side;
    if (r.kind == Kind::kSuffix)
      name.remove_suffix(r.word.size() + 1);  // and its separator
    else
      name.remove_prefix(r.word.size());
    break;
  }
  out.base = squash(name);
  return out;
}

std::span<const int> required_humanoid_joints() { return kRequired; }

HumanoidGuess guess_humanoid(std::span<const std::string> names) {
  HumanoidGuess g;
  g.bone.fill(-1);
  std::vector<bool> taken(names.size(), false);
  const auto put = [&](int joint, int bone) {
    if (bone < 0 || g.bone[static_cast<std::size_t>(joint)] >= 0 ||
        taken[static_cast<std::size_t>(bone)])
      return;
    g.bone[static_cast<std::size_t>(joint)] = bone;
    taken[static_cast<std::size_t>(bone)] = true;
  };
  const auto index_of = [&](std::string_view n) {
    const auto it = std::find(names.begin(), names.end(), n);
    return it == names.end() ? -1 : static_cast<int>(it - names.begin());
  };
  // Rigify's spine chain: spine (hips), spine.001 .. spine.005/.006 (head).
  if (index_of("spine.001") >= 0) {
    const bool six = index_of("spine.006") >= 0;
    const std::string_view chain[] = {"spine",     "spine.001", "spine.002",
                                      "spine.003", "spine.004", six ? "spine.006" : "spine.005"};
    for (int j = 0; j < 6; ++j) put(j, index_of(chain[j]));
  }
  std::vector<SplitName> split;
  split.reserve(names.size());
  for (const std::string& n : names) split.push_back(split_bone_name(n));
  const auto find = [&](Side side, std::string_view base) {
    for (std::size_t i = 0; i < split.size(); ++i)
      if (split[i].side == side && split[i].base == base) return static_cast<int>(i);
    return -1;
  };
  for (const Centre& c : kCentre) {
    for (const std::string_view base : c.bases) {
      if (base.empty()) continue;
      if (const int hit = find(Side::kNone, base); hit >= 0) {
        put(c.joint, hit);
        break;
      }
    }
  }
  for (const Sided& s : kSided)
    for (const Side side : {Side::kLeft, Side::kRight})
      for (const std::string_view base : s.bases) {
        if (base.empty()) continue;
        if (const int hit = find(side, base); hit >= 0) {
          put(side == Side::kLeft ? s.left : s.right, hit);
          break;
        }
      }
  for (int j = 0; j < kJointCount; ++j)
    if (g.bone[static_cast<std::size_t>(j)] < 0) {
      g.missing.push_back(j);
      if (std::find(std::begin(kRequired), std::end(kRequired), j) != std::end(kRequired))
        g.lacking.push_back(j);
    }
  return g;
}

HumanoidGuess require_humanoid(std::span<const std::string> names, std::string_view source) {
  HumanoidGuess g = guess_humanoid(names);
  if (!g.lacking.empty()) {
    std::string list;
    for (const int j : g.lacking) list += (list.empty() ? "" : ", ") + std::string(joint_name(j));
    fail(source, "not a humanoid rig the exporter knows (no bone for " + list + ")");
  }
  return g;
}

}  // namespace dancecraft::motion
