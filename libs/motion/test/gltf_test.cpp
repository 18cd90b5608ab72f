#include "dancecraft/motion/gltf.hpp"

#include <gtest/gtest.h>
#include <meshoptimizer.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::motion {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
const fs::path kData = DANCECRAFT_TEST_DATA;
const fs::path kMesh2Motion = kData / "motion" / "mesh2motion";
const fs::path kAvatars = kData / "avatars";

std::vector<std::byte> file_bytes(const fs::path& p) {
  const std::string s = core::read_file(p);
  std::vector<std::byte> out(s.size());
  std::memcpy(out.data(), s.data(), s.size());
  return out;
}

void put_u32(std::vector<std::byte>& b, std::size_t at, std::uint32_t v) {
  std::memcpy(b.data() + at, &v, 4);
}
std::uint32_t get_u32(const std::vector<std::byte>& b, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

// The message of the Error that parsing throws, or "" when it succeeds.
std::string glb_error(const std::vector<std::byte>& bytes, std::string_view source,
                      const GltfImportOptions& o = {}) {
  try {
    parse_glb(bytes, source, o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::vector<Vec3> rest_positions(const Skeleton& s) {
  std::vector<Transform> w(static_cast<std::size_t>(s.size()));
  rest_pose(s, w);
  std::vector<Vec3> out;
  for (const Transform& t : w) out.push_back(t.translation);
  return out;
}

std::vector<Vec3> frame_positions(const Skeleton& s, const Motion& m, int f) {
  std::vector<Transform> w(static_cast<std::size_t>(s.size()));
  forward_kinematics(s, m, f, w);
  std::vector<Vec3> out;
  for (const Transform& t : w) out.push_back(t.translation);
  return out;
}

// Direction a figure faces, from its left and right joints, with Y up: left = up x forward.
Vec3 facing(const Vec3& left, const Vec3& right) {
  return (left - right).cross(Vec3::UnitY()).normalized();
}

struct Figure {
  std::string hips, head, left_arm, right_arm, foot, toe;
  std::vector<std::string> feet;  // candidates for the lowest foot joint
};

// Upright, metre-sized and facing +Z with its left on +X, as glTF prescribes.
void expect_standard_figure(const Skeleton& s, const std::vector<Vec3>& p, const Figure& f) {
  const auto at = [&](const std::string& name) {
    const int j = s.find(name);
    EXPECT_GE(j, 0) << name;
    return j < 0 ? Vec3(Vec3::Zero()) : p[static_cast<std::size_t>(j)];
  };
  float lowest = std::numeric_limits<float>::max();
  for (const std::string& n : f.feet) lowest = std::min(lowest, at(n).y());
  const Vec3 hips = at(f.hips);
  EXPECT_GT(hips.y() - lowest, 0.9f) << "hips " << hips.transpose();
  EXPECT_LT(hips.y() - lowest, 1.0f) << "hips " << hips.transpose();
  EXPECT_GT(at(f.head).y(), hips.y() + 0.4f);
  EXPECT_GT(at(f.left_arm).x(), hips.x() + 0.1f);
  EXPECT_LT(at(f.right_arm).x(), hips.x() - 0.1f);
  EXPECT_GT(facing(at(f.left_arm), at(f.right_arm)).z(), 0.95f);
  EXPECT_GT(at(f.toe).z(), at(f.foot).z() + 0.05f);  // toes point forward
}

const Figure kRigify{"DEF-hips",
                     "DEF-head",
                     "DEF-upper_arm.L",
                     "DEF-upper_arm.R",
                     "DEF-foot.L",
                     "DEF-toe.L",
                     {"DEF-foot.L", "DEF-foot.R", "DEF-toe.L", "DEF-toe.R"}};
const Figure kUe{"pelvis",
                 "head",
                 "upperarm_l",
                 "upperarm_r",
                 "foot_l",
                 "ball_l",
                 {"foot_l", "foot_r", "ball_l", "ball_r"}};

GltfRig timed_import(const fs::path& path) {
  const auto t0 = std::chrono::steady_clock::now();
  GltfRig rig = import_gltf(path);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[ timing   ] " << path.filename().string() << " imported in " << ms << " ms\n";
  return rig;
}

TEST(GltfMesh2Motion, BaseAnimationsHaveRigifyRigAndClips) {
  const GltfRig rig = timed_import(kMesh2Motion / "human-base-animations.glb");
  ASSERT_EQ(rig.skeleton.size(), 53);
  EXPECT_EQ(rig.skeleton.names[0], "root");
  EXPECT_GE(rig.skeleton.find("DEF-f_pinky.03.R"), 0);
  EXPECT_TRUE(rig.humanoid.empty());
  ASSERT_EQ(rig.animations.size(), 44u);
  const GltfAnimation* dance = rig.find_animation("Dance_Loop");
  ASSERT_NE(dance, nullptr);
  EXPECT_FLOAT_EQ(dance->motion.fps, 24.0f);
  EXPECT_EQ(dance->motion.num_frames, 25);
  EXPECT_NEAR(dance->motion.duration_s(), 1.0f, 1e-5f);
  // The hips move relative to the static `root` bone, so the clip carries joint offsets.
  EXPECT_FALSE(dance->motion.joint_translation.empty());

  expect_standard_figure(rig.skeleton, rest_positions(rig.skeleton), kRigify);
  const GltfAnimation* tpose = rig.find_animation("T-Pose");
  ASSERT_NE(tpose, nullptr);
  EXPECT_FLOAT_EQ(tpose->motion.fps, 24.0f);  // 2-key clip: the file's key rate
  expect_standard_figure(rig.skeleton, frame_positions(rig.skeleton, tpose->motion, 0), kRigify);
}

TEST(GltfMesh2Motion, AddonAnimationsHaveUeRigAndClipsStartingLate) {
  const GltfRig rig = timed_import(kMesh2Motion / "human-addon-animations.glb");
  ASSERT_EQ(rig.skeleton.size(), 66);
  EXPECT_EQ(rig.skeleton.names[0], "root");
  ASSERT_EQ(rig.animations.size(), 37u);
  const GltfAnimation* roll = rig.find_animation("Dance Body Roll");
  ASSERT_NE(roll, nullptr);
  const Motion& m = roll->motion;
  EXPECT_FLOAT_EQ(m.fps, 24.0f);
  EXPECT_NEAR(m.duration_s(), 6.5f, 1e-5f);
  EXPECT_EQ(m.num_frames, 157);
  // Keys start at t = 1/24: frame 0 holds the first key, the same as frame 1.
  float first_step = 0.0f, later_step = 0.0f;
  const auto p0 = frame_positions(rig.skeleton, m, 0);
  const auto p1 = frame_positions(rig.skeleton, m, 1);
  const auto p40 = frame_positions(rig.skeleton, m, 40);
  for (std::size_t j = 0; j < p0.size(); ++j) {
    first_step = std::max(first_step, (p1[j] - p0[j]).norm());
    later_step = std::max(later_step, (p40[j] - p1[j]).norm());
  }
  EXPECT_LT(first_step, 1e-6f);
  EXPECT_GT(later_step, 0.02f);
  for (const char* name : {"Dance Charleston", "Dance Reach Hip", "Rest Pose"})
    EXPECT_NE(rig.find_animation(name), nullptr) << name;

  expect_standard_figure(rig.skeleton, rest_positions(rig.skeleton), kUe);
  expect_standard_figure(
      rig.skeleton, frame_positions(rig.skeleton, rig.find_animation("Rest Pose")->motion, 0), kUe);
}

TEST(GltfMesh2Motion, OptionsSetRateAndSkipClips) {
  GltfImportOptions o;
  o.fps = 30.0f;
  const GltfRig rig = import_gltf(kMesh2Motion / "human-base-animations.glb", o);
  const GltfAnimation* dance = rig.find_animation("Dance_Loop");
  ASSERT_NE(dance, nullptr);
  EXPECT_EQ(dance->motion.num_frames, 31);
  o.load_animations = false;
  EXPECT_TRUE(import_gltf(kMesh2Motion / "human-base-animations.glb", o).animations.empty());
  o.fps = 0.0f;
  o.load_animations = true;
  EXPECT_THROW(import_gltf(kMesh2Motion / "rig-human.glb", o), Error);
}

// ---------------------------------------------------------------------------------------
// Avatars

struct BoneLine {
  std::string name, parent, vrm;
  Vec3 position;
};

// X.bones.txt: name<TAB>parent<TAB>x y z[<TAB>vrm bone]; '#' lines are comments.
std::vector<BoneLine> read_bones(const fs::path& path) {
  std::ifstream in(path);
  std::vector<BoneLine> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cols;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, '\t');) cols.push_back(c);
    if (cols.size() < 3) continue;
    BoneLine b{cols[0], cols[1], cols.size() > 3 ? cols[3] : "-", Vec3::Zero()};
    std::stringstream xyz(cols[2]);
    xyz >> b.position.x() >> b.position.y() >> b.position.z();
    out.push_back(b);
  }
  return out;
}

std::vector<fs::path> avatar_files() {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(kAvatars))
    if (e.path().extension() == ".glb" || e.path().extension() == ".vrm") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(GltfAvatars, EveryAvatarMatchesItsBoneList) {
  const auto files = avatar_files();
  ASSERT_EQ(files.size(), 18u);
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.filename().string());
    const GltfRig rig = import_gltf(file);
    fs::path list = file;
    list.replace_extension(".bones.txt");
    const auto bones = read_bones(list);
    ASSERT_FALSE(bones.empty());
    EXPECT_EQ(rig.skeleton.size(), static_cast<int>(bones.size()));
    EXPECT_EQ(rig.node_of_joint.size(), bones.size());
    EXPECT_EQ(rig.inverse_bind.size(), bones.size());
    const auto world = rest_positions(rig.skeleton);
    float worst = 0.0f;
    for (const BoneLine& b : bones) {
      const int j = rig.skeleton.find(b.name);
      ASSERT_GE(j, 0) << b.name;
      const int p = rig.skeleton.parents[static_cast<std::size_t>(j)];
      EXPECT_EQ(p < 0 ? "-" : rig.skeleton.names[static_cast<std::size_t>(p)], b.parent) << b.name;
      worst = std::max(worst, (world[static_cast<std::size_t>(j)] - b.position).norm());
      if (b.vrm != "-") {
        EXPECT_EQ(rig.humanoid_joint(b.vrm), j) << b.vrm;
      }
    }
    // bones.txt rounds to 0.1 mm; 1 mm allows for float sums over long chains.
    EXPECT_LT(worst, 1e-3f);
  }
}

