#include "dancecraft/motion/rig_structure.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/gltf.hpp"
#include "dancecraft/motion/gltf_export.hpp"
#include "dancecraft/motion/humanoid_names.hpp"
#include "glb_chunks.hpp"

// The same checks as web/test/rig-structure.test.js: the shared avatars' bone lists
// (shared/data/avatars/*.bones.txt: name, parent, rest position, and for the VRM files the
// humanoid bone the file itself names), and skeletons built here.

namespace dancecraft::motion {
namespace {

namespace fs = std::filesystem;
using namespace canonical;
using nlohmann::json;
using test::glb_json;
using test::with_json;
const fs::path kAvatars = fs::path(DANCECRAFT_TEST_DATA) / "avatars";

struct BoneList {
  std::vector<RigJoint> joints;
  std::map<std::string, std::string> vrm;  // VRM humanoid bone -> bone name
};

BoneList read_list(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::istringstream s(line);
    for (std::string c; std::getline(s, c, '\t');) cells.push_back(c);
    rows.push_back(cells);
  }
  std::map<std::string, int> index;
  for (std::size_t i = 0; i < rows.size(); ++i) index[rows[i][0]] = static_cast<int>(i);
  BoneList out;
  for (const auto& r : rows) {
    RigJoint j;
    j.name = r[0];
    j.parent = r[1] == "-" ? -1 : index.at(r[1]);
    std::istringstream p(r[2]);
    p >> j.position.x() >> j.position.y() >> j.position.z();
    out.joints.push_back(j);
    if (r.size() > 3 && !r[3].empty()) out.vrm[r[3]] = r[0];
  }
  return out;
}

std::vector<fs::path> bone_lists() {
  std::vector<fs::path> out;
  if (!fs::exists(kAvatars)) return out;
  for (const auto& e : fs::directory_iterator(kAvatars))
    if (e.path().string().ends_with(".bones.txt")) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::string bone_name(const RigMap& m, std::span<const RigJoint> joints, int joint) {
  const int b = m.bone[static_cast<std::size_t>(joint)];
  return b < 0 ? "" : joints[static_cast<std::size_t>(b)].name;
}

std::vector<std::string> names_of(std::span<const RigJoint> joints) {
  std::vector<std::string> out;
  for (const RigJoint& j : joints) out.push_back(j.name);
  return out;
}

std::string message_of(const auto& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// The joints a dance moves visibly: where the structure and the file's own map must agree.
constexpr int kLimbs[] = {kHead,          kLeftUpperArm,  kLeftLowerArm,  kLeftHand,
                          kRightUpperArm, kRightLowerArm, kRightHand,     kLeftUpperLeg,
                          kLeftLowerLeg,  kLeftFoot,      kRightUpperLeg, kRightLowerLeg,
                          kRightFoot,     kLeftShoulder,  kRightShoulder};

TEST(RigStructure, AllEighteenSharedAvatarsMapByStructureAloneAsTheirNamesOrVrmMapsSay) {
  const std::vector<fs::path> lists = bone_lists();
  if (lists.empty()) GTEST_SKIP() << "no " << kAvatars;
  EXPECT_EQ(lists.size(), 18u);
  int compared = 0;
  for (const fs::path& f : lists) {
    const std::string file = f.filename().string();
    SCOPED_TRACE(file);
    const BoneList list = read_list(f);
    RigMap m;
    ASSERT_NO_THROW(m = map_by_structure(list.joints, file));
    EXPECT_EQ(m.by, MappedBy::kStructure);
    std::set<int> used;
    int mapped = 0;
    for (const int b : m.bone)
      if (b >= 0) used.insert(b), ++mapped;
    EXPECT_EQ(static_cast<int>(used.size()), mapped) << "one bone per joint";
    std::map<std::string, std::string> truth = list.vrm;
    if (truth.empty()) {
      const std::vector<std::string> names = names_of(list.joints);
      const HumanoidGuess g = guess_humanoid(names);
      if (!g.lacking.empty()) continue;  // CesiumMan: no names to check against (below)
      for (int j = 0; j < kJointCount; ++j)
        if (g.bone[static_cast<std::size_t>(j)] >= 0)
          truth[std::string(joint_name(j))] = names[static_cast<std::size_t>(g.bone[j])];
    }
    for (const int j : kLimbs) {
      const std::string joint(joint_name(j));
      // Quaternius' IK feet hang from the root, not from the legs: no chain leads to them.
      if (m.bone[static_cast<std::size_t>(j)] < 0 && joint.ends_with("Foot") &&
          file.starts_with("quaternius-"))
        continue;
      if (const auto t = truth.find(joint); t != truth.end()) {
        EXPECT_EQ(bone_name(m, list.joints, j), t->second) << joint;
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 200);
}

TEST(RigStructure, AMirroredAvatarMapsItsLeftBonesRight) {
  const std::vector<fs::path> lists = bone_lists();
  if (lists.empty()) GTEST_SKIP() << "no " << kAvatars;
  for (const fs::path& f : lists) {
    SCOPED_TRACE(f.filename().string());
    const BoneList list = read_list(f);
    std::vector<RigJoint> mirrored = list.joints;
    for (RigJoint& j : mirrored) j.position.x() = -j.position.x();
    const RigMap a = map_by_structure(list.joints, "avatar"),
                 b = map_by_structure(mirrored, "mirrored");
    for (int j = 0; j < kJointCount; ++j)
      EXPECT_EQ(b.bone[static_cast<std::size_t>(mirror_joint(j))],
                a.bone[static_cast<std::size_t>(j)])
          << joint_name(j);
  }
}

TEST(RigStructure, CesiumManMapsByStructureLeftOnItsLeft) {
  const fs::path file = kAvatars / "khronos-cesiumman.bones.txt";
  if (!fs::exists(file)) GTEST_SKIP() << "no " << file;
  const std::vector<RigJoint> joints = read_list(file).joints;
  const RigMap m = map_rig(joints, "CesiumMan");
  EXPECT_EQ(m.by, MappedBy::kStructure);
  const auto name = [&](int j) { return bone_name(m, joints, j); };
  EXPECT_EQ(name(kHips), "Skeleton_torso_joint_1");
  EXPECT_EQ(name(kHead), "Skeleton_neck_joint_2");
  EXPECT_EQ(name(kLeftUpperArm), "Skeleton_arm_joint_L__4_");
  EXPECT_EQ(name(kRightHand), "Skeleton_arm_joint_R__3_");
  EXPECT_EQ(name(kLeftLowerLeg), "leg_joint_L_2");
  EXPECT_EQ(name(kRightFoot), "leg_joint_R_3");
  EXPECT_EQ(name(kRightToes), "leg_joint_R_5");
  EXPECT_EQ(m.missing, (std::vector<int>{kUpperChest, kLeftShoulder, kRightShoulder}));
}

TEST(RigStructure, NamesWinAndHipsThatCarryNoLegGiveWayToTheStructure) {
  const fs::path rpm_file = kAvatars / "rpm-brunette-tpose.bones.txt",
                 monk_file = kAvatars / "quaternius-rpg-monk.bones.txt";
  if (!fs::exists(rpm_file) || !fs::exists(monk_file)) GTEST_SKIP() << "no " << kAvatars;
  std::vector<RigJoint> rpm = read_list(rpm_file).joints;
  const HumanoidGuess g = guess_humanoid(names_of(rpm));
  RigMap m = map_rig(rpm, "rpm");
  EXPECT_EQ(m.by, MappedBy::kNames);
  EXPECT_EQ(m.bone, g.bone);
  // A joint the names miss is filled from the structure.
  const int toes = g.bone[kLeftToes];
  ASSERT_GE(toes, 0);
  rpm[static_cast<std::size_t>(toes)].name = "zz_end";
  m = map_rig(rpm, "rpm");
  EXPECT_EQ(m.by, MappedBy::kNames);
  EXPECT_EQ(m.bone[kLeftToes], toes);
  EXPECT_TRUE(m.missing.empty());

  // Quaternius' CharacterArmature: "Hips" is the spine's root, the legs hang from "Body".
  const std::vector<RigJoint> monk = read_list(monk_file).joints;
  m = map_rig(monk, "monk");
  EXPECT_EQ(m.by, MappedBy::kNames);
  EXPECT_EQ(bone_name(m, monk, kHips), "Body");
  EXPECT_EQ(bone_name(m, monk, kLeftFoot), "Foot.L");  // named, though no chain leads to it
  EXPECT_EQ(bone_name(m, monk, kLeftHand), "Fist.L");
  // As the GLB exporter maps it: the named hips stay (it carries the thighs with them).
  MapRigOptions keep;
  keep.hips_carry_legs = false;
  m = map_rig(monk, "monk", keep);
  EXPECT_EQ(m.bone, guess_humanoid(names_of(monk)).bone);
}

// A T-posed stick figure facing `facing` (a unit vector on the floor), with or without toes
// and collarbones, names carrying no meaning.
std::vector<RigJoint> stick(Vec3 facing = Vec3(0, 0, 1), bool toes = true,
                            bool collarbones = true) {
  const Vec3 left(facing.z(), 0, -facing.x());  // up x forward
  const auto at = [&](float l, float y, float f = 0) {
    return Vec3(left.x() * l + facing.x() * f, y, left.z() * l + facing.z() * f);
  };
  std::vector<RigJoint> j;
  const auto add = [&](int parent, const Vec3& position) {
    j.push_back({"b" + std::to_string(j.size()), parent, position, true});
    return static_cast<int>(j.size()) - 1;
  };
  const int hips = add(-1, at(0, 0.95f));
  const int spine = add(hips, at(0, 1.05f));
  const int chest = add(spine, at(0, 1.2f));
  const int upper = add(chest, at(0, 1.35f));
  const int neck = add(upper, at(0, 1.48f));
  const int head = add(neck, at(0, 1.58f));
  add(head, at(0, 1.78f));
  for (const float s : {1.0f, -1.0f}) {
    int p = upper;
    if (collarbones) p = add(p, at(0.03f * s, 1.44f));
    p = add(p, at(0.18f * s, 1.44f));
    p = add(p, at(0.46f * s, 1.44f));
    const int wrist = add(p, at(0.71f * s, 1.44f));
    for (int f = 0; f < 4; ++f) {
      const float z = 0.02f * (static_cast<float>(f) - 1.5f);
      add(add(wrist, at(0.8f * s, 1.44f, z)), at(0.88f * s, 1.44f, z));
    }
    int q = add(hips, at(0.09f * s, 0.9f));
    q = add(q, at(0.09f * s, 0.48f));
    q = add(q, at(0.09f * s, 0.08f));
    if (toes) add(q, at(0.09f * s, 0.02f, 0.13f));
  }
  return j;
}

int index_of(const std::string& name) { return name.empty() ? -1 : std::stoi(name.substr(1)); }

TEST(RigStructure, AStickFigureInAnyFacingMapsByItsShapeAlone) {
  const float h = std::sqrt(0.5f);
  for (const Vec3& facing : {Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(0, 0, -1), Vec3(h, 0, h)})
    for (const bool collarbones : {true, false}) {
      SCOPED_TRACE("facing " + std::to_string(facing.x()) + " " + std::to_string(facing.z()) +
                   (collarbones ? ", collarbones" : ""));
      const std::vector<RigJoint> j = stick(facing, true, collarbones);
      const RigMap m = map_by_structure(j, "stick");
      const auto name = [&](int joint) { return bone_name(m, j, joint); };
      EXPECT_EQ(name(kHips), "b0");
      EXPECT_EQ(name(kHead), "b5");
      const int arm = collarbones ? 8 : 7;  // after the head's end bone
      EXPECT_EQ(name(kLeftUpperArm), "b" + std::to_string(arm));
      EXPECT_EQ(name(kLeftLowerArm), "b" + std::to_string(arm + 1));
      EXPECT_EQ(name(kLeftHand), "b" + std::to_string(arm + 2));
      if (collarbones) {
        EXPECT_EQ(name(kLeftShoulder), "b7");
      }
      const int leg = index_of(name(kLeftUpperLeg));
      ASSERT_GE(leg, 0);
      const Vec3& p = j[static_cast<std::size_t>(leg)].position;
      EXPECT_GT(p.x() * facing.z() - p.z() * facing.x(), 0.0f) << "left leg on the left";
      EXPECT_EQ(name(kLeftFoot), "b" + std::to_string(leg + 2));
      EXPECT_EQ(name(kLeftToes), "b" + std::to_string(leg + 3));
    }
}

TEST(RigStructure, WithNoToesTheFigureFacesPlusZAsGltfCharactersDo) {
  const std::vector<RigJoint> j = stick(Vec3(0, 0, 1), false);
  const RigMap m = map_by_structure(j, "stick");
  const int leg = m.bone[kLeftUpperLeg];
  ASSERT_GE(leg, 0);
  EXPECT_GT(j[static_cast<std::size_t>(leg)].position.x(), 0.0f);
  EXPECT_GE(m.bone[kLeftFoot], 0);
  EXPECT_LT(m.bone[kLeftToes], 0);
}

TEST(RigStructure, UnskinnedControlBonesAreNotCandidates) {
  // A pole target hanging far out to one side would otherwise read as a third arm or a leg.
  std::vector<RigJoint> j = stick();
  j.push_back({"pole", 0, Vec3(0.4f, 0.5f, 1.2f), false});
  j.push_back({"ik", 0, Vec3(0.9f, 1.2f, 0), false});
  const RigMap m = map_by_structure(j, "stick");
  for (const int b : m.bone) {
    if (b >= 0) {
      EXPECT_NE(j[static_cast<std::size_t>(b)].name, "pole");
      EXPECT_NE(j[static_cast<std::size_t>(b)].name, "ik");
    }
  }
  // An IK chain beside a leg, reaching the floor: with its bones unweighted it is no leg.
  const std::vector<RigJoint> plain = stick();
  const RigMap want = map_by_structure(plain, "stick");
  j = plain;
  int p = 0;
  for (const float y : {0.6f, 0.3f, 0.0f}) {
    j.push_back({"ik_leg", p, Vec3(-0.5f, y, 0.3f), false});
    p = static_cast<int>(j.size()) - 1;
  }
  EXPECT_EQ(map_by_structure(j, "stick").bone, want.bone);
  for (RigJoint& r : j) r.weighted = true;
  // (weighted, the control chain would be a leg: it reaches lowest)
  EXPECT_EQ(bone_name(map_by_structure(j, "stick"), j, kRightUpperLeg), "ik_leg");
}

TEST(RigStructure, HostileOrBrokenSkeletonsAreRefusedNamingTheSourceNeverACrashOrAHang) {
  const float nan = std::numeric_limits<float>::quiet_NaN(),
              inf = std::numeric_limits<float>::infinity();
  std::vector<std::vector<RigJoint>> bad = {
      {},
      {{"a", -1, Vec3(0, nan, 0), true}},
      {{"a", -1, Vec3(inf, 0, 0), true}, {"b", 0, Vec3(0, 1, 0), true}},
      {{"a", 1, Vec3(0, 0, 0), true}, {"b", 0, Vec3(0, 1, 0), true}},  // a loop
  };
  std::vector<RigJoint> rope, no_tree, far_parents;
  for (int i = 0; i < 20; ++i) {
    rope.push_back(
        {"c" + std::to_string(i), i - 1, Vec3(0, 0.1f * static_cast<float>(i), 0), true});
    no_tree.push_back({"d" + std::to_string(i), -1, Vec3(static_cast<float>(i), 0, 0), true});
  }
  // Parents out of range (past the end, negative) are roots: no tree either.
  far_parents = stick();
  for (std::size_t i = 0; i < far_parents.size(); ++i)
    far_parents[i].parent = i % 2 ? 1000 + static_cast<int>(i) : -7;
  bad.push_back(rope);
  bad.push_back(no_tree);
  bad.push_back(far_parents);
  // A stick figure whose bones all loop into each other.
  std::vector<RigJoint> loops = stick();
  for (std::size_t i = 0; i < loops.size(); ++i)
    loops[i].parent = static_cast<int>((i + 1) % loops.size());
  bad.push_back(loops);
  for (const auto& b : bad) {
    const std::string m = message_of([&] { map_by_structure(b, "hostile.glb"); });
    EXPECT_TRUE(m.starts_with("hostile.glb: not a humanoid skeleton (")) << m;
  }
  EXPECT_EQ(message_of([&] { map_by_structure(bad[1], "hostile.glb"); }),
            "hostile.glb: not a humanoid skeleton (joint 0 has no finite position)");
  const std::vector<RigJoint> box = {{"Cube", -1, Vec3::Zero(), true}};
  const std::string both = message_of([&] { map_rig(box, "box.glb"); });
  EXPECT_NE(both.find("box.glb: not a humanoid rig"), std::string::npos) << both;
  EXPECT_NE(both.find("box.glb: not a humanoid skeleton (1 skinning joints)"), std::string::npos)
      << both;

  // Big, with a loop deep in it: answered quickly.
  std::vector<RigJoint> big = stick();
  for (int i = 0; i < 1900; ++i)
    big.push_back({"x" + std::to_string(i), static_cast<int>(big.size()) - 1,
                   Vec3(0, 2 + static_cast<float>(i) * 1e-3f, 0), true});
  big.back().parent = static_cast<int>(big.size()) - 10;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string m = message_of([&] { map_by_structure(big, "big.glb"); });
  EXPECT_TRUE(m.empty() || m.starts_with("big.glb: ")) << m;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  // Shapes that make the walks long: 2000 joints, a spine rising 2 m above a stick figure's
  // chest; a ladder of 400 rungs, each with two legs (every rung a candidate for the hips).
  std::vector<RigJoint> deep = stick(), ladder;
  for (int i = 0; deep.size() < kMaxStructureJoints; ++i)
    deep.push_back(
        {"s" + std::to_string(i), i == 0 ? 3 : static_cast<int>(deep.size()) - 1,
         Vec3(0.01f * static_cast<float>(i % 7), 1.4f + 1e-3f * static_cast<float>(i), 0), true});
  for (int r = 0; r < 400; ++r) {
    const float y = 0.01f * static_cast<float>(r) + 2.0f;
    const int rung = static_cast<int>(ladder.size());
    ladder.push_back({"r", r == 0 ? -1 : rung - 5, Vec3(0, y, 0), true});
    for (const float s : {1.0f, -1.0f}) {
      ladder.push_back({"k", rung, Vec3(0.1f * s, 1.0f, 0), true});
      ladder.push_back({"f", static_cast<int>(ladder.size()) - 1, Vec3(0.1f * s, 0, 0), true});
    }
  }
  for (const auto* shape : {&deep, &ladder}) {
    const auto t1 = std::chrono::steady_clock::now();
    const std::string e = message_of([&] { map_by_structure(*shape, "long.glb"); });
    EXPECT_TRUE(e.empty() || e.starts_with("long.glb: ")) << e;
    EXPECT_LT(std::chrono::steady_clock::now() - t1, std::chrono::seconds(5));
  }

  std::vector<RigJoint> huge = stick();
  for (int i = 0; i < 2000; ++i) huge.push_back({"y" + std::to_string(i), 0, Vec3(0, 1, 0), true});
  const std::string h = message_of([&] { map_by_structure(huge, "huge.glb"); });
  EXPECT_NE(h.find("huge.glb: not a humanoid skeleton ("), std::string::npos) << h;
  EXPECT_NE(h.find("more than 2000"), std::string::npos) << h;
  // Its names still map it.
  const RigMap shape = map_by_structure(stick(), "stick");
  for (int j = 0; j < kJointCount; ++j)
    if (shape.bone[static_cast<std::size_t>(j)] >= 0)
      huge[static_cast<std::size_t>(shape.bone[static_cast<std::size_t>(j)])].name = joint_name(j);
  const RigMap named = map_rig(huge, "huge.glb");
  EXPECT_EQ(named.by, MappedBy::kNames);
  EXPECT_EQ(named.bone, shape.bone);
}

// ---------------------------------------------------------------------------------------
// The importer's weights, which the GLB exporter gives the mapper

TEST(RigStructure, TheImporterSaysWhichJointsMoveAVertex) {
  GltfImportOptions weights;
  weights.read_skin_weights = true;
  const std::vector<std::byte> mannequin = mannequin_glb();
  EXPECT_TRUE(parse_glb(mannequin, "mannequin").weighted.empty());  // not asked for
  GltfRig rig = parse_glb(mannequin, "mannequin", weights);
  ASSERT_EQ(rig.weighted.size(), static_cast<std::size_t>(rig.skeleton.size()));
  EXPECT_EQ(std::count(rig.weighted.begin(), rig.weighted.end(), true), kJointCount);
  // A pole target under the hips, in a second skin that no mesh uses: it moves nothing.
  json doc = glb_json(mannequin);
  doc["nodes"].push_back({{"name", "pole"}, {"translation", {0.4, -0.4, 1.2}}});
  const int pole = static_cast<int>(doc["nodes"].size()) - 1;
  doc["nodes"][0]["children"].push_back(pole);
  doc["skins"].push_back({{"joints", {pole}}});
  rig = parse_glb(with_json(mannequin, doc), "pole.glb", weights);
  const int k = rig.skeleton.find("pole");
  ASSERT_GE(k, 0);
  ASSERT_EQ(rig.weighted.size(), static_cast<std::size_t>(rig.skeleton.size()));
  EXPECT_FALSE(rig.weighted[static_cast<std::size_t>(k)]);
  EXPECT_EQ(std::count(rig.weighted.begin(), rig.weighted.end(), true), kJointCount);
  // The shared avatars: skinned, so only their deforming bones count; every required joint
  // of their maps is among them.
  if (!fs::exists(kAvatars)) return;
  for (const auto& e : fs::directory_iterator(kAvatars)) {
    const std::string ext = e.path().extension().string();
    if (ext != ".glb" && ext != ".vrm") continue;
    SCOPED_TRACE(e.path().filename().string());
    const GltfRig r = import_gltf(e.path(), [] {
      GltfImportOptions o;
      o.read_skin_weights = true;
      o.load_animations = false;
      return o;
    }());
    ASSERT_EQ(r.weighted.size(), r.node_of_joint.size());
    const auto moving = std::count(r.weighted.begin(), r.weighted.end(), true);
    EXPECT_GT(moving, 8);
    std::cout << "[ weights  ] " << e.path().filename().string() << ": " << moving << " of "
              << r.weighted.size() << " joints move a vertex\n";
    // Mapped with those weights, as by the bone lists above: as the names or VRM maps say.
    std::vector<Transform> rest(static_cast<std::size_t>(r.skeleton.size()));
    rest_pose(r.skeleton, rest);
    std::vector<RigJoint> joints;
    for (std::size_t j = 0; j < rest.size(); ++j)
      joints.push_back(
          {r.skeleton.names[j], r.skeleton.parents[j], rest[j].translation, r.weighted[j]});
    const RigMap m = map_by_structure(joints, e.path().filename().string());
    std::array<int, kJointCount> truth{};
    if (!r.humanoid.empty()) {
      for (int j = 0; j < kJointCount; ++j)
        truth[static_cast<std::size_t>(j)] = r.humanoid_joint(joint_name(j));
    } else {
      const HumanoidGuess g = guess_humanoid(names_of(joints));
      if (!g.lacking.empty()) continue;
      truth = g.bone;
    }
    for (const int j : kLimbs) {
      const int want = truth[static_cast<std::size_t>(j)];
      if (m.bone[static_cast<std::size_t>(j)] < 0 && std::string(joint_name(j)).ends_with("Foot") &&
          e.path().filename().string().starts_with("quaternius-"))
        continue;
      if (want >= 0) {
        EXPECT_EQ(bone_name(m, joints, j), joints[static_cast<std::size_t>(want)].name)
            << joint_name(j);
      }
    }
  }
}

}  // namespace
}  // namespace dancecraft::motion
