#include "dancecraft/motion/humanoid_names.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "dancecraft/core/error.hpp"

namespace dancecraft::motion {
namespace {

namespace fs = std::filesystem;
using namespace canonical;
const fs::path kAvatars = fs::path(DANCECRAFT_TEST_DATA) / "avatars";

// The joint names of an avatar's bone list (name<TAB>parent<TAB>x y z...).
std::vector<std::string> bone_list(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> names;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') names.push_back(line.substr(0, line.find('\t')));
  return names;
}

std::string bone_of(const HumanoidGuess& g, const std::vector<std::string>& names, int joint) {
  const int b = g.bone[static_cast<std::size_t>(joint)];
  return b < 0 ? "" : names[static_cast<std::size_t>(b)];
}

TEST(HumanoidNames, NamesSplitIntoSideAndBase) {
  const auto check = [](std::string_view name, Side side, std::string_view base) {
    const SplitName s = split_bone_name(name);
    EXPECT_EQ(s.side, side) << name;
    EXPECT_EQ(s.base, base) << name;
  };
  check("mixamorig:LeftForeArm", Side::kLeft, "forearm");
  check("upperarm_r", Side::kRight, "upperarm");
  check("UpperArm.L", Side::kLeft, "upperarm");
  check("thigh.l_Armature", Side::kLeft, "thigh");
  check("Spine1", Side::kNone, "spine1");
  check("LeftUpLeg", Side::kLeft, "upleg");
  check("leftUpperArm", Side::kLeft, "upperarm");
  check("leftover", Side::kNone, "leftover");  // "left" only as a word
  check("Left leg", Side::kLeft, "leg");
  check("hand left", Side::kLeft, "hand");
  check("spine.001", Side::kNone, "spine001");
}

TEST(HumanoidNames, SharedAvatarsMapToTheRightBones) {
  const std::map<std::string, std::map<int, std::string>> expected = {
      {"m2m-quaternius-male",
       {{kHips, "pelvis"},
        {kChest, "spine_02"},
        {kLeftUpperArm, "upperarm_l"},
        {kRightToes, "ball_r"}}},
      {"rpm-brunette-tpose",
       {{kHips, "Hips"},
        {kUpperChest, "Spine2"},
        {kLeftUpperArm, "LeftArm"},
        {kLeftLowerLeg, "LeftLeg"}}},
      {"quaternius-rpg-monk",
       {{kHips, "Hips"}, {kChest, "Torso"}, {kLeftHand, "Fist.L"}, {kRightUpperLeg, "UpperLeg.R"}}},
      {"orangejuice-male-base",
       {{kHips, "spine"},
        {kSpine, "spine.001"},
        {kHead, "spine.005"},
        {kLeftLowerArm, "forearm.L"},
        {kLeftLowerLeg, "shin.L"}}},
      {"valid-black-m1-casual",
       {{kHips, "Hips"}, {kLeftHand, "LeftHand"}, {kRightFoot, "RightFoot"}}},
  };
  for (const auto& [avatar, bones] : expected) {
    const fs::path file = kAvatars / (avatar + ".bones.txt");
    if (!fs::exists(file)) continue;
    const std::vector<std::string> names = bone_list(file);
    const HumanoidGuess g = require_humanoid(names, avatar);
    for (const auto& [joint, bone] : bones)
      EXPECT_EQ(bone_of(g, names, joint), bone) << avatar << " " << joint_name(joint);
    EXPECT_LE(g.missing.size(), 4u) << avatar;
    std::set<int> used;
    for (const int b : g.bone) {
      if (b >= 0) {
        EXPECT_TRUE(used.insert(b).second) << avatar << ": one bone for two joints";
      }
    }
  }
}

TEST(HumanoidNames, MixamoPrefixMapsLikeWithout) {
  const fs::path file = kAvatars / "rpm-brunette-tpose.bones.txt";
  if (!fs::exists(file)) GTEST_SKIP();
  const std::vector<std::string> plain = bone_list(file);
  std::vector<std::string> prefixed;
  for (const std::string& n : plain) prefixed.push_back("mixamorig:" + n);
  const HumanoidGuess a = guess_humanoid(plain), b = guess_humanoid(prefixed);
  EXPECT_EQ(a.bone, b.bone);
  EXPECT_TRUE(a.lacking.empty());
}

TEST(HumanoidNames, ARigItCannotReadIsAClearErrorNamingTheAvatar) {
  try {
    const std::vector<std::string> names = {"Cube", "Light"};
    require_humanoid(names, "box.glb");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("box.glb: not a humanoid rig"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("no bone for hips"), std::string::npos) << e.what();
  }
  const fs::path cesium = kAvatars / "khronos-cesiumman.bones.txt";
  if (fs::exists(cesium)) {
    EXPECT_THROW(require_humanoid(bone_list(cesium), "CesiumMan"), Error);
  }
}

TEST(HumanoidNames, EverySharedBoneListIsReadOrRefused) {
  if (!fs::exists(kAvatars)) GTEST_SKIP();
  int read = 0;
  for (const auto& e : fs::directory_iterator(kAvatars)) {
    if (!e.path().string().ends_with(".bones.txt")) continue;
    const HumanoidGuess g = guess_humanoid(bone_list(e.path()));
    read += g.lacking.empty();
  }
  EXPECT_GE(read, 13);  // all but CesiumMan's COLLADA names and the hand-written VRM 1.0 rig
}

}  // namespace
}  // namespace dancecraft::motion
