#include "dancecraft/motion/dance_with_melody.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <system_error>
#include <tuple>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::motion {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace canonical;

// ---------------------------------------------------------------------------------------
// Which side is which.
//
// SOURCE.md's check (heel-to-toe direction against the hip vector 7 -> 16) says: read as a
// right-handed Y-up frame, side A (points 3-11, 22) is the dancer's right. It holds in
// 98.9-100% of the frames of every file, but it cannot tell a right-handed recording from a
// left-handed (Unity-style) one: the mirror image of a dancer, sides swapped, passes it too.
// Only a chiral feature of the dance can, and the ballroom hold is one. In the standard
// dances both partners turn the head to their own left; the lady's raised, extended arm is
// her right (in the leader's left hand) and her left hand rests on the leader's upper arm.
// Measured on the 34 waltzes and the tango: the head (points 0 and 1 are at the two sides of
// the head) is turned from the shoulder line towards side A in 48-86% of the frames of every
// clip, towards B in at most 4% (in the rest the two head points trade places, a tracking
// artefact); side B's hand is raised 8-18 cm above the neck and 53-57 cm out, side A's sits
// at neck height, 41-43 cm out and 24 cm forward (on a partner's upper arm, not on a partner's
// back, which would put it lower and nearer the midline). The Latin clips, danced without that
// hold, keep the head square. Read right-handed, every waltz would be a leader with his head
// turned hard right, which standard technique rules out; read left-handed, it is a lady in
// textbook hold. The dataset's demo also ran in Unity, which is left-handed.
// So the source frame is taken as left-handed: x is negated (a reflection that keeps Y up and
// the dancer's forward) and side A becomes the LEFT side, B the right. The two steps together
// keep SOURCE.md's heel/hip check satisfied (left_side_agreement() stays near 1) while
// undoing the mirror; the test pins the result (the raised hold arm comes out as the right).
// ---------------------------------------------------------------------------------------
constexpr float kMirrorX = -1.0f;

// The 23 tracked points (SOURCE.md's table), named after the side decision above.
// clang-format off
enum Point : int {
  kHeadSideL = 0, kHeadSideR = 1, kPelvis = 2,
  kShoulderL = 3, kElbowL = 4, kForearmL = 5, kWristL = 6,
  kHipL = 7, kKneeL = 8, kAnkleL = 9, kHeelL = 10, kToeL = 11,
  kShoulderR = 12, kElbowR = 13, kForearmR = 14, kWristR = 15,
  kHipR = 16, kKneeR = 17, kAnkleR = 18, kHeelR = 19, kToeR = 20,
  kExtraR = 21, kExtraL = 22,
};
// clang-format on
// Unused: the pelvis point (11-16 cm above and 4-5 cm in front of the hip joints, and
// noisier than they are), the forearm points, and the two extra points. Point 22 sits just
// past the left wrist but 3-4 cm off the forearm axis (a marker on the back of the hand: as a
// hand tip it would bend the hand ~55 degrees), and point 21 lies halfway down the right
// forearm; neither gives a fingertip direction, so hand tips are left to complete_targets().

constexpr float kCmToM = 0.01f;
// Four hours at 25 fps: a longer "length" is a corrupt header, not a dance.
constexpr long long kMaxFrames = 4LL * 3600 * 25;
// One kilometre: a coordinate beyond this is garbage, not a studio.
constexpr double kMaxAbsCm = 1.0e5;
// Median hip-to-ankle length, metres: outside this the file is not a person in centimetres.
constexpr float kMinLegM = 0.3f, kMaxLegM = 1.5f;

// Floor tracking (see floor_heights): window half-widths in frames, and the percentile.
constexpr int kFloorHalfWindow = 25;  // 2 s window
constexpr int kFloorSmoothHalf = 12;  // 1 s moving average
constexpr float kFloorPercentile = 0.2f;

Vec3 normalized_or(const Vec3& v, const Vec3& fallback) {
  const float n = v.norm();
  return n > 1e-9f ? Vec3(v / n) : fallback;
}