TEST(GltfAvatars, VrmFilesGiveHumanoidMaps) {
  for (const char* name : {"godette.vrm", "cryptovoxels.vrm", "vrm1-debug-robot.vrm",
                           "vrm1-isbinary-test-skeleton.vrm"}) {
    SCOPED_TRACE(name);
    const GltfRig rig = import_gltf(kAvatars / name);
    EXPECT_GE(rig.humanoid.size(), 22u);
    for (const char* bone : {"hips", "spine", "head", "leftUpperArm", "rightUpperArm",
                             "leftUpperLeg", "rightFoot", "leftHand"})
      EXPECT_GE(rig.humanoid_joint(bone), 0) << bone;
    const auto p = rest_positions(rig.skeleton);
    const auto y = [&](const char* bone) {
      return p[static_cast<std::size_t>(rig.humanoid_joint(bone))].y();
    };
    EXPECT_GT(y("head"), y("hips"));
    EXPECT_GT(y("hips"), y("rightFoot"));
  }
  EXPECT_TRUE(import_gltf(kAvatars / "m2m-sintel.glb").humanoid.empty());
}

TEST(GltfAvatars, FacingDirectionsAsDocumented) {
  struct Case {
    const char* file;
    const char* left;
    const char* right;
    Vec3 facing;
  };
  const Vec3 z = Vec3::UnitZ(), x = Vec3::UnitX();
  const Case cases[] = {
      {"m2m-quaternius-male.glb", "upperarm_l", "upperarm_r", z},
      {"m2m-kenney-zombie.glb", "upperarm_l", "upperarm_r", z},
      {"m2m-rig-human-skeleton-only.glb", "upperarm_l", "upperarm_r", z},
      {"rpm-brunette-tpose.glb", "LeftArm", "RightArm", z},
      {"valid-asian-f1-casual.glb", "LeftArm", "RightArm", z},
      {"valid-black-m1-casual.glb", "LeftArm", "RightArm", z},
      {"khronos-cesiumman.glb", "Skeleton_arm_joint_L__4_", "Skeleton_arm_joint_R", z},
      {"quaternius-rpg-monk.glb", "UpperArm.L", "UpperArm.R", z},
      {"quaternius-orc.glb", "UpperArm.L", "UpperArm.R", z},
      {"orangejuice-male-base.glb", "upper_arm.L", "upper_arm.R", x},
      {"godette.vrm", "leftUpperArm", "rightUpperArm", -z},  // VRM 0.x faces -Z
      {"cryptovoxels.vrm", "leftUpperArm", "rightUpperArm", -z},
      {"vrm1-debug-robot.vrm", "leftUpperArm", "rightUpperArm", z},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const GltfRig rig = import_gltf(kAvatars / c.file);
    const auto joint = [&](const char* name) {
      const int j = rig.humanoid.empty() ? rig.skeleton.find(name) : rig.humanoid_joint(name);
      EXPECT_GE(j, 0) << name;
      return j;
    };
    const int l = joint(c.left), r = joint(c.right);
    if (l < 0 || r < 0) continue;
    const auto p = rest_positions(rig.skeleton);
    EXPECT_GT(facing(p[static_cast<std::size_t>(l)], p[static_cast<std::size_t>(r)]).dot(c.facing),
              0.95f);
  }
}

