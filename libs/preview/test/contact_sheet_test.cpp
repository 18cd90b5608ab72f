#include "dancecraft/preview/contact_sheet.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/bvh.hpp"

namespace dancecraft::preview {
namespace {

namespace fs = std::filesystem;
const fs::path kData = DANCECRAFT_TEST_DATA;

// A T-posed figure 1.7 m tall standing on the floor, facing +Z: arms along x at y = 1.5,
// legs straight down to ankles at y = 0.05, toe tips forward (+Z) on the floor. Left and
// right joints are named in three different conventions on purpose.
motion::Skeleton test_figure() {
  motion::Skeleton s;
  const int hips = s.add_joint("Hips", -1, Vec3::Zero());
  const int spine = s.add_joint("Spine", hips, Vec3(0, 0.3f, 0));
  const int neck = s.add_joint("Neck", spine, Vec3(0, 0.2f, 0));
  s.sites.push_back({"head_top", neck, Vec3(0, 0.2f, 0)});
  const int l_shoulder = s.add_joint("lShldr", neck, Vec3(0.2f, 0, 0));
  s.sites.push_back({"l_hand", l_shoulder, Vec3(0.4f, 0, 0)});
  const int r_shoulder = s.add_joint("RightArm", neck, Vec3(-0.2f, 0, 0));
  s.sites.push_back({"r_hand", r_shoulder, Vec3(-0.4f, 0, 0)});
  for (const char side : {'L', 'R'}) {
    const float x = side == 'L' ? 0.1f : -0.1f;
    const std::string suffix = std::string("_") + side;
    const int up = s.add_joint("UpperLeg" + suffix, hips, Vec3(x, 0, 0));
    const int low = s.add_joint("LowerLeg" + suffix, up, Vec3(0, -0.5f, 0));
    const int foot = s.add_joint("Foot" + suffix, low, Vec3(0, -0.45f, 0));
    s.sites.push_back({"toe" + suffix, foot, Vec3(0, -0.05f, 0.15f)});
  }
  return s;
}

// Identity rotations with the hips 1 m up; `frames` frames at 10 fps.
motion::Motion standing(const motion::Skeleton& s, int frames) {
  motion::Motion m = motion::Motion::with_size(frames, s.size(), 10.0f);
  for (Vec3& t : m.root_translation) t = Vec3(0, 1.0f, 0);
  return m;
}

// ---- pixel classes ---------------------------------------------------------------------

int red(std::uint32_t p) { return static_cast<int>((p >> 16) & 0xff); }
int green(std::uint32_t p) { return static_cast<int>((p >> 8) & 0xff); }
int blue(std::uint32_t p) { return static_cast<int>(p & 0xff); }
bool is_left_colour(std::uint32_t p) { return blue(p) > 180 && red(p) < 90; }
bool is_right_colour(std::uint32_t p) { return red(p) > 180 && blue(p) < 90 && green(p) < 90; }
bool is_mid_colour(std::uint32_t p) {
  return red(p) < 150 && std::abs(red(p) - green(p)) < 12 && std::abs(green(p) - blue(p)) < 12;
}
bool is_background(std::uint32_t p) { return (p & 0xffffff) == 0xffffff; }

// A rectangle of the sheet, below each cell's label band so text never counts as figure.
struct Box {
  int x0, y0, x1, y1;  // half-open
};
Box figure_area(int col, int row, int cell) {
  return {col * cell + 3, kHeaderPx + row * cell + cell / 8, (col + 1) * cell - 3,
          kHeaderPx + (row + 1) * cell - 3};
}

template <class Pred>
int count_in(const Image& img, const Box& b, Pred pred) {
  int n = 0;
  for (int y = b.y0; y < b.y1; ++y)
    for (int x = b.x0; x < b.x1; ++x) n += pred(img.at(x, y)) ? 1 : 0;
  return n;
}

// Row with the most floor-coloured (brownish) pixels in the box.
int floor_row(const Image& img, const Box& b) {
  int best = -1, best_n = 0;
  for (int y = b.y0; y < b.y1; ++y) {
    int n = 0;
    for (int x = b.x0; x < b.x1; ++x) {
      const auto p = img.at(x, y);
      n += (red(p) > blue(p) + 30 && green(p) > blue(p) + 15 && red(p) < 220) ? 1 : 0;
    }
    if (n > best_n) best = y, best_n = n;
  }
  return best;
}

// ---- names and frames -------------------------------------------------------------------

TEST(SideOf, ReadsTheCommonNamingConventions) {
  for (const char* n :
       {"LeftArm", "mixamorig:LeftHand", "left_hip", "UpperArm_L", "Toes_L", "DEF-upper_arm.L",
        "thigh.L.001", "CC_Base_L_Thigh", "upperarm_l", "L_Hip", "lShldr", "lThigh", "leftEye"})
    EXPECT_EQ(side_of(n), Side::kLeft) << n;
  for (const char* n : {"RightUpLeg", "RIGHT_FOOT", "LowerLeg_R", "calf_r", "DEF-shin.R",
                        "CC_Base_R_Hand", "rButtock", "rForeArm"})
    EXPECT_EQ(side_of(n), Side::kRight) << n;
  for (const char* n : {"Hips", "hip", "joint_Root", "root", "Spine", "spine_01", "LOWERBACK",
                        "lowerback", "Neck", "Head", "CC_Base_Pelvis", "Lhip", ""})
    EXPECT_EQ(side_of(n), Side::kMid) << n;
}

TEST(BodyRoot, SkipsASingleChildCarrierAboveTheHips) {
  motion::Skeleton bandai;
  bandai.add_joint("joint_Root", -1, Vec3::Zero());
  const int hips = bandai.add_joint("Hips", 0, Vec3(0, 0.9f, 0));
  bandai.add_joint("Spine", hips, Vec3(0, 0.1f, 0));
  bandai.add_joint("UpperLeg_L", hips, Vec3(0.1f, 0, 0));
  EXPECT_EQ(body_root(bandai), hips);
  EXPECT_EQ(body_root(test_figure()), 0);

  motion::Skeleton chain;  // never branches: drawn whole, from the root
  chain.add_joint("a", -1, Vec3::Zero());
  chain.add_joint("b", 0, Vec3(1, 0, 0));
  EXPECT_EQ(body_root(chain), 0);
  EXPECT_EQ(body_root(motion::Skeleton{}), -1);
}

TEST(SheetFrames, SpreadsCountEvenlyIncludingBothEnds) {
  const motion::Skeleton s = test_figure();
  const motion::Motion m = standing(s, 100);
  ContactSheetOptions o;
  o.count = 5;
  EXPECT_EQ(sheet_frames(m, o), (std::vector<int>{0, 25, 50, 74, 99}));
  o.first_frame = 5;
  o.last_frame = 7;
  o.count = 10;  // more cells than frames: each frame once
  EXPECT_EQ(sheet_frames(m, o), (std::vector<int>{5, 6, 7}));
  o.count = 1;
  EXPECT_EQ(sheet_frames(m, o), (std::vector<int>{5}));
}

TEST(SheetFrames, StrideTakesEveryNthFrame) {
  const motion::Skeleton s = test_figure();
  const motion::Motion m = standing(s, 100);
  ContactSheetOptions o;
  o.first_frame = 10;
  o.stride = 30;
  EXPECT_EQ(sheet_frames(m, o), (std::vector<int>{10, 40, 70}));
}

TEST(SheetFrames, InvalidRangesThrow) {
  const motion::Skeleton s = test_figure();
  const motion::Motion m = standing(s, 20);
  auto throws = [&](auto edit) {
    ContactSheetOptions o;
    edit(o);
    EXPECT_THROW(sheet_frames(m, o), Error);
    EXPECT_THROW(render_contact_sheet_image(s, m, o), Error);
  };
  throws([](ContactSheetOptions& o) { o.first_frame = -1; });
  throws([](ContactSheetOptions& o) { o.first_frame = 10, o.last_frame = 9; });
  throws([](ContactSheetOptions& o) { o.last_frame = 20; });
  throws([](ContactSheetOptions& o) { o.first_frame = 20; });
  throws([](ContactSheetOptions& o) { o.count = 0; });
  throws([](ContactSheetOptions& o) { o.stride = -2; });
  throws([](ContactSheetOptions& o) { o.columns = 0; });
  throws([](ContactSheetOptions& o) { o.cell_px = 10; });
  EXPECT_THROW(sheet_frames(motion::Motion::with_size(0, s.size(), 30), {}), Error);
}

TEST(ContactSheet, RejectsAMotionForAnotherSkeleton) {
  const motion::Skeleton s = test_figure();
  const motion::Motion m = motion::Motion::with_size(3, s.size() - 1, 30);
  EXPECT_THROW(render_contact_sheet_image(s, m, {}), Error);
}

TEST(ContactSheet, RefusesSheetsTooLargeToAllocate) {
  const motion::Skeleton s = test_figure();
  ContactSheetOptions o;
  o.columns = 100;
  o.cell_px = 400;
  o.count = 100;
  EXPECT_THROW(render_contact_sheet_image(s, standing(s, 100), o), Error);
}

// ---- pictures -----------------------------------------------------------------------------

TEST(ContactSheet, ImageHasTheRequestedSize) {
  const motion::Skeleton s = test_figure();
  const motion::Motion m = standing(s, 50);
  ContactSheetOptions o;
  o.columns = 4;
  o.cell_px = 100;
  o.count = 10;  // 3 rows of 4
  Image img = render_contact_sheet_image(s, m, o);
  EXPECT_EQ(img.width, 400);
  EXPECT_EQ(img.height, kHeaderPx + 300);
  EXPECT_EQ(img.pixels.size(), 400u * (kHeaderPx + 300));
  o.front_and_side = true;  // the side views add as many rows again
  img = render_contact_sheet_image(s, m, o);
  EXPECT_EQ(img.height, kHeaderPx + 600);
  o.count = 2;  // fewer frames than columns: the sheet narrows
  img = render_contact_sheet_image(s, m, o);
  EXPECT_EQ(img.width, 200);
}

TEST(ContactSheet, FrontViewPutsTheLeftSideOnTheRightInBlue) {
  const motion::Skeleton s = test_figure();
  ContactSheetOptions o;
  o.cell_px = 200;
  o.count = 1;
  const Image img = render_contact_sheet_image(s, standing(s, 1), o);
  const Box cell = figure_area(0, 0, 200);
  const int centre = 100;
  const Box left_half{cell.x0, cell.y0, centre - 2, cell.y1};
  const Box right_half{centre + 2, cell.y0, cell.x1, cell.y1};
  // The character's left (blue) is on the image's right, and only there.
  EXPECT_GT(count_in(img, right_half, is_left_colour), 200);
  EXPECT_EQ(count_in(img, left_half, is_left_colour), 0);
  EXPECT_GT(count_in(img, left_half, is_right_colour), 200);
  EXPECT_EQ(count_in(img, right_half, is_right_colour), 0);
  // The spine and neck are grey on the centre column.
  EXPECT_GT(count_in(img, Box{centre - 2, cell.y0, centre + 3, cell.y1}, is_mid_colour), 40);
  // Background around the figure.
  EXPECT_GT(count_in(img, cell, is_background), 200 * 150 / 2);
}

TEST(ContactSheet, FeetStandOnTheFloorLineAndTheHeadIsOnTop) {
  const motion::Skeleton s = test_figure();
  ContactSheetOptions o;
  o.cell_px = 200;
  o.count = 1;
  const Image img = render_contact_sheet_image(s, standing(s, 1), o);
  const Box cell = figure_area(0, 0, 200);
  const int floor = floor_row(img, cell);
  ASSERT_GT(floor, cell.y0);
  int lowest_leg = -1, highest_coloured = img.height, highest_mid = img.height;
  for (int y = cell.y0; y < cell.y1; ++y)
    for (int x = cell.x0; x < cell.x1; ++x) {
      const auto p = img.at(x, y);
      const bool coloured = is_left_colour(p) || is_right_colour(p);
      if (coloured) lowest_leg = std::max(lowest_leg, y);
      if (coloured) highest_coloured = std::min(highest_coloured, y);
      if (is_mid_colour(p)) highest_mid = std::min(highest_mid, y);
    }
  EXPECT_NEAR(lowest_leg, floor, 3);         // toes touch the floor line
  EXPECT_LT(highest_mid, highest_coloured);  // the grey head is above the arms
}

TEST(ContactSheet, EveryCellSharesScaleAndFloorAndCentresOnTheHips) {
  const motion::Skeleton s = test_figure();
  motion::Motion m = standing(s, 2);
  m.root_translation[1] = Vec3(3.0f, 1.0f, -2.0f);  // travelled 3 m sideways
  m.rotation(1, s.find("lShldr")) = Quat(Eigen::AngleAxisf(kPi / 2, Vec3::UnitZ()));  // arm up
  ContactSheetOptions o;
  o.cell_px = 160;
  o.count = 2;
  const Image img = render_contact_sheet_image(s, m, o);
  // Below the arms the two cells match: same floor row, same scale, and the travelled
  // figure is re-centred on its hips. (Within 2 levels: 3.1f - 3.0f is not exactly 0.1f,
  // which may shift antialiasing by a hair.)
  auto close = [](std::uint32_t a, std::uint32_t b) {
    return std::abs(red(a) - red(b)) <= 2 && std::abs(green(a) - green(b)) <= 2 &&
           std::abs(blue(a) - blue(b)) <= 2;
  };
  for (int y = kHeaderPx + 160 / 2; y < kHeaderPx + 160; ++y)
    for (int x = 0; x < 160; ++x)
      ASSERT_TRUE(close(img.at(x, y), img.at(x + 160, y)))
          << x << "," << y << std::hex << " " << img.at(x, y) << " " << img.at(x + 160, y);
  // The raised left arm reaches above the head in the second cell only.
  const Box top{160 + 3, kHeaderPx + 160 / 8, 320 - 3, kHeaderPx + 160 / 4};
  EXPECT_GT(count_in(img, top, is_left_colour), 0);
}

TEST(ContactSheet, SideViewShowsTheToesForwardAndTheNearSideOnTop) {
  const motion::Skeleton s = test_figure();
  ContactSheetOptions o;
  o.cell_px = 200;
  o.count = 1;
  o.front_and_side = true;
  const Image img = render_contact_sheet_image(s, standing(s, 1), o);
  const Box side = figure_area(0, 1, 200);
  const int floor = floor_row(img, side);
  const int centre = 100;
  // Toes point +Z, which the side view draws to the right of the ankle.
  const Box near_floor_ahead{centre + 6, floor - 8, side.x1, floor + 1};
  const Box near_floor_behind{side.x0, floor - 8, centre - 6, floor + 1};
  auto coloured = [](std::uint32_t p) { return is_left_colour(p) || is_right_colour(p); };
  EXPECT_GT(count_in(img, near_floor_ahead, coloured), 10);
  EXPECT_EQ(count_in(img, near_floor_behind, coloured), 0);
  // Seen from -X the right leg is nearer and hides the left one behind it.
  EXPECT_GT(count_in(img, side, is_right_colour), 4 * count_in(img, side, is_left_colour));
}

TEST(ContactSheet, TitleIsDrawnInTheHeader) {
  const motion::Skeleton s = test_figure();
  ContactSheetOptions o;
  o.count = 2;
  o.title = "salsa take 1";
  const Image with = render_contact_sheet_image(s, standing(s, 2), o);
  o.title.clear();
  const Image without = render_contact_sheet_image(s, standing(s, 2), o);
  ASSERT_EQ(with.width, without.width);
  const auto header_end = static_cast<std::ptrdiff_t>(with.width) * kHeaderPx;
  EXPECT_FALSE(
      std::equal(with.pixels.begin(), with.pixels.begin() + header_end, without.pixels.begin()));
  // Only the header changes.
  EXPECT_TRUE(std::equal(with.pixels.begin() + header_end, with.pixels.end(),
                         without.pixels.begin() + header_end));
}

// ---- real data ----------------------------------------------------------------------------

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(ContactSheet, WritesAPngOfARealClip) {
  const fs::path bvh = kData / "motion/cmu/60/60_01_scaled.bvh.gz";
  ASSERT_TRUE(fs::exists(bvh)) << "shared data missing: " << bvh;
  const motion::BvhClip clip = motion::import_bvh(bvh, {.fps = 60.0f, .scale = 1.28f});
  ContactSheetOptions o;
  o.columns = 4;
  o.cell_px = 120;
  o.last_frame = 239;
  o.count = 8;
  o.front_and_side = true;
  o.title = "cmu 60_01";
  const fs::path out = fs::temp_directory_path() / "dancecraft_contact_sheet_test.png";
  fs::remove(out);
  render_contact_sheet(clip.skeleton, clip.motion, o, out);
  const std::string png = read_bytes(out);
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  fs::remove(out);
}

TEST(StackVertically, KeepsEachImageBelowTheLastAndPadsTheNarrowerOnes) {
  const motion::Skeleton s = test_figure();
  ContactSheetOptions wide, narrow;
  wide.cell_px = 80;
  wide.columns = 3;
  wide.count = 3;
  narrow = wide;
  narrow.count = 1;
  const Image a = render_contact_sheet_image(s, standing(s, 3), wide);
  const Image b = render_contact_sheet_image(s, standing(s, 3), narrow);
  const Image both = stack_vertically({a, b});
  ASSERT_EQ(both.width, a.width);
  ASSERT_EQ(both.height, a.height + b.height);
  EXPECT_EQ(both.at(a.width / 2, a.height / 2), a.at(a.width / 2, a.height / 2));
  EXPECT_EQ(both.at(b.width / 2, a.height + b.height / 2), b.at(b.width / 2, b.height / 2));
  EXPECT_EQ(both.at(a.width - 1, a.height + b.height - 1), 0xffffffffu);  // padding is background
  EXPECT_THROW(stack_vertically({}), Error);
  // And it writes as a PNG of that size (width and height sit at bytes 16..23, big-endian).
  const fs::path out = fs::temp_directory_path() / "dancecraft_stack_test.png";
  write_png(both, out);
  const std::string png = read_bytes(out);
  ASSERT_GT(png.size(), 24u);
  const auto be32 = [&](std::size_t i) {
    return (static_cast<unsigned char>(png[i]) << 24) |
           (static_cast<unsigned char>(png[i + 1]) << 16) |
           (static_cast<unsigned char>(png[i + 2]) << 8) | static_cast<unsigned char>(png[i + 3]);
  };
  EXPECT_EQ(be32(16), both.width);
  EXPECT_EQ(be32(20), both.height);
  fs::remove(out);
  EXPECT_THROW(write_png(Image{}, out), Error);
}

TEST(ContactSheet, PngWriteToAMissingFolderThrows) {
  const motion::Skeleton s = test_figure();
  EXPECT_THROW(render_contact_sheet(s, standing(s, 1), {}, "/nonexistent-dir/x/sheet.png"), Error);
}

}  // namespace
}  // namespace dancecraft::preview