float median_of(std::vector<float> v) {
  if (v.empty()) return 0.0f;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

float percentile_of(std::vector<float> v, float q) {
  const auto k = static_cast<std::ptrdiff_t>(q * static_cast<float>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

// ----- JSON shape checks ---------------------------------------------------------------

json parse_json(std::string_view text, std::string_view source) {
  try {
    return json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {
    fail(source, std::string("malformed JSON: ") + e.what());
  }
}

const json& member(const json& object, const char* key, std::string_view source) {
  if (!object.is_object()) fail(source, "the top level is not a JSON object");
  const auto it = object.find(key);
  if (it == object.end()) fail(source, std::string("no \"") + key + "\"");
  return *it;
}

// "center[f]" or "skeletons[f][j]", named only when a value is bad.
std::string point_name(int frame, int joint) {
  std::string name = (joint < 0 ? "center[" : "skeletons[") + std::to_string(frame) + "]";
  return joint < 0 ? name : name + "[" + std::to_string(joint) + "]";
}

// center[frame] (joint -1) or skeletons[frame][joint]: three finite, sane numbers.
Vec3 read_point(const json& v, std::string_view source, int frame, int joint) {
  if (!v.is_array() || v.size() != 3)
    fail(source, point_name(frame, joint) + " is not a list of 3 coordinates");
  Vec3 p;
  for (int k = 0; k < 3; ++k) {
    const json& c = v[static_cast<std::size_t>(k)];
    if (!c.is_number())
      fail(source, point_name(frame, joint) + " holds a value that is not a number");
    const double x = c.get<double>();
    if (!std::isfinite(x) || std::abs(x) > kMaxAbsCm)
      fail(source, point_name(frame, joint) + " holds an absurd coordinate " + std::to_string(x));
    p[k] = static_cast<float>(x);
  }
  return p;
}

int frame_count(const json& root, std::string_view source) {
  const json& length = member(root, "length", source);
  if (!length.is_number_integer()) fail(source, "\"length\" is not an integer");
  const auto n = length.get<long long>();
  if (n <= 0) fail(source, "\"length\" is " + std::to_string(n) + ": no frames");
  if (n > kMaxFrames) fail(source, "absurd \"length\" " + std::to_string(n));
  return static_cast<int>(n);
}

// A per-frame array of the top level, which must hold exactly "length" entries.
const json& frames_array(const json& root, const char* key, int frames, std::string_view source) {
  const json& v = member(root, key, source);
  if (!v.is_array()) fail(source, std::string("\"") + key + "\" is not an array");
  if (v.size() != static_cast<std::size_t>(frames))
    fail(source, std::string("\"") + key + "\" has " + std::to_string(v.size()) +
                     " frames but \"length\" says " + std::to_string(frames));
  return v;
}

// Points of every frame, frames x 23, centimetres, in the source frame.
std::vector<Vec3> read_points(const json& root, std::string_view source) {
  const int frames = frame_count(root, source);
  const json& center = frames_array(root, "center", frames, source);
  const json& skeletons = frames_array(root, "skeletons", frames, source);
  std::vector<Vec3> points(static_cast<std::size_t>(frames) * kDwmPointCount);
  for (int f = 0; f < frames; ++f) {
    const auto fi = static_cast<std::size_t>(f);
    const Vec3 c = read_point(center[fi], source, f, -1);
    const json& frame = skeletons[fi];
    if (!frame.is_array() || frame.size() != kDwmPointCount)
      fail(source, "skeletons[" + std::to_string(f) + "] has " +
                       (frame.is_array() ? std::to_string(frame.size()) : std::string("no")) +
                       " points, expected " + std::to_string(kDwmPointCount));
    for (int j = 0; j < kDwmPointCount; ++j)
      points[fi * kDwmPointCount + static_cast<std::size_t>(j)] =
          c + read_point(frame[static_cast<std::size_t>(j)], source, f, j);
  }
  return points;
}

// ----- Points to targets ---------------------------------------------------------------

// The canonical hips joint sits above the midpoint of the upper legs by this fraction of
// half the hip width (offset 0.05 down, 0.09 out).
float hip_rise() {
  const Vec3& o = skeleton().offsets[kLeftUpperLeg];
  return -o.y() / std::abs(o.x());
}

// The canonical ball of the foot (toes joint) lies this far along ankle -> toe tip; the toe
// bone and its tip continue the foot's direction.
float ball_fraction() {
  const Skeleton& s = skeleton();
  const float foot = s.offsets[kLeftToes].norm();
  return foot / (foot + s.sites[kLeftToesTip].offset.norm());
}

// Hips: above the hip joints' midpoint, along the torso's up (the hip line removed), so that
// the canonical hips -> upper-leg directions land on the hip points when the hips joint is
// aligned with the spine, as the fit aligns it.
Vec3 hips_target(const Vec3& hip_l, const Vec3& hip_r, const Vec3& neck) {
  const Vec3 mid = 0.5f * (hip_l + hip_r);
  const Vec3 across = normalized_or(hip_l - hip_r, Vec3::UnitX());
  const Vec3 torso = neck - mid;
  const Vec3 up = normalized_or(torso - torso.dot(across) * across, Vec3::UnitY());
  return mid + up * (hip_rise() * 0.5f * (hip_l - hip_r).norm());
}

// One frame's source points (metres, right-handed) to the targets of frame f.
void map_frame(std::span<const Vec3> p, PoseTargets& pt, int f) {
  const float ball = ball_fraction();
  const Vec3 neck = 0.5f * (p[kShoulderL] + p[kShoulderR]);  // the authors' own neck
  pt.at(f, kHips) = hips_target(p[kHipL], p[kHipR], neck);
  pt.at(f, kNeck) = neck;
  pt.at(f, kHead) = 0.5f * (p[kHeadSideL] + p[kHeadSideR]);  // centre of the head, ear level
  const struct {
    int upper_arm, shoulder, elbow, wrist, upper_leg, hip, knee, ankle, toe, tip;
  } sides[] = {{kLeftUpperArm, kShoulderL, kElbowL, kWristL, kLeftUpperLeg, kHipL, kKneeL, kAnkleL,
                kToeL, kSiteBase + kLeftToesTip},
               {kRightUpperArm, kShoulderR, kElbowR, kWristR, kRightUpperLeg, kHipR, kKneeR,
                kAnkleR, kToeR, kSiteBase + kRightToesTip}};
  for (const auto& s : sides) {
    pt.at(f, s.upper_arm) = p[s.shoulder];
    pt.at(f, s.upper_arm + 1) = p[s.elbow];
    pt.at(f, s.upper_arm + 2) = p[s.wrist];
    pt.at(f, s.upper_leg) = p[s.hip];
    pt.at(f, s.upper_leg + 1) = p[s.knee];
    pt.at(f, s.upper_leg + 2) = p[s.ankle];
    pt.at(f, s.upper_leg + 3) = p[s.ankle] + ball * (p[s.toe] - p[s.ankle]);
    pt.at(f, s.tip) = p[s.toe];
  }
}

void mark_measured(PoseTargets& pt) {
  constexpr int kMeasured[] = {kHips,
                               kNeck,
                               kHead,
                               kLeftUpperArm,
                               kLeftLowerArm,
                               kLeftHand,
                               kRightUpperArm,
                               kRightLowerArm,
                               kRightHand,
                               kLeftUpperLeg,
                               kLeftLowerLeg,
                               kLeftFoot,
                               kLeftToes,
                               kRightUpperLeg,
                               kRightLowerLeg,
                               kRightFoot,
                               kRightToes,
                               kSiteBase + kLeftToesTip,
                               kSiteBase + kRightToesTip};
  for (int t : kMeasured) pt.measured[static_cast<std::size_t>(t)] = true;
}

// The source points of a frame in metres, right-handed (see kMirrorX).
std::vector<Vec3> to_metres(std::span<const Vec3> cm) {
  std::vector<Vec3> m(cm.size());
  for (std::size_t i = 0; i < cm.size(); ++i)
    m[i] = Vec3(kMirrorX * cm[i].x(), cm[i].y(), cm[i].z()) * kCmToM;
  return m;
}

// The lowest of the foot points (ankles, heels, toes) in a frame.
float lowest_foot_point(std::span<const Vec3> p) {
  float low = p[kAnkleL].y();
  for (int j : {kHeelL, kToeL, kAnkleR, kHeelR, kToeR}) low = std::min(low, p[j].y());
  return low;
}

// Floor height per frame. The tracked heights drift within a clip: the whole figure rises by
// up to ~45 cm over a minute (feet, hips and head together: most likely an inertial
// tracker's drift), and the starting floor differs per file (-8..+8 cm), so one offset per
// clip cannot keep the feet down. A ballroom dancer has a foot on the floor in nearly every
// frame (no flight phases), so a low percentile of the lowest foot point over a 2 s window,
// smoothed over 1 s, follows the floor without following the steps: the per-frame lowest
// foot point then sits within -2..+3 cm of it in 94-99% of the frames of every clip.
std::vector<float> floor_heights(const std::vector<float>& lows) {
  const int n = static_cast<int>(lows.size());
  std::vector<float> low_q(lows.size());
  for (int f = 0; f < n; ++f) {
    const int a = std::max(0, f - kFloorHalfWindow), b = std::min(n, f + kFloorHalfWindow + 1);
    low_q[static_cast<std::size_t>(f)] =
        percentile_of(std::vector<float>(lows.begin() + a, lows.begin() + b), kFloorPercentile);
  }
  std::vector<float> floor(lows.size());
  for (int f = 0; f < n; ++f) {
    const int a = std::max(0, f - kFloorSmoothHalf), b = std::min(n, f + kFloorSmoothHalf + 1);
    double sum = 0;
    for (int k = a; k < b; ++k) sum += low_q[static_cast<std::size_t>(k)];
    floor[static_cast<std::size_t>(f)] = static_cast<float>(sum / (b - a));
  }
  return floor;
}

void check_leg_length(const PoseTargets& pt, std::string_view source) {
  std::vector<float> legs(static_cast<std::size_t>(pt.num_frames));
  for (int f = 0; f < pt.num_frames; ++f)
    legs[static_cast<std::size_t>(f)] = (pt.at(f, kLeftLowerLeg) - pt.at(f, kLeftUpperLeg)).norm() +
                                        (pt.at(f, kLeftFoot) - pt.at(f, kLeftLowerLeg)).norm();
  const float leg = median_of(std::move(legs));
  if (!(leg >= kMinLegM && leg <= kMaxLegM))
    fail(source,
         "absurd leg length " + std::to_string(leg * 100.0f) + " cm: not a person in centimetres");
}

PoseTargets targets_from_points(const std::vector<Vec3>& points_cm, std::string_view source) {
  const int frames = static_cast<int>(points_cm.size() / kDwmPointCount);
  PoseTargets pt = PoseTargets::with_size(frames, kDwmFps);
  mark_measured(pt);
  std::vector<float> lows(static_cast<std::size_t>(frames));
  for (int f = 0; f < frames; ++f) {
    const std::span<const Vec3> cm(points_cm.data() + static_cast<std::size_t>(f) * kDwmPointCount,
                                   kDwmPointCount);
    const std::vector<Vec3> m = to_metres(cm);
    map_frame(m, pt, f);
    lows[static_cast<std::size_t>(f)] = lowest_foot_point(m);
  }
  const std::vector<float> floor = floor_heights(lows);
  for (int f = 0; f < frames; ++f)
    for (int t = 0; t < kTargetCount; ++t) pt.at(f, t).y() -= floor[static_cast<std::size_t>(f)];
  check_leg_length(pt, source);
  complete_targets(pt);
  pt.validate(source);
  return pt;
}

// ----- Folder names and config.json ----------------------------------------------------

struct ClipName {
  char style = 0;
  int number = 0;
};

std::string_view style_of(char letter) {
  switch (letter) {
    case 'C':
      return "cha-cha";
    case 'R':
      return "rumba";
    case 'T':
      return "tango";
    case 'W':
      return "waltz";
    default:
      return {};
  }
}

// "DANCE_<S>_<n>", S one of C, R, T, W, n a positive number.
ClipName parse_clip_name(std::string_view name, std::string_view source) {
  constexpr std::string_view prefix = "DANCE_";
  ClipName c;
  const bool shaped = name.size() > prefix.size() + 2 && name.substr(0, prefix.size()) == prefix &&
                      name[prefix.size() + 1] == '_';
  if (shaped) {
    c.style = name[prefix.size()];
    const std::string_view digits = name.substr(prefix.size() + 2);
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), c.number);
    if (ec != std::errc() || end != digits.data() + digits.size() || c.number <= 0) c.number = 0;
  }
  if (!shaped || c.number == 0) fail(source, "not a DANCE_<style>_<number> folder name");
  if (style_of(c.style).empty())
    fail(source, std::string("unknown style letter '") + c.style + "' (expected C, R, T or W)");
  return c;
}

int config_position(const json& config, const char* key, std::string_view source) {
  const json& v = member(config, key, source);
  if (!v.is_number_integer()) fail(source, std::string("\"") + key + "\" is not an integer");
  const auto x = v.get<long long>();
  if (x < 0 || x > kMaxFrames) fail(source, std::string("absurd \"") + key + "\"");
  return static_cast<int>(x);
}

bool has_skeletons(const fs::path& folder) {
  std::error_code ec;
  return fs::is_regular_file(folder / "skeletons.json.gz", ec) ||
         fs::is_regular_file(folder / "skeletons.json", ec);
}

}  // namespace

DwmClipInfo read_dwm_clip_info(const fs::path& clip_folder) {
  DwmClipInfo info;
  info.name = clip_folder.filename().string();
  info.style = std::string(style_of(parse_clip_name(info.name, clip_folder.string()).style));
  const fs::path config_path = clip_folder / "config.json";
  const std::string source = config_path.string();
  const json config = parse_json(core::read_file(config_path), source);
  info.start_position = config_position(config, "start_position", source);
  info.end_position = config_position(config, "end_position", source);
  if (info.end_position < info.start_position)
    fail(source, "\"end_position\" comes before \"start_position\"");
  std::error_code ec;
  info.has_onset = fs::is_regular_file(clip_folder / "music_onset_25fps.csv", ec);
  return info;
}

std::vector<DwmClipInfo> list_dwm_clips(const fs::path& dataset_folder) {
  std::error_code ec;
  if (!fs::is_directory(dataset_folder, ec)) fail(dataset_folder.string(), "not a folder");
  std::vector<std::pair<ClipName, DwmClipInfo>> found;
  for (const auto& entry : fs::directory_iterator(dataset_folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory(ec) || !name.starts_with("DANCE_") || !has_skeletons(entry.path()))
      continue;
    found.emplace_back(parse_clip_name(name, entry.path().string()),
                       read_dwm_clip_info(entry.path()));
  }
  if (ec) fail(dataset_folder.string(), "cannot list: " + ec.message());
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return std::tie(a.first.style, a.first.number) < std::tie(b.first.style, b.first.number);
  });
  std::vector<DwmClipInfo> out;
  out.reserve(found.size());
  for (auto& f : found) out.push_back(std::move(f.second));
  return out;
}