// The VALID avatars need EXT_meshopt_compression even for their inverse bind matrices.
// Decoded, world_j * inverse_bind_j must be one matrix for every joint (the bind pose is the
// rest pose); it is not the identity because gltfpack folds KHR_mesh_quantization's
// dequantization (here a 0.94 scale and an offset) into the inverse bind matrices.
TEST(GltfAvatars, ValidAvatarsDecodeMeshoptInverseBinds) {
  for (const char* name : {"valid-asian-f1-casual.glb", "valid-black-m1-casual.glb"}) {
    SCOPED_TRACE(name);
    const GltfRig rig = import_gltf(kAvatars / name);
    for (const char* ext : {"EXT_meshopt_compression", "KHR_mesh_quantization", "EXT_texture_webp"})
      EXPECT_NE(std::find(rig.extensions_required.begin(), rig.extensions_required.end(), ext),
                rig.extensions_required.end())
          << ext;
    std::vector<Transform> world(static_cast<std::size_t>(rig.skeleton.size()));
    rest_pose(rig.skeleton, world);
    const auto bind_shape = [&](std::size_t j) {
      Eigen::Matrix4f w = Eigen::Matrix4f::Identity();
      w.topLeftCorner<3, 3>() = world[j].rotation.toRotationMatrix();
      w.block<3, 1>(0, 3) = world[j].translation;
      return Eigen::Matrix4f(w * rig.inverse_bind[j]);
    };
    const Eigen::Matrix4f first = bind_shape(0);
    EXPECT_GT(first(0, 0), 0.5f);  // a real transform, not zeros from a failed decode
    float worst = 0.0f;
    for (std::size_t j = 1; j < world.size(); ++j)
      worst = std::max(worst, (bind_shape(j) - first).cwiseAbs().maxCoeff());
    EXPECT_LT(worst, 1e-4f);
  }
}

// ---------------------------------------------------------------------------------------
// Small files built here, to check sampling and every kind of bad input

// Assembles a GLB: arrays of floats go into one BIN buffer, each with a view and an accessor.
struct GlbBuilder {
  json doc = {{"asset", {{"version", "2.0"}}}};
  std::vector<unsigned char> bin;
  json extra_buffers = json::array();  // declared after the BIN buffer

