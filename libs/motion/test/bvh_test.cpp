#include "dancecraft/motion/bvh.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::motion {
namespace {

namespace fs = std::filesystem;
const fs::path kData = DANCECRAFT_TEST_DATA;

constexpr const char* kSmall = R"(HIERARCHY
ROOT hip
{
	OFFSET 0 0 0
	CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
	JOINT spine
	{
		OFFSET 0 10 0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0 5 0
		}
	}
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 0 0 0 90 0 0
1 2 3 0 90 0 0 0 0
)";

std::string error_of(const std::string& text) {
  try {
    parse_bvh(text, "bad.bvh");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Bvh, ParsesHierarchyChannelsAndRate) {
  const BvhClip c = parse_bvh(kSmall, "small.bvh");
  ASSERT_EQ(c.skeleton.size(), 2);
  EXPECT_EQ(c.skeleton.names[1], "spine");
  ASSERT_EQ(c.skeleton.sites.size(), 1u);
  EXPECT_FLOAT_EQ(c.motion.fps, 2.0f);
  EXPECT_EQ(c.motion.num_frames, 2);
  EXPECT_EQ(c.rotation_orders[1], (EulerOrder{2, 0, 1}));
  std::vector<Transform> w(2);
  forward_kinematics(c.skeleton, c.motion, 0, w);
  // Frame 0: spine rotated 90 degrees about Z, so the site's +y becomes -x.
  std::vector<Vec3> tip(1);
  site_positions(c.skeleton, w, tip);
  EXPECT_LT((tip[0] - Vec3(-4, 12, 3)).norm(), 1e-5f);
  // Frame 1: root rotated 90 degrees about Y leaves the +y bone pointing up.
  forward_kinematics(c.skeleton, c.motion, 1, w);
  EXPECT_LT((w[1].translation - Vec3(1, 12, 3)).norm(), 1e-5f);
}

TEST(Bvh, OptionsOverrideRateAndScale) {
  BvhImportOptions o;
  o.fps = 60.0f;
  o.scale = 0.01f;
  const BvhClip c = parse_bvh(kSmall, "small.bvh", o);
  EXPECT_FLOAT_EQ(c.motion.fps, 60.0f);
  EXPECT_FLOAT_EQ(c.header_fps, 2.0f);
  EXPECT_NEAR(c.skeleton.offsets[1].y(), 0.1f, 1e-7f);
  EXPECT_NEAR(c.motion.root_translation[0].z(), 0.03f, 1e-7f);
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

TEST(Bvh, MalformedInputNamesFileAndLine) {
  const std::string ok = kSmall;
  struct Case {
    std::string text;
    std::string expect;
  } cases[] = {
      {ok.substr(0, ok.size() - 8), "bad.bvh:17: truncated"},
      {replace(ok, "1 2 3 0 90", "1 2 nan 0 90"), "bad.bvh:20:"},
      {replace(ok, "1 2 3 0 90", "1 2 inf 0 90"), "bad.bvh:20:"},
      {replace(ok, "CHANNELS 3 Z", "CHANNELS 4 Z"), "bad.bvh:9: joint spine has 4 channels"},
      {replace(ok, "Frames: 2", "Frames: 2000000000"), "out of range"},
      {replace(ok, "Frames: 2", "Frames: 200000"), "bad.bvh:17: truncated"},
      {replace(ok, "Frames: 2", "Frames: -3"), "out of range"},
      {replace(ok, "Frame Time: 0.5", "Frame Time: 0"), "Frame Time"},
      {ok + "7 7 7\n", "more values than Frames"},
      {replace(ok, "Yrotation Xrotation\n", "Yrotation Wrotation\n"), "unknown channel axis"},
      {replace(ok, "JOINT spine", "JOINT hip"), "joint name repeats"},
      {replace(ok, "MOTION", "MOTIONS"), "expected 'MOTION'"},
      {ok.substr(0, 60), "bad.bvh:"},
      {"", "unexpected end of file"},
      {std::string("\x1f\x8b garbage"), "expected 'HIERARCHY'"},
      // Found by the fuzzer: finite values whose sum (channels added to the OFFSET) is not.
      {"HIERARCHY\nROOT a\n{\nOFFSET 3e38 0 0\nCHANNELS 6 Xposition Yposition Zposition "
       "Xrotation Yrotation Zrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n"
       "3e38 0 0 0 0 0\n-3e38 0 0 0 0 0\n",
       "non-finite"},
  };
  for (const Case& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_NE(e.find(c.expect), std::string::npos) << "got: '" << e << "' want: " << c.expect;
    EXPECT_EQ(e.rfind("bad.bvh", 0), 0u) << e;
  }
}

TEST(Bvh, PositionChannelModes) {
  // Root OFFSET 100 up, channels near 0: the CC3 case, where channels add to the offset.
  const std::string cc3 = replace(kSmall, "OFFSET 0 0 0", "OFFSET 0 100 0");
  EXPECT_NEAR(parse_bvh(cc3, "a.bvh").motion.root_translation[0].y(), 102.0f, 1e-4f);
  BvhImportOptions replace_opt;
  replace_opt.positions = PositionChannels::kReplaceOffset;
  EXPECT_NEAR(parse_bvh(cc3, "a.bvh", replace_opt).motion.root_translation[0].y(), 2.0f, 1e-4f);
  // Channels that hover at the offset already hold it: the Bandai case.
  const std::string bandai = replace(kSmall, "OFFSET 0 0 0", "OFFSET 1 2 3");
  EXPECT_NEAR(parse_bvh(bandai, "b.bvh").motion.root_translation[0].y(), 2.0f, 1e-4f);
}

// Every BVH in the shared data imports, and export re-imports to the same joint positions.
std::vector<fs::path> all_bvh_files() {
  std::vector<fs::path> files;
  const fs::path root = kData / "motion";
  if (!fs::exists(root)) return files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    const std::string n = e.path().filename().string();
    if (n.ends_with(".bvh") || n.ends_with(".bvh.gz")) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(BvhData, EveryFileInSharedDataImports) {
  const auto files = all_bvh_files();
  ASSERT_GE(files.size(), 1200u) << "shared data missing under " << kData;
  long frames = 0;
  for (const auto& f : files) {
    const BvhClip c = import_bvh(f);
    EXPECT_GT(c.motion.num_frames, 0) << f;
    EXPECT_GE(c.skeleton.size(), 20) << f;
    frames += c.motion.num_frames;
  }
  // The counts in shared/data/motion/README.md: 31,914 + 132,452 + 2 x 27,495, plus CC3 9,007.
  EXPECT_EQ(frames, 31914 + 132452 + 2 * 27495 + 9007);
}

float skeleton_height(const std::vector<Vec3>& p, int joints) {
  float lo = 1e30f, hi = -1e30f;
  for (int j = 0; j < joints; ++j) {
    lo = std::min(lo, p[static_cast<std::size_t>(j)].y());
    hi = std::max(hi, p[static_cast<std::size_t>(j)].y());
  }
  return hi - lo;
}

TEST(BvhData, ExportReimportsToSameJointPositions) {
  const fs::path motion = kData / "motion";
  for (const char* rel : {"cmu/60/60_01_scaled.bvh.gz", "cmu-05-cc3/005_02.bvh.gz",
                          "bandai-1/data/dataset-1_dance-short_normal_001.bvh.gz"}) {
    const BvhClip a = import_bvh(motion / rel);
    const Motion m = a.motion.slice(0, std::min(a.motion.num_frames, 300));
    BvhImportOptions opt;
    opt.positions = PositionChannels::kReplaceOffset;  // what the exporter writes
    const BvhClip b = parse_bvh(write_bvh(a.skeleton, m), "roundtrip.bvh", opt);
    ASSERT_EQ(b.skeleton.size(), a.skeleton.size());
    ASSERT_EQ(b.skeleton.sites.size(), a.skeleton.sites.size());
    const auto pa = joint_positions(a.skeleton, m);
    const auto pb = joint_positions(b.skeleton, b.motion);
    const float height = skeleton_height(pa, a.skeleton.size());
    ASSERT_GT(height, 0.0f);
    float worst = 0.0f;
    for (std::size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, (pa[i] - pb[i]).norm());
    EXPECT_LE(worst, 1e-4f * height) << rel << " worst " << worst << " height " << height;
  }
}

}  // namespace
}  // namespace dancecraft::motion
