#include "dancecraft/motion/dance_with_melody.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/retarget.hpp"

namespace dancecraft::motion {
namespace {

namespace fs = std::filesystem;
using namespace canonical;

const fs::path kData = fs::path(DANCECRAFT_TEST_DATA) / "dance-with-melody";

// ----- helpers ---------------------------------------------------------------------------

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("dancecraft_dwm_test_" + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

void write_text(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

float percentile(std::vector<float> v, float q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<float>(v.size() - 1))];
}

// Lowest foot target (ankle, ball or toe tip) of a frame.
float lowest_foot(const PoseTargets& pt, int f) {
  float low = pt.at(f, kLeftFoot).y();
  for (int t : {int{kLeftToes}, int{kRightFoot}, int{kRightToes}, kSiteBase + kLeftToesTip,
                kSiteBase + kRightToesTip})
    low = std::min(low, pt.at(f, t).y());
  return low;
}

// Side check that also holds through waltz heel turns: forward from the feet plus the bend
// of the knees (a knee bends forward), against the hip line.
float robust_left_agreement(const PoseTargets& pt) {
  int agree = 0;
  for (int f = 0; f < pt.num_frames; ++f) {
    Vec3 fwd = Vec3::Zero();
    for (int up : {int{kLeftUpperLeg}, int{kRightUpperLeg}}) {
      fwd += pt.at(f, up + 3) - pt.at(f, up + 2);                          // ankle -> ball
      fwd += pt.at(f, up + 1) - 0.5f * (pt.at(f, up) + pt.at(f, up + 2));  // knee bend
    }
    fwd.y() = 0;
    if ((pt.at(f, kLeftUpperLeg) - pt.at(f, kRightUpperLeg)).dot(Vec3::UnitY().cross(fwd)) > 0)
      ++agree;
  }
  return static_cast<float>(agree) / static_cast<float>(pt.num_frames);
}

// Canonical rest positions of all targets.
std::vector<Vec3> canonical_rest_targets() {
  const Skeleton& s = skeleton();
  std::vector<Transform> world(static_cast<std::size_t>(s.size()));
  std::vector<Vec3> sites(s.sites.size());
  rest_pose(s, world);
  site_positions(s, world, sites);
  std::vector<Vec3> out;
  for (const Transform& w : world) out.push_back(w.translation);
  out.insert(out.end(), sites.begin(), sites.end());
  return out;
}

// The 23 Dance-with-Melody points of the canonical rest pose as the source would give them:
// centimetres, in a left-handed frame (x mirrored), side A = the left. Heels on the floor.
std::vector<Vec3> source_points_of_rest_pose() {
  const std::vector<Vec3> c = canonical_rest_targets();
  auto heel = [&](int foot) { return Vec3(c[foot].x(), 0.0f, c[foot].z() - 0.06f); };
  auto mid = [&](int a, int b) { return Vec3(0.5f * (c[a] + c[b])); };
  // In SOURCE.md's order: head sides, pelvis, left arm (3-6), left leg (7-11), right arm
  // (12-15), right leg (16-20), the two extra points (21 right forearm, 22 left hand).
  const std::vector<Vec3> m = {c[kHead] + Vec3(0.07f, 0, 0),
                               c[kHead] - Vec3(0.07f, 0, 0),
                               c[kHips] + Vec3(0, 0.12f, 0.04f),
                               c[kLeftUpperArm],
                               c[kLeftLowerArm],
                               mid(kLeftLowerArm, kLeftHand),
                               c[kLeftHand],
                               c[kLeftUpperLeg],
                               c[kLeftLowerLeg],
                               c[kLeftFoot],
                               heel(kLeftFoot),
                               c[kSiteBase + kLeftToesTip],
                               c[kRightUpperArm],
                               c[kRightLowerArm],
                               mid(kRightLowerArm, kRightHand),
                               c[kRightHand],
                               c[kRightUpperLeg],
                               c[kRightLowerLeg],
                               c[kRightFoot],
                               heel(kRightFoot),
                               c[kSiteBase + kRightToesTip],
                               mid(kRightLowerArm, kRightHand),
                               c[kLeftHand] + Vec3(0.02f, 0, 0.03f)};
  std::vector<Vec3> cm;
  for (const Vec3& p : m) cm.push_back(Vec3(-p.x(), p.y(), p.z()) * 100.0f);
  return cm;
}

std::string vec_json(const Vec3& v) {
  std::ostringstream s;
  s << '[' << v.x() << ',' << v.y() << ',' << v.z() << ']';
  return s.str();
}

// A skeletons.json text. `points(f)` gives frame f's 23 (or other) points; `length` is
// what the header claims.
template <class PointsOf>
std::string dwm_json(int frames, int length, const Vec3& center, PointsOf points) {
  std::string c = "[", s = "[";
  for (int f = 0; f < frames; ++f) {
    c += (f ? "," : "") + vec_json(center);
    s += f ? ",[" : "[";
    const std::vector<Vec3> p = points(f);
    for (std::size_t j = 0; j < p.size(); ++j) s += (j ? "," : "") + vec_json(p[j] - center);
    s += "]";
  }
  return "{\"length\":" + std::to_string(length) + ",\"center\":" + c + "],\"skeletons\":" + s +
         "]}";
}

// The rest pose moved by (30, 7, -20) cm in the source frame: 7 cm above its floor.
std::string rest_json(int frames = 30) {
  std::vector<Vec3> p = source_points_of_rest_pose();
  for (Vec3& v : p) v += Vec3(30, 7, -20);
  return dwm_json(frames, frames, Vec3(100, 90, 50), [&](int) { return p; });
}

std::string parse_error(const std::string& text) {
  try {
    parse_dwm_targets(text, "bad/skeletons.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::string replace_first(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? s : s.replace(at, from.size(), to);
}

// ----- synthetic input ------------------------------------------------------------------

TEST(DanceWithMelody, MapsAMirroredRestPoseOntoTheCanonicalTargets) {
  const PoseTargets pt = parse_dwm_targets(rest_json(), "rest.json");
  ASSERT_EQ(pt.num_frames, 30);
  EXPECT_FLOAT_EQ(pt.fps, 25.0f);
  const std::vector<Vec3> c = canonical_rest_targets();
  // Mirrored back into a right-handed frame: x = -30 cm; the floor takes the 7 cm away.
  const Vec3 shift(-0.30f, 0.0f, -0.20f);
  for (int t : {int{kHips}, int{kHead}, int{kLeftUpperArm}, int{kLeftLowerArm}, int{kLeftHand},
                int{kRightHand}, int{kLeftUpperLeg}, int{kRightLowerLeg}, int{kLeftFoot},
                int{kLeftToes}, int{kRightToes}, kSiteBase + kLeftToesTip}) {
    EXPECT_LT((pt.at(7, t) - (c[t] + shift)).norm(), 1e-4f) << target_name(t);
    EXPECT_TRUE(pt.measured[t]) << target_name(t);
  }
  // The neck is the shoulders' midpoint, as the authors draw it.
  const Vec3 shoulders = 0.5f * (c[kLeftUpperArm] + c[kRightUpperArm]) + shift;
  EXPECT_LT((pt.at(0, kNeck) - shoulders).norm(), 1e-4f);
  // What the source lacks is filled in, not claimed.
  for (int t : {int{kSpine}, int{kLeftShoulder}, kSiteBase + kHeadTop, kSiteBase + kLeftHandTip})
    EXPECT_FALSE(pt.measured[t]) << target_name(t);
  EXPECT_GT(pt.at(0, kSiteBase + kHeadTop).y(), pt.at(0, kHead).y());
  EXPECT_FLOAT_EQ(left_side_agreement(pt), 1.0f);
}

TEST(DanceWithMelody, FollowsAFloorThatDrifts) {
  // The tracked figure rises 30 cm over 24 s, as the real clips drift.
  const auto p = source_points_of_rest_pose();
  const std::string text = dwm_json(600, 600, Vec3::Zero(), [&](int f) {
    std::vector<Vec3> q = p;
    for (Vec3& v : q) v.y() += 0.05f * static_cast<float>(f);
    return q;
  });
  const PoseTargets pt = parse_dwm_targets(text, "drift.json");
  for (int f = 0; f < pt.num_frames; f += 10) EXPECT_NEAR(lowest_foot(pt, f), 0.0f, 0.015f) << f;
}

TEST(DanceWithMelody, ClipSkeletonKeepsTopologyAndDirections) {
  const PoseTargets pt = parse_dwm_targets(rest_json(), "rest.json");
  const Skeleton s = dwm_clip_skeleton(pt);
  const Skeleton& c = skeleton();
  ASSERT_EQ(s.names, c.names);
  EXPECT_EQ(s.parents, c.parents);
  ASSERT_EQ(s.sites.size(), c.sites.size());
  for (int j = 1; j < kJointCount; ++j)
    EXPECT_LT((s.offsets[j].normalized() - c.offsets[j].normalized()).norm(), 1e-5f) << j;
  // Bones between points the pose gives exactly keep their canonical lengths.
  for (int j : {int{kLeftLowerLeg}, int{kRightFoot}, int{kLeftHand}, int{kRightLowerArm}})
    EXPECT_NEAR(s.offsets[j].norm(), c.offsets[j].norm(), 1e-4f) << s.names[j];
  // The rest pose stands on the floor: its lowest point is a toe tip, at y = 0.
  std::vector<Transform> world(static_cast<std::size_t>(s.size()));
  std::vector<Vec3> sites(s.sites.size());
  rest_pose(s, world);
  site_positions(s, world, sites);
  EXPECT_NEAR(std::min(sites[kLeftToesTip].y(), sites[kRightToesTip].y()), 0.0f, 1e-5f);
  EXPECT_GT(world[kLeftToes].translation.y(), 0.0f);
}

// ----- bad input --------------------------------------------------------------------------

TEST(DanceWithMelody, RejectsMalformedInputNamingTheFile) {
  const std::string good = rest_json(3);
  const auto p23 = source_points_of_rest_pose();
  const std::vector<Vec3> p22(p23.begin(), p23.end() - 1);
  const std::map<std::string, std::string> cases = {
      {"truncated", good.substr(0, good.size() / 2)},
      {"not json", "hello"},
      {"top level array", "[1,2,3]"},
      {"no length", replace_first(good, "\"length\":3,", "")},
      {"length mismatch", replace_first(good, "\"length\":3", "\"length\":4")},
      {"zero length", dwm_json(0, 0, Vec3::Zero(), [&](int) { return p23; })},
      {"negative length", replace_first(good, "\"length\":3", "\"length\":-3")},
      {"absurd length", replace_first(good, "\"length\":3", "\"length\":1000000000000")},
      {"fractional length", replace_first(good, "\"length\":3", "\"length\":3.5")},
      {"22 joints", dwm_json(3, 3, Vec3::Zero(), [&](int) { return p22; })},
      {"22 joints in one frame",
       dwm_json(3, 3, Vec3::Zero(), [&](int f) { return f == 2 ? p22 : p23; })},
      {"null value", replace_first(good, "[100,90,50]", "[100,null,50]")},
      {"null joint value",
       [&] {
         std::string t = good;
         const auto at = t.find("\"skeletons\":[[[") + 15;
         return t.replace(at, t.find(',', at) - at, "null");
       }()},
      {"string value", replace_first(good, "[100,90,50]", "[100,\"90\",50]")},
      {"NaN token", replace_first(good, "[100,90,50]", "[100,NaN,50]")},
      {"overflowing value", replace_first(good, "[100,90,50]", "[100,1e999,50]")},
      {"absurd value", replace_first(good, "[100,90,50]", "[100,9e12,50]")},
      {"two coordinates", replace_first(good, "[100,90,50]", "[100,90]")},
      {"centre not an array",
       "{\"length\":3,\"center\":{\"a\":1}" + good.substr(good.find(",\"skeletons\""))},
      {"figure in metres", dwm_json(3, 3, Vec3::Zero(),
                                    [&](int) {
                                      std::vector<Vec3> q = p23;
                                      for (Vec3& v : q) v *= 0.01f;
                                      return q;
                                    })},
  };
  for (const auto& [what, text] : cases) {
    const std::string e = parse_error(text);
    EXPECT_NE(e.find("bad/skeletons.json"), std::string::npos) << what << ": '" << e << "'";
  }
}

TEST(DanceWithMelody, ReadsPlainFilesAndNamesThemInErrors) {
  TempDir tmp;
  write_text(tmp.path() / "DANCE_W_2" / "skeletons.json", rest_json(5));
  EXPECT_EQ(load_dwm_targets(tmp.path() / "DANCE_W_2").num_frames, 5);
  write_text(tmp.path() / "broken.json", "{\"length\": 2, \"center\": [");
  try {
    load_dwm_targets(tmp.path() / "broken.json");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_dwm_targets(tmp.path() / "DANCE_W_3"), Error);  // no such folder
}

TEST(DanceWithMelody, ListsFoldersAndRejectsBadMetadata) {
  TempDir tmp;
  const fs::path d = tmp.path();
  for (const char* name : {"DANCE_W_10", "DANCE_W_2", "DANCE_C_4"}) {
    write_text(d / name / "skeletons.json", rest_json(2));
    write_text(d / name / "config.json", "{\"start_position\": 12, \"end_position\": 40}");
  }
  write_text(d / "DANCE_W_2" / "music_onset_25fps.csv", "frame,onset\n0,0.0\n");
  write_text(d / "DANCE_C_1" / "config.json", "{\"start_position\": 1, \"end_position\": 2}");
  write_text(d / "index.csv", "seq\n");
  const auto clips = list_dwm_clips(d);
  ASSERT_EQ(clips.size(), 3u);  // DANCE_C_1 has no motion
  EXPECT_EQ(clips[0].name, "DANCE_C_4");
  EXPECT_EQ(clips[0].style, "cha-cha");
  EXPECT_EQ(clips[1].name, "DANCE_W_2");
  EXPECT_TRUE(clips[1].has_onset);
  EXPECT_EQ(clips[2].name, "DANCE_W_10");
  EXPECT_FALSE(clips[2].has_onset);
  EXPECT_EQ(clips[2].start_position, 12);
  EXPECT_EQ(clips[2].end_position, 40);

  auto error_of = [&](const fs::path& folder) -> std::string {
    try {
      read_dwm_clip_info(folder);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  write_text(d / "DANCE_X_1" / "config.json", "{\"start_position\": 1, \"end_position\": 2}");
  EXPECT_NE(error_of(d / "DANCE_X_1").find("DANCE_X_1"), std::string::npos);
  write_text(d / "DANCE_W_x" / "config.json", "{\"start_position\": 1, \"end_position\": 2}");
  EXPECT_NE(error_of(d / "DANCE_W_x").find("DANCE_W_x"), std::string::npos);
  const std::map<std::string, std::string> configs = {
      {"malformed", "{\"start_position\": 1,"},
      {"missing end", "{\"start_position\": 1}"},
      {"end before start", "{\"start_position\": 9, \"end_position\": 2}"},
      {"negative", "{\"start_position\": -1, \"end_position\": 2}"},
      {"not a number", "{\"start_position\": \"1\", \"end_position\": 2}"},
      {"not an object", "[1, 2]"}};
  for (const auto& [what, text] : configs) {
    write_text(d / "DANCE_R_5" / "config.json", text);
    EXPECT_NE(error_of(d / "DANCE_R_5").find("config.json"), std::string::npos) << what;
  }
  EXPECT_NE(error_of(d / "DANCE_T_7").find("config.json"), std::string::npos);  // absent
  EXPECT_THROW(list_dwm_clips(d / "nowhere"), Error);
}

// ----- the shared data set -------------------------------------------------------------

struct Sequence {
  DwmClipInfo info;
  PoseTargets targets;
};

// The 48 sequences, imported once for all the tests below.
class DanceWithMelodyData : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!fs::is_directory(kData)) return;
    sequences_ = new std::vector<Sequence>;
    for (const DwmClipInfo& info : list_dwm_clips(kData))
      sequences_->push_back({info, load_dwm_targets(kData / info.name)});
  }
  static void TearDownTestSuite() {
    delete sequences_;
    sequences_ = nullptr;
  }
  void SetUp() override {
    if (sequences_ == nullptr) GTEST_SKIP() << "no data at " << kData;
  }
  static const std::vector<Sequence>& sequences() { return *sequences_; }

 private:
  static inline std::vector<Sequence>* sequences_ = nullptr;
};

// index.csv: sequence name -> frame count, for the sequences whose skeleton is included.
std::map<std::string, int> index_frame_counts() {
  std::istringstream in(core::read_file(kData / "index.csv"));
  std::map<std::string, int> frames;
  std::string line;
  std::getline(in, line);  // header: seq,style,skeleton_included,frames,...
  while (std::getline(in, line)) {
    std::vector<std::string> cols;
    std::istringstream row(line);
    for (std::string c; cols.size() < 4 && std::getline(row, c, ',');) cols.push_back(c);
    if (cols.size() == 4 && cols[2] == "yes") frames[cols[0]] = std::stoi(cols[3]);
  }
  return frames;
}

TEST_F(DanceWithMelodyData, AllSequencesImportWithTheIndexFrameCounts) {
  const auto expected = index_frame_counts();
  ASSERT_EQ(sequences().size(), 48u);
  ASSERT_EQ(expected.size(), 48u);
  long frames = 0;
  std::map<std::string, int> per_style;
  int with_onset = 0;
  for (const Sequence& s : sequences()) {
    EXPECT_EQ(s.targets.num_frames, expected.at(s.info.name)) << s.info.name;
    EXPECT_FLOAT_EQ(s.targets.fps, 25.0f);
    EXPECT_GE(s.info.end_position - s.info.start_position, s.targets.num_frames) << s.info.name;
    frames += s.targets.num_frames;
    ++per_style[s.info.style];
    with_onset += s.info.has_onset;
  }
  EXPECT_EQ(frames, 76604);
  EXPECT_NEAR(frames / 25.0 / 60.0, 51.07, 0.01);  // minutes
  EXPECT_EQ(per_style, (std::map<std::string, int>{
                           {"cha-cha", 6}, {"rumba", 7}, {"tango", 1}, {"waltz", 34}}));
  EXPECT_EQ(with_onset, 43);
  const DwmClipInfo& c2 = sequences().front().info;
  EXPECT_EQ(c2.name, "DANCE_C_2");
  EXPECT_EQ(c2.start_position, 156);
  EXPECT_EQ(c2.end_position, 2056);
}

TEST_F(DanceWithMelodyData, SidesAreNotSwapped) {
  for (const Sequence& s : sequences()) {
    EXPECT_GT(robust_left_agreement(s.targets), 0.99f) << s.info.name;
    // pose_targets' own check takes forward from the feet alone; through the waltz's heel
    // turns the feet point more than 90 degrees from the hips in up to 15% of the frames
    // (measured 0.854-1.0 on the waltzes, 0.998-1.0 on the others).
    EXPECT_GT(left_side_agreement(s.targets), s.info.style == "waltz" ? 0.8f : 0.95f)
        << s.info.name;
  }
}

TEST_F(DanceWithMelodyData, IsNotMirrored) {
  // In the standard dances' closed hold the lady's right arm is the raised, extended one
  // (see the side decision in dance_with_melody.cpp). Measured medians: the right hand is
  // 3.8-20 cm higher than the left and 8.5-12 cm further from the neck; a mirrored import
  // would turn both negative.
  for (const Sequence& s : sequences()) {
    if (s.info.style != "waltz" && s.info.style != "tango") continue;
    std::vector<float> raised, reach;
    for (int f = 0; f < s.targets.num_frames; ++f) {
      const PoseTargets& t = s.targets;
      raised.push_back(t.at(f, kRightHand).y() - t.at(f, kLeftHand).y());
      reach.push_back((t.at(f, kRightHand) - t.at(f, kNeck)).norm() -
                      (t.at(f, kLeftHand) - t.at(f, kNeck)).norm());
    }
    EXPECT_GT(percentile(raised, 0.5f), 0.025f) << s.info.name;
    EXPECT_GT(percentile(reach, 0.5f), 0.05f) << s.info.name;
  }
}

TEST_F(DanceWithMelodyData, HipsAndFeetAreAtHumanHeights) {
  for (const Sequence& s : sequences()) {
    std::vector<float> hips, lows;
    for (int f = 0; f < s.targets.num_frames; ++f) {
      hips.push_back(s.targets.at(f, kHips).y());
      lows.push_back(lowest_foot(s.targets, f));
    }
    const float hip = percentile(hips, 0.5f);
    EXPECT_GT(hip, 0.8f) << s.info.name;
    EXPECT_LT(hip, 1.1f) << s.info.name;
    // Feet on the floor all through the clip, although the source's heights drift by up to
    // 45 cm: measured 5th percentile -0.1 cm, median 0.4-1.1 cm, 95th percentile 1.6-3.9 cm.
    EXPECT_GT(percentile(lows, 0.02f), -0.02f) << s.info.name;
    EXPECT_NEAR(percentile(lows, 0.5f), 0.0f, 0.02f) << s.info.name;
    EXPECT_LT(percentile(lows, 0.95f), 0.05f) << s.info.name;
  }
}

TEST_F(DanceWithMelodyData, ClipSkeletonsHavePlausibleLengths) {
  for (const Sequence& s : sequences()) {
    const Skeleton k = dwm_clip_skeleton(s.targets);
    // Thighs measure 44-47 cm in 38 clips and 52-55 cm in ten Latin clips whose knee points
    // sit low (their shins are 35-38 cm); the shins of the waltzes are 31 cm.
    for (int j : {int{kLeftLowerLeg}, int{kRightLowerLeg}}) {
      EXPECT_GT(k.offsets[j].norm(), 0.40f) << s.info.name;
      EXPECT_LT(k.offsets[j].norm(), 0.58f) << s.info.name;
    }
    for (int j : {int{kLeftFoot}, int{kRightFoot}}) {
      EXPECT_GT(k.offsets[j].norm(), 0.28f) << s.info.name;
      EXPECT_LT(k.offsets[j].norm(), 0.42f) << s.info.name;
    }
    for (int j : {int{kLeftLowerArm}, int{kRightLowerArm}}) {  // upper arm: 27-33 cm
      EXPECT_GT(k.offsets[j].norm(), 0.22f) << s.info.name;
      EXPECT_LT(k.offsets[j].norm(), 0.38f) << s.info.name;
    }
  }
}

TEST_F(DanceWithMelodyData, MedianLengthFitStaysClose) {
  // One set of bone lengths per clip, rotations per frame. The targets already stand on the
  // floor frame by frame, so the fit's own grounding is off: with it, its 5th-percentile
  // shift adds 1-10 cm wherever the tracked legs are shorter than their median.
  // Measured: mean joint-position error 3.8 cm (cha-cha), 3.7 (rumba), 2.0 (tango),
  // 3.0 (waltz); worst clip 4.3 cm; bone directions within 1.4 degrees.
  std::map<std::string, std::pair<double, int>> per_style;
  double sum = 0;
  for (const Sequence& s : sequences()) {
    const Skeleton k = dwm_clip_skeleton(s.targets);
    const Motion m = fit_to_targets(
        s.targets,
        FitOptions{.skeleton = &k, .scale_root_by_leg_length = false, .ground_feet = false});
    const double err = joint_position_error_m(s.targets, k, m);
    EXPECT_LT(err, 0.05) << s.info.name;
    EXPECT_LT(bone_direction_error_deg(s.targets, k, m), 2.0) << s.info.name;
    per_style[s.info.style].first += err;
    ++per_style[s.info.style].second;
    sum += err;
  }
  for (const auto& [style, e] : per_style)
    std::printf("[ dwm fit ] %-8s %2d clips, mean joint-position error %.2f cm\n", style.c_str(),
                e.second, 100.0 * e.first / e.second);
  EXPECT_LT(sum / static_cast<double>(sequences().size()), 0.04);
}

}  // namespace
}  // namespace dancecraft::motion