  int add_view(const void* data, std::size_t bytes) {
    const std::size_t offset = bin.size();
    bin.resize(offset + (bytes + 3) / 4 * 4, 0);
    std::memcpy(bin.data() + offset, data, bytes);
    doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
    return static_cast<int>(doc["bufferViews"].size()) - 1;
  }
  int add(const std::vector<float>& values, const char* type, int width) {
    const int view = add_view(values.data(), values.size() * sizeof(float));
    doc["accessors"].push_back({{"bufferView", view},
                                {"componentType", 5126},
                                {"count", values.size() / static_cast<std::size_t>(width)},
                                {"type", type}});
    return static_cast<int>(doc["accessors"].size()) - 1;
  }
  std::vector<std::byte> glb() {
    json d = doc;
    if (!bin.empty()) {
      d["buffers"] = json::array({{{"byteLength", bin.size()}}});
      for (const json& extra : extra_buffers) d["buffers"].push_back(extra);
    }
    std::string text = d.dump();
    text.resize((text.size() + 3) / 4 * 4, ' ');
    const std::size_t total = 20 + text.size() + (bin.empty() ? 0 : 8 + bin.size());
    std::vector<std::byte> out(total);
    put_u32(out, 0, 0x46546C67u);
    put_u32(out, 4, 2);
    put_u32(out, 8, static_cast<std::uint32_t>(total));
    put_u32(out, 12, static_cast<std::uint32_t>(text.size()));
    put_u32(out, 16, 0x4E4F534Au);
    std::memcpy(out.data() + 20, text.data(), text.size());
    if (!bin.empty()) {
      const std::size_t at = 20 + text.size();
      put_u32(out, at, static_cast<std::uint32_t>(bin.size()));
      put_u32(out, at + 4, 0x004E4942u);
      std::memcpy(out.data() + at + 8, bin.data(), bin.size());
    }
    return out;
  }
};

Quat about(const Vec3& axis, float degrees) {
  return Quat(Eigen::AngleAxisf(deg_to_rad(degrees), axis));
}
std::vector<float> xyzw(std::initializer_list<Quat> qs) {
  std::vector<float> out;
  for (const Quat& q : qs) out.insert(out.end(), {q.x(), q.y(), q.z(), q.w()});
  return out;
}

// A Blender-like rig: a Z-up, centimetre "Armature" node above two joints, hips 100 cm up
// and spine 50 cm above it, with one clip of LINEAR, STEP and CUBICSPLINE channels whose keys
// start at t = 0.1 s.
GlbBuilder small_rig() {
  GlbBuilder b;
  const Quat z_up = about(Vec3::UnitX(), -90.0f);
  b.doc["scene"] = 0;
  b.doc["scenes"] = json::array({{{"nodes", {0}}}});
  b.doc["nodes"] = json::array({{{"name", "Armature"},
                                 {"rotation", {z_up.x(), z_up.y(), z_up.z(), z_up.w()}},
                                 {"scale", {0.01, 0.01, 0.01}},
                                 {"children", {1}}},
                                {{"name", "hips"}, {"translation", {0, 0, 100}}, {"children", {2}}},
                                {{"name", "spine"}, {"translation", {0, 0, 50}}}});
  b.doc["skins"] = json::array({{{"joints", {1, 2}}}});
  const int t3 = b.add({0.1f, 0.2f, 0.3f}, "SCALAR", 1);
  const int t2 = b.add({0.1f, 0.3f}, "SCALAR", 1);
  const Quat zero = Quat::Identity();
  const int hips_rot =
      b.add(xyzw({zero, about(Vec3::UnitX(), 90.0f), about(Vec3::UnitX(), 90.0f)}), "VEC4", 4);
  const int hips_pos = b.add({0, 0, 100, 10, 0, 100}, "VEC3", 3);
  // CUBICSPLINE keys are (in-tangent, value, out-tangent); zero tangents.
  const Quat none(0, 0, 0, 0);
  const int spine_rot =
      b.add(xyzw({none, zero, none, none, about(Vec3::UnitY(), 90.0f), none}), "VEC4", 4);
  const int spine_scale = b.add({1, 1, 1, 3, 3, 3}, "VEC3", 3);
  b.doc["animations"] =
      json::array({{{"name", "move"},
                    {"samplers",
                     {{{"input", t3}, {"output", hips_rot}},
                      {{"input", t2}, {"output", hips_pos}, {"interpolation", "STEP"}},
                      {{"input", t2}, {"output", spine_rot}, {"interpolation", "CUBICSPLINE"}},
                      {{"input", t2}, {"output", spine_scale}}}},
                    {"channels",
                     {{{"sampler", 0}, {"target", {{"node", 1}, {"path", "rotation"}}}},
                      {{"sampler", 1}, {"target", {{"node", 1}, {"path", "translation"}}}},
                      {{"sampler", 2}, {"target", {{"node", 2}, {"path", "rotation"}}}},
                      {{"sampler", 3}, {"target", {{"node", 2}, {"path", "scale"}}}}}}}});
  return b;
}

bool near(const Quat& a, const Quat& b, float tol = 1e-5f) {
  return std::abs(std::abs(a.dot(b)) - 1.0f) < tol;
}

TEST(GltfSampling, AncestorsAreBakedIntoTheRoot) {
  const GltfRig rig = parse_glb(small_rig().glb(), "small.glb");
  ASSERT_EQ(rig.skeleton.size(), 2);
  EXPECT_EQ(rig.skeleton.names[0], "hips");
  EXPECT_EQ(rig.node_of_joint, (std::vector<int>{1, 2}));
  const auto p = rest_positions(rig.skeleton);
  EXPECT_LT((p[0] - Vec3(0, 1, 0)).norm(), 1e-6f);
  EXPECT_LT((p[1] - Vec3(0, 1.5f, 0)).norm(), 1e-6f);
  // The armature's 0.01 scale is folded into the offset; its rotation into the root's.
  EXPECT_LT((rig.skeleton.offsets[1] - Vec3(0, 0, 0.5f)).norm(), 1e-6f);
  EXPECT_TRUE(near(rig.skeleton.rest_rotations[0], about(Vec3::UnitX(), -90.0f)));
  // No inverse bind matrices: glTF's identity, re-expressed for the unscaled joint frames.
  EXPECT_NEAR(rig.inverse_bind[1](0, 0), 0.01f, 1e-7f);
}