fs::path dwm_skeletons_path(const fs::path& clip_folder) {
  std::error_code ec;
  if (fs::is_regular_file(clip_folder, ec)) return clip_folder;
  if (fs::is_regular_file(clip_folder / "skeletons.json", ec) &&
      !fs::is_regular_file(clip_folder / "skeletons.json.gz", ec))
    return clip_folder / "skeletons.json";
  return clip_folder / "skeletons.json.gz";  // if absent, reading it names it
}

PoseTargets parse_dwm_targets(std::string_view json_text, std::string_view source) {
  return targets_from_points(read_points(parse_json(json_text, source), source), source);
}

PoseTargets load_dwm_targets(const fs::path& path) {
  const fs::path file = dwm_skeletons_path(path);
  return parse_dwm_targets(core::read_file(file), file.string());
}

namespace {

float median_distance(const PoseTargets& pt, int a, int b) {
  std::vector<float> d(static_cast<std::size_t>(pt.num_frames));
  for (int f = 0; f < pt.num_frames; ++f)
    d[static_cast<std::size_t>(f)] = (pt.at(f, a) - pt.at(f, b)).norm();
  return median_of(std::move(d));
}

// Height of the root that puts the rest pose's lowest foot point (ankle, ball or toe tip)
// on the floor, as the canonical skeleton stands.
float standing_root_height(const Skeleton& s) {
  std::vector<Transform> world(static_cast<std::size_t>(s.size()));
  std::vector<Vec3> sites(s.sites.size());
  rest_pose(s, world);
  site_positions(s, world, sites);
  const Vec3 root = world[kHips].translation;
  float low = 0.0f;
  for (int j : {kLeftFoot, kLeftToes, kRightFoot, kRightToes})
    low = std::min(low, world[static_cast<std::size_t>(j)].translation.y() - root.y());
  for (int t : {kLeftToesTip, kRightToesTip})
    low = std::min(low, sites[static_cast<std::size_t>(t)].y() - root.y());
  return -low;
}

}  // namespace

Skeleton dwm_clip_skeleton(const PoseTargets& pt) {
  pt.validate("dance-with-melody clip skeleton");
  Skeleton s = skeleton();
  for (int j = 1; j < kJointCount; ++j) {
    const auto ju = static_cast<std::size_t>(j);
    s.offsets[ju] = s.offsets[ju].normalized() * median_distance(pt, j, s.parents[ju]);
  }
  for (int t = 0; t < kSiteCount; ++t) {
    motion::Site& site = s.sites[static_cast<std::size_t>(t)];
    site.offset = site.offset.normalized() * median_distance(pt, kSiteBase + t, site.parent);
  }
  s.offsets[kHips] = Vec3(0, standing_root_height(s), 0);
  s.validate("dance-with-melody clip skeleton");
  return s;
}

}  // namespace dancecraft::motion