TEST(GltfSampling, JointsAreReorderedAndJoinedUnderOneRoot) {
  // Children listed before their parents come out parents-first.
  GlbBuilder reversed = small_rig();
  reversed.doc["skins"][0]["joints"] = {2, 1};
  const GltfRig a = parse_glb(reversed.glb(), "reversed.glb");
  EXPECT_EQ(a.skeleton.names, (std::vector<std::string>{"hips", "spine"}));
  EXPECT_EQ(a.node_of_joint, (std::vector<int>{1, 2}));

  // Two skins whose roots are siblings: their common ancestor becomes the root joint.
  GlbBuilder siblings = small_rig();
  siblings.doc["nodes"][0]["children"] = {1, 3};
  siblings.doc["nodes"].push_back({{"name", "prop"}, {"translation", {100, 0, 0}}});
  siblings.doc["skins"].push_back({{"joints", {3}}});
  const GltfRig b = parse_glb(siblings.glb(), "siblings.glb");
  EXPECT_EQ(b.skeleton.names, (std::vector<std::string>{"Armature", "hips", "spine", "prop"}));
  EXPECT_LT((rest_positions(b.skeleton)[3] - Vec3(1, 0, 0)).norm(), 1e-6f);

  // Roots in separate scene trees: an added root with no node.
  GlbBuilder apart = small_rig();
  apart.doc["nodes"].push_back({{"name", "prop"}, {"translation", {1, 0, 0}}});
  apart.doc["skins"].push_back({{"joints", {3}}});
  const GltfRig c = parse_glb(apart.glb(), "apart.glb");
  EXPECT_EQ(c.skeleton.names[0], "scene_root");
  EXPECT_EQ(c.node_of_joint, (std::vector<int>{-1, 1, 2, 3}));
  EXPECT_LT((rest_positions(c.skeleton)[3] - Vec3(1, 0, 0)).norm(), 1e-6f);
  EXPECT_EQ(c.animations[0].motion.num_joints, 4);
}

TEST(GltfSampling, LinearStepAndCubicChannelsFromTimeZero) {
  const GltfRig detected = parse_glb(small_rig().glb(), "small.glb");
  ASSERT_EQ(detected.animations.size(), 1u);
  EXPECT_FLOAT_EQ(detected.animations[0].motion.fps, 10.0f);  // keys 0.1 s apart
  EXPECT_EQ(detected.animations[0].motion.num_frames, 4);     // t = 0 .. 0.3

  GltfImportOptions o;
  o.fps = 20.0f;
  const GltfRig rig = parse_glb(small_rig().glb(), "small.glb", o);
  const Motion& m = rig.animations[0].motion;
  ASSERT_EQ(m.num_frames, 7);
  const Quat z_up = about(Vec3::UnitX(), -90.0f);
  // Before the first key (t = 0, 0.05) the first key holds.
  EXPECT_TRUE(near(m.rotation(0, 0), z_up));
  EXPECT_TRUE(near(m.rotation(1, 0), z_up));
  // LINEAR slerp halfway between 0 and 90 degrees at t = 0.15.
  EXPECT_TRUE(near(m.rotation(3, 0), z_up * about(Vec3::UnitX(), 45.0f), 1e-4f));
  EXPECT_TRUE(near(m.rotation(6, 0), z_up * about(Vec3::UnitX(), 90.0f)));
  // STEP translation: the old value until t = 0.3, through the armature's rotation and scale.
  EXPECT_LT((m.root_translation[4] - Vec3(0, 1, 0)).norm(), 1e-5f);
  EXPECT_LT((m.root_translation[6] - Vec3(0.1f, 1, 0)).norm(), 1e-5f);
  // CUBICSPLINE with zero tangents is symmetric: 45 degrees halfway (t = 0.2).
  EXPECT_TRUE(near(m.rotation(4, 1), about(Vec3::UnitY(), 45.0f), 1e-4f));
  EXPECT_TRUE(near(m.rotation(6, 1), about(Vec3::UnitY(), 90.0f)));
  // The scale channel is ignored: the spine stays 0.5 m from the hips.
  const auto p = frame_positions(rig.skeleton, m, 6);
  EXPECT_NEAR((p[1] - p[0]).norm(), 0.5f, 1e-5f);
  // Hips turned 90 degrees about their X: the spine leans to +Z (forward).
  EXPECT_LT((p[1] - p[0] - Vec3(0, 0, 0.5f)).norm(), 1e-5f);
  EXPECT_TRUE(m.joint_translation.empty());
}

// Encodes the hips' translation keys with meshoptimizer and stores them the way
// EXT_meshopt_compression does: the view points at a data-less fallback buffer.
GlbBuilder meshopt_rig(std::size_t* compressed_view = nullptr) {
  GlbBuilder b = small_rig();
  const std::vector<float> keys = {0, 0, 100, 10, 0, 100};
  std::vector<unsigned char> packed(meshopt_encodeVertexBufferBound(2, 12));
  packed.resize(meshopt_encodeVertexBuffer(packed.data(), packed.size(), keys.data(), 2, 12));
  const std::size_t offset = b.bin.size();
  b.bin.resize(offset + (packed.size() + 3) / 4 * 4, 0);
  std::memcpy(b.bin.data() + offset, packed.data(), packed.size());
  b.doc["bufferViews"].push_back({{"buffer", 1},
                                  {"byteLength", 24},
                                  {"byteStride", 12},
                                  {"extensions",
                                   {{"EXT_meshopt_compression",
                                     {{"buffer", 0},
                                      {"byteOffset", offset},
                                      {"byteLength", packed.size()},
                                      {"byteStride", 12},
                                      {"count", 2},
                                      {"mode", "ATTRIBUTES"}}}}}});
  const std::size_t view = b.doc["bufferViews"].size() - 1;
  if (compressed_view) *compressed_view = view;
  b.doc["accessors"][3]["bufferView"] = view;  // the hips' translation output
  b.extra_buffers.push_back({{"byteLength", 1 << 20},
                             {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
  b.doc["extensionsUsed"] = {"EXT_meshopt_compression"};
  b.doc["extensionsRequired"] = {"EXT_meshopt_compression"};
  return b;
}

TEST(GltfSampling, DecodesMeshoptCompressedAnimationData) {
  GltfImportOptions o;
  o.fps = 20.0f;
  const GltfRig rig = parse_glb(meshopt_rig().glb(), "meshopt.glb", o);
  const Motion& m = rig.animations[0].motion;
  EXPECT_LT((m.root_translation[4] - Vec3(0, 1, 0)).norm(), 1e-5f);
  EXPECT_LT((m.root_translation[6] - Vec3(0.1f, 1, 0)).norm(), 1e-5f);
  EXPECT_EQ(rig.extensions_required, (std::vector<std::string>{"EXT_meshopt_compression"}));

  // Damaged compressed bytes: the error names the file and the extension.
  std::size_t view = 0;
  GlbBuilder bad = meshopt_rig(&view);
  bad.doc["bufferViews"][view]["extensions"]["EXT_meshopt_compression"]["byteLength"] = 5;
  const std::string e = glb_error(bad.glb(), "meshopt-bad.glb");
  EXPECT_NE(e.find("meshopt-bad.glb"), std::string::npos) << e;
  EXPECT_NE(e.find("EXT_meshopt_compression"), std::string::npos) << e;
}

TEST(GltfSampling, TextGltfWithEmbeddedBuffer) {
  GlbBuilder b = small_rig();
  static const char* kB64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string b64;
  for (std::size_t i = 0; i < b.bin.size(); i += 3) {
    const std::uint32_t v = static_cast<std::uint32_t>(b.bin[i]) << 16 |
                            (i + 1 < b.bin.size() ? b.bin[i + 1] : 0u) << 8 |
                            (i + 2 < b.bin.size() ? b.bin[i + 2] : 0u);
    b64 += kB64[v >> 18 & 63];
    b64 += kB64[v >> 12 & 63];
    b64 += i + 1 < b.bin.size() ? kB64[v >> 6 & 63] : '=';
    b64 += i + 2 < b.bin.size() ? kB64[v & 63] : '=';
  }
  b.doc["buffers"] = json::array(
      {{{"byteLength", b.bin.size()}, {"uri", "data:application/octet-stream;base64," + b64}}});
  const fs::path path = fs::temp_directory_path() / "dancecraft_gltf_test_small.gltf";
  std::ofstream(path) << b.doc.dump(1);
  const GltfRig rig = import_gltf(path);
  fs::remove(path);
  EXPECT_EQ(rig.skeleton.size(), 2);
  ASSERT_EQ(rig.animations.size(), 1u);
  EXPECT_EQ(rig.animations[0].motion.num_frames, 4);
}

// ---------------------------------------------------------------------------------------
// Bad input: always an Error that names the file, never a crash

void expect_error(const std::vector<std::byte>& bytes, const std::string& source,
                  const std::string& fragment) {
  const std::string e = glb_error(bytes, source);
  EXPECT_NE(e.find(source), std::string::npos) << "no error or no file name: '" << e << "'";
  EXPECT_NE(e.find(fragment), std::string::npos) << e;
}

TEST(GltfErrors, DamagedContainers) {
  const std::vector<std::byte> good = file_bytes(kMesh2Motion / "rig-human.glb");
  ASSERT_EQ(glb_error(good, "rig-human.glb"), "");

  std::vector<std::byte> cut(good.begin(), good.begin() + 5000);
  expect_error(cut, "truncated.glb", "truncated");
  expect_error(std::vector<std::byte>(good.begin(), good.begin() + 10), "tiny.glb", "truncated");

  std::vector<std::byte> json_damage = good;
  for (std::size_t i = 200; i < 240; ++i) json_damage[i] = std::byte{'#'};
  expect_error(json_damage, "corrupt-json.glb", "parse");

  std::vector<std::byte> long_json = good;
  put_u32(long_json, 12, 0x7FFFFFF0u);
  expect_error(long_json, "bad-chunk.glb", "JSON chunk length");

  // A BIN chunk that claims exactly the 8 bytes of its own header too many (tinygltf 2.7
  // would read past the end).
  std::vector<std::byte> long_bin = good;
  const std::size_t bin_at = 20 + get_u32(good, 12);
  put_u32(long_bin, bin_at, get_u32(good, bin_at) + 8);
  expect_error(long_bin, "bad-bin.glb", "chunk length");

  std::vector<std::byte> not_glb = good;
  not_glb[0] = std::byte{'x'};
  expect_error(not_glb, "not.glb", "not a GLB");
}

TEST(GltfErrors, BadContent) {
  {
    GlbBuilder b = small_rig();
    b.doc.erase("skins");
    expect_error(b.glb(), "no-skin.glb", "no skin");
  }
  {
    GlbBuilder b = small_rig();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(b.bin.data() + 12 + 8 + 4, &nan, 4);  // inside the first rotation output
    expect_error(b.glb(), "nan.glb", "non-finite");
  }
  {
    GlbBuilder b = small_rig();
    b.doc["accessors"][2]["count"] = 30;
    expect_error(b.glb(), "range.glb", "run past the end");
  }
  {
    GlbBuilder b = small_rig();
    b.doc["accessors"][2]["count"] = 1ull << 40;
    expect_error(b.glb(), "huge-count.glb", "too large");
  }
  {
    GlbBuilder b = small_rig();
    b.doc["bufferViews"][2]["byteOffset"] = 1ull << 40;
    expect_error(b.glb(), "huge-offset.glb", "outside buffer");
  }
  {
    GlbBuilder b = small_rig();
    const float far = 1e9f;
    std::memcpy(b.bin.data() + 12 + 4, &far, 4);  // last key of the 2-key input
    expect_error(b.glb(), "long.glb", "too many frames");
  }
  {
    GlbBuilder b = small_rig();
    b.doc["extensionsRequired"] = {"KHR_mesh_quantization", "EXT_hypothetical_bones"};
    expect_error(b.glb(), "ext.glb", "EXT_hypothetical_bones");
  }
  {
    GlbBuilder b = small_rig();
    b.doc["nodes"][2]["children"] = {1};
    expect_error(b.glb(), "cycle.glb", "parent");
  }
  {
    GlbBuilder b = small_rig();
    b.doc["skins"][0]["joints"] = {1, 7};
    expect_error(b.glb(), "joint.glb", "out of range");
  }
  {
    GlbBuilder b = small_rig();
    b.doc["animations"][0]["samplers"][0]["interpolation"] = "BEZIER";
    expect_error(b.glb(), "interp.glb", "BEZIER");
  }
}

// Every prefix and many random corruptions of a small file: each parses or throws Error.
TEST(GltfErrors, RandomDamageNeverCrashes) {
  const std::vector<std::byte> good = meshopt_rig().glb();
  ASSERT_EQ(glb_error(good, "fuzz.glb"), "");
  for (std::size_t n = 0; n < good.size(); n += 7) {
    const std::vector<std::byte> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_NE(glb_error(cut, "fuzz.glb"), "") << n;
  }
  std::mt19937 rng(12345);
  std::uniform_int_distribution<std::size_t> where(0, good.size() - 1);
  std::uniform_int_distribution<int> value(0, 255);
  int errors = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<std::byte> bad = good;
    for (int k = 0; k < 1 + trial % 4; ++k) bad[where(rng)] = static_cast<std::byte>(value(rng));
    try {
      parse_glb(bad, "fuzz.glb");
    } catch (const Error& e) {
      ++errors;
      EXPECT_NE(std::string(e.what()).find("fuzz.glb"), std::string::npos);
    }
  }
  EXPECT_GT(errors, 100);
}

// ---------------------------------------------------------------------------------------
// Caps (GltfLimits): a file over one is refused with an error naming the file and the cap

// The JSON chunk of a GLB.
json glb_json(const std::vector<std::byte>& glb) {
  const char* text = reinterpret_cast<const char*>(glb.data()) + 20;
  return json::parse(text, text + get_u32(glb, 12));
}

// Every glTF file in the shared data imports with the default caps, and stays within a
// tenth of each count cap (so the caps are not tuned to the data by a hair). The counts are
// printed: they are the figures GltfLimits' comment quotes.
TEST(GltfCaps, EveryFileInTheDataIsWellWithinTheCaps) {
  const GltfLimits caps;
  std::size_t most_nodes = 0, most_accessors = 0, checked = 0;
  for (const auto& e : fs::recursive_directory_iterator(kData)) {
    const std::string ext = core::logical_extension(e.path());
    if (ext != ".glb" && ext != ".vrm") continue;
    const std::vector<std::byte> bytes = file_bytes(e.path());
    const json doc = glb_json(bytes);
    const auto count = [&](const char* key) { return doc.contains(key) ? doc[key].size() : 0u; };
    EXPECT_LE(count("nodes") * 10, caps.max_nodes) << e.path();
    EXPECT_LE(count("skins") * 10, caps.max_skins) << e.path();
    EXPECT_LE(count("meshes") * 10, caps.max_meshes) << e.path();
    EXPECT_LE(count("accessors") * 10, caps.max_accessors) << e.path();
    EXPECT_LE(count("bufferViews") * 10, caps.max_buffer_views) << e.path();
    EXPECT_LE(count("buffers") * 10, caps.max_buffers) << e.path();
    EXPECT_LE(count("animations") * 10, caps.max_animations) << e.path();
    most_nodes = std::max(most_nodes, count("nodes"));
    most_accessors = std::max(most_accessors, count("accessors"));
    EXPECT_NO_THROW(parse_glb(bytes, e.path().string())) << e.path();
    ++checked;
  }
  EXPECT_GE(checked, 20u);  // 18 avatars and 3 mesh2motion files
  std::cout << "[ caps     ] " << checked << " files, at most " << most_nodes << " nodes and "
            << most_accessors << " accessors\n";
}

// A count over its cap is refused before tinygltf builds the model; at the cap it imports.
TEST(GltfCaps, CountsOverTheCapsAreRefusedNamingTheFileAndTheCap) {
  struct Case {
    const char* key;
    std::size_t GltfLimits::*cap;
    const char* cap_name;
  };
  for (const Case& c : {Case{"nodes", &GltfLimits::max_nodes, "max_nodes"},
                        Case{"skins", &GltfLimits::max_skins, "max_skins"},
                        Case{"meshes", &GltfLimits::max_meshes, "max_meshes"},
                        Case{"accessors", &GltfLimits::max_accessors, "max_accessors"},
                        Case{"bufferViews", &GltfLimits::max_buffer_views, "max_buffer_views"},
                        Case{"buffers", &GltfLimits::max_buffers, "max_buffers"},
                        Case{"animations", &GltfLimits::max_animations, "max_animations"}}) {
    GlbBuilder b = small_rig();
    const bool buffers = c.key == std::string("buffers");
    const std::size_t have = glb_json(b.glb()).value(c.key, json::array()).size();
    GltfImportOptions o;
    o.limits.*c.cap = std::max<std::size_t>(have, 1);
    if (have > 0) {
      EXPECT_EQ(glb_error(b.glb(), "at-cap.glb", o), "") << c.key;
    }
    // One more element than the cap: copies of the last, or empty objects. (The builder adds
    // the BIN buffer itself, in front of extra_buffers.)
    json& list = buffers ? b.extra_buffers : b.doc[c.key];
    while (list.size() + (buffers ? 1 : 0) <= o.limits.*c.cap)
      list.push_back(list.empty() ? json::object() : list.back());
    const std::string e = glb_error(b.glb(), "over-cap.glb", o);
    EXPECT_NE(e.find("over-cap.glb"), std::string::npos) << c.key << ": " << e;
    EXPECT_NE(e.find(std::string("GltfLimits::") + c.cap_name), std::string::npos)
        << c.key << ": " << e;
    EXPECT_NE(e.find(std::string("more than ") + std::to_string(o.limits.*c.cap) + " " + c.key),
              std::string::npos)
        << e;
  }
  // The default cap, with a file that is over it: 65537 empty nodes (about 200 kB of JSON).
  GlbBuilder b = small_rig();
  while (b.doc["nodes"].size() <= GltfLimits{}.max_nodes) b.doc["nodes"].push_back(json::object());
  const std::string e = glb_error(b.glb(), "many-nodes.glb");
  EXPECT_NE(e.find("many-nodes.glb"), std::string::npos) << e;
  EXPECT_NE(e.find("more than 65536 nodes"), std::string::npos) << e;
}

// tinygltf converts "extras" recursively: JSON nested 200 000 deep would overflow the stack
// (a crash, not an error) if it got that far.
TEST(GltfCaps, DeepJsonIsRefusedBeforeTinygltfRecursesIntoIt) {
  GlbBuilder b = small_rig();
  b.doc["nodes"][1]["extras"] = json::object();
  std::string text = b.doc.dump();
  const std::string deep = std::string(200'000, '[') + std::string(200'000, ']');
  const std::string marker = "\"extras\":{}";
  const std::size_t at = text.find(marker);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, marker.size(), "\"extras\":" + deep);
  const std::vector<std::byte> good = b.glb();
  const std::size_t old_json = get_u32(good, 12);
  text.resize((text.size() + 3) / 4 * 4, ' ');
  std::vector<std::byte> bad(20 + text.size() + (good.size() - 20 - old_json));
  std::memcpy(bad.data(), good.data(), 20);
  put_u32(bad, 8, static_cast<std::uint32_t>(bad.size()));
  put_u32(bad, 12, static_cast<std::uint32_t>(text.size()));
  std::memcpy(bad.data() + 20, text.data(), text.size());
  std::memcpy(bad.data() + 20 + text.size(), good.data() + 20 + old_json,
              good.size() - 20 - old_json);
  const std::string e = glb_error(bad, "deep.glb");
  EXPECT_NE(e.find("deep.glb"), std::string::npos) << e.substr(0, 300);
  EXPECT_NE(e.find("GltfLimits::max_json_depth"), std::string::npos) << e.substr(0, 300);
  // 60 levels of extras are fine.
  GlbBuilder ok = small_rig();
  json nested = json::object();
  for (int i = 0; i < 60; ++i) nested = json::array({nested});
  ok.doc["nodes"][1]["extras"] = nested;
  EXPECT_EQ(glb_error(ok.glb(), "nested.glb"), "");
}

// Decoded bytes are counted over the whole import: buffers as loaded, meshopt views as
// decoded, accessors as read; the error names the file and the cap, and a real avatar passes
// the default.
TEST(GltfCaps, DecodedBytesOverTheCapAreRefused) {
  GltfImportOptions o;
  GlbBuilder b = small_rig();
  const std::size_t bin = b.bin.size();
  o.limits.max_decoded_bytes = bin - 1;  // the buffer alone is over
  std::string e = glb_error(b.glb(), "tight.glb", o);
  EXPECT_NE(e.find("tight.glb"), std::string::npos) << e;
  EXPECT_NE(e.find("buffer 0"), std::string::npos) << e;
  EXPECT_NE(e.find("GltfLimits::max_decoded_bytes"), std::string::npos) << e;
  o.limits.max_decoded_bytes = bin + 8;  // the buffer fits, the accessors read do not
  e = glb_error(b.glb(), "tight.glb", o);
  EXPECT_NE(e.find("accessor"), std::string::npos) << e;
  EXPECT_NE(e.find("GltfLimits::max_decoded_bytes"), std::string::npos) << e;
  o.limits.max_decoded_bytes = 1 << 20;
  EXPECT_EQ(glb_error(b.glb(), "roomy.glb", o), "");

  // A meshopt view is charged before it is decoded: 10 million elements of 12 bytes, which
  // would be allocated (120 MB) and only then found corrupt, are refused under a 64 MiB cap.
  std::size_t view = 0;
  GlbBuilder m = meshopt_rig(&view);
  EXPECT_EQ(glb_error(m.glb(), "meshopt.glb"), "");
  m.doc["bufferViews"][view]["byteLength"] = 120'000'000;
  m.doc["bufferViews"][view]["extensions"]["EXT_meshopt_compression"]["count"] = 10'000'000;
  o.limits.max_decoded_bytes = 64 << 20;
  e = glb_error(m.glb(), "meshopt-big.glb", o);
  EXPECT_NE(e.find("meshopt-big.glb"), std::string::npos) << e;
  EXPECT_NE(e.find("EXT_meshopt_compression"), std::string::npos) << e;
  EXPECT_NE(e.find("GltfLimits::max_decoded_bytes"), std::string::npos) << e;
}

}  // namespace
}  // namespace dancecraft::motion
