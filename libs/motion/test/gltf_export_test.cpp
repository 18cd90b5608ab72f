#include "dancecraft/motion/gltf_export.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/gltf.hpp"
#include "dancecraft/motion/humanoid_names.hpp"
#include "dancecraft/motion/rig_structure.hpp"
#include "glb_chunks.hpp"

namespace dancecraft::motion {
namespace {

namespace fs = std::filesystem;
using namespace canonical;
using nlohmann::json;
using test::glb_json;
using test::with_json;
const fs::path kAvatars = fs::path(DANCECRAFT_TEST_DATA) / "avatars";

// A dance with every joint turning a long way about its own axis, and the root travelling.
Motion swinging_dance(int frames = 24) {
  Motion m = Motion::with_size(frames, kJointCount, 30.0f);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      const Vec3 axis =
          Vec3(std::sin(1.3f * j), std::cos(0.7f * j), std::sin(0.4f * j + 1)).normalized();
      const float angle = (j == kHips ? 0.5f : 0.9f) * std::sin(0.25f * f + 0.5f * j);
      m.rotation(f, j) = Quat(Eigen::AngleAxisf(angle, axis));
    }
    m.root_translation[static_cast<std::size_t>(f)] =
        Vec3(0.02f * f, 0.95f - 0.004f * f, -0.01f * f);
  }
  return m;
}

std::vector<Vec3> positions(const Skeleton& s, const Motion& m, int f) {
  std::vector<Transform> w(static_cast<std::size_t>(s.size()));
  forward_kinematics(s, m, f, w);
  std::vector<Vec3> out;
  for (const Transform& t : w) out.push_back(t.translation);
  return out;
}

std::string read(const fs::path& p) { return core::read_file(p, std::size_t{64} << 20); }
std::span<const std::byte> bytes_of(const std::string& s) {
  return std::as_bytes(std::span(s.data(), s.size()));
}

float angle_deg(const Vec3& a, const Vec3& b) {
  return rad_to_deg(std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0f, 1.0f)));
}

TEST(GltfExport, TheMannequinDancesExactlyTheCanonicalPoses) {
  const Motion dance = swinging_dance();
  const GlbExport e = export_glb(dance);
  EXPECT_EQ(e.animated_bones, kJointCount);
  EXPECT_TRUE(e.missing.empty());
  EXPECT_NEAR(e.scale, 1.0f, 1e-5f);
  const GltfRig back = parse_glb(e.bytes, "mannequin dance");
  ASSERT_FALSE(back.animations.empty());
  EXPECT_EQ(back.animations[0].name, "dancecraft");
  const Motion& m = back.animations[0].motion;
  ASSERT_EQ(m.num_frames, dance.num_frames);
  EXPECT_FLOAT_EQ(m.fps, 30.0f);
  for (int f = 0; f < dance.num_frames; ++f) {
    const std::vector<Vec3> want = positions(skeleton(), dance, f),
                            got = positions(back.skeleton, m, f);
    for (int j = 0; j < kJointCount; ++j) {
      const int k = back.skeleton.find(std::string(joint_name(j)));
      ASSERT_GE(k, 0) << joint_name(j);
      EXPECT_LT((got[static_cast<std::size_t>(k)] - want[static_cast<std::size_t>(j)]).norm(),
                1e-4f)
          << "frame " << f << " " << joint_name(j);
    }
  }
}

TEST(GltfExport, TheForearmTakesHalfTheHandsRollAsThePageDoes) {
  // The left hand rolled 80 degrees about the forearm, bent 30 at the wrist; all else at rest.
  Motion m = Motion::with_size(2, kJointCount, 30.0f);
  const float roll = deg_to_rad(80.0f);
  for (int f = 0; f < 2; ++f) {
    for (int j = 0; j < kJointCount; ++j) m.rotation(f, j) = Quat::Identity();
    m.rotation(f, kLeftHand) = Quat(Eigen::AngleAxisf(roll, Vec3::UnitX())) *
                               Quat(Eigen::AngleAxisf(deg_to_rad(30.0f), Vec3::UnitZ()));
    m.root_translation[static_cast<std::size_t>(f)] = Vec3(0, 0.95f, 0);
  }
  const GltfRig back = parse_glb(export_glb(m).bytes, "rolled hand");
  std::vector<Transform> w(static_cast<std::size_t>(back.skeleton.size())), rest(w.size());
  forward_kinematics(back.skeleton, back.animations[0].motion, 0, w);
  Motion still = back.animations[0].motion;
  for (int j = 0; j < still.num_joints; ++j)
    still.rotation(0, j) = back.skeleton.rest_rotations[static_cast<std::size_t>(j)];
  forward_kinematics(back.skeleton, still, 0, rest);
  const auto at = [&](int j) {
    return static_cast<std::size_t>(back.skeleton.find(std::string(joint_name(j))));
  };
  const Quat forearm = w[at(kLeftLowerArm)].rotation * rest[at(kLeftLowerArm)].rotation.conjugate();
  EXPECT_NEAR(2 * std::atan2(forearm.x(), forearm.w()), roll / 2, 1e-3f);
  EXPECT_NEAR(std::hypot(forearm.y(), forearm.z()), 0.0f, 1e-4f);  // about the arm only
  const Quat want_hand = m.rotation(0, kLeftHand);
  EXPECT_LT(want_hand.angularDistance(w[at(kLeftHand)].rotation *
                                      rest[at(kLeftHand)].rotation.conjugate()),
            1e-3f);
  for (int j = 0; j < kJointCount; ++j)  // every joint where the dance puts it
    EXPECT_LT(
        (w[at(j)].translation - positions(skeleton(), m, 0)[static_cast<std::size_t>(j)]).norm(),
        1e-4f)
        << joint_name(j);
  EXPECT_LT(w[at(kRightLowerArm)].rotation.angularDistance(rest[at(kRightLowerArm)].rotation),
            1e-4f);
}

TEST(GltfExport, TheMannequinAtRestIsASkinnedFigure) {
  const std::vector<std::byte> glb = mannequin_glb();
  const json doc = glb_json(glb);
  ASSERT_EQ(doc["meshes"].size(), 1u);
  ASSERT_EQ(doc["skins"][0]["joints"].size(), static_cast<std::size_t>(kJointCount));
  const json& pos =
      doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>()];
  EXPECT_NEAR(pos["min"][1].get<float>(), 0.0f, 0.03f);   // soles on the floor
  EXPECT_NEAR(pos["max"][1].get<float>(), 1.72f, 0.03f);  // top of the head
  const GltfRig rig = parse_glb(glb, "mannequin");
  // The inverse bind matrices bind the skin at rest: joint world * inverse bind = identity.
  std::vector<Transform> rest(static_cast<std::size_t>(rig.skeleton.size()));
  rest_pose(rig.skeleton, rest);
  for (int j = 0; j < rig.skeleton.size(); ++j) {
    Eigen::Matrix4f w = Eigen::Matrix4f::Identity();
    w.block<3, 3>(0, 0) = rest[static_cast<std::size_t>(j)].rotation.toRotationMatrix();
    w.block<3, 1>(0, 3) = rest[static_cast<std::size_t>(j)].translation;
    EXPECT_TRUE((w * rig.inverse_bind[static_cast<std::size_t>(j)]).isIdentity(1e-5f))
        << rig.skeleton.names[static_cast<std::size_t>(j)];
  }
}

struct AvatarCase {
  const char* file;
  bool vrm;
};

// Every avatar the exporter takes: bones turned so that each limb points where the canonical
// limb points, the figure facing where the dancer faces, the hips at the scaled height, and
// the avatar's own data kept byte for byte.
TEST(GltfExport, AvatarsDanceTheCanonicalPoses) {
  const AvatarCase cases[] = {
      {"m2m-quaternius-male.glb", false},   {"rpm-brunette-tpose.glb", false},
      {"orangejuice-male-base.glb", false}, {"quaternius-rpg-monk.glb", false},
      {"valid-black-m1-casual.glb", false}, {"quaternius-orc.glb", false},
      {"khronos-cesiumman.glb", false},     {"godette.vrm", true},
      {"cryptovoxels.vrm", true},           {"vrm1-debug-robot.vrm", true}};
  const Motion dance = swinging_dance();
  int tested = 0;
  for (const AvatarCase& c : cases) {
    const fs::path path = kAvatars / c.file;
    if (!fs::exists(path)) continue;
    SCOPED_TRACE(c.file);
    const std::string in = read(path);
    const GlbExport e = export_glb(dance, bytes_of(in), c.file);
    EXPECT_EQ(e.vrm_humanoid, c.vrm);
    ++tested;

    // The avatar's own data is all there: its JSON apart from what a dance adds, and its BIN
    // bytes as the first part of the new BIN chunk.
    const json a = glb_json(bytes_of(in)), b = glb_json(e.bytes);
    for (const char* key : {"meshes", "skins", "materials", "textures", "images", "extensions",
                            "extensionsUsed", "extensionsRequired", "scenes"})
      EXPECT_EQ(a.value(key, json()), b.value(key, json())) << key;
    ASSERT_GE(b["accessors"].size(), a["accessors"].size());
    for (std::size_t i = 0; i < a["accessors"].size(); ++i)
      EXPECT_EQ(a["accessors"][i], b["accessors"][i]);
    EXPECT_EQ(b["animations"].size(), a.value("animations", json::array()).size() + 1);
    std::uint32_t json_a = 0, json_b = 0;
    std::memcpy(&json_a, in.data() + 12, 4);
    std::memcpy(&json_b, e.bytes.data() + 12, 4);
    const std::size_t bin_a = a["buffers"][0]["byteLength"].get<std::size_t>();
    EXPECT_EQ(std::memcmp(in.data() + 28 + json_a, e.bytes.data() + 28 + json_b, bin_a), 0)
        << "BIN changed";

    // Played back through the importer, on the avatar's own skeleton.
    const GltfRig back = parse_glb(e.bytes, c.file);
    ASSERT_FALSE(back.animations.empty());
    ASSERT_EQ(back.animations[0].name, "dancecraft");
    const Motion& m = back.animations[0].motion;
    ASSERT_EQ(m.num_frames, dance.num_frames);
    // The avatar's bone of each canonical joint.
    std::array<int, kJointCount> joint{};
    if (c.vrm) {
      for (int j = 0; j < kJointCount; ++j)
        joint[static_cast<std::size_t>(j)] = back.humanoid_joint(joint_name(j));
    } else {
      std::vector<std::string> names;
      for (const int n : back.node_of_joint)
        names.push_back(n < 0 ? "" : b["nodes"][static_cast<std::size_t>(n)].value("name", ""));
      const HumanoidGuess g = guess_humanoid(names);
      for (int j = 0; j < kJointCount; ++j)
        joint[static_cast<std::size_t>(j)] = g.bone[static_cast<std::size_t>(j)];
      if (!g.lacking.empty()) {
        // Names no rule knows (CesiumMan): its shape, read off the skeleton played back.
        std::vector<Transform> at_rest(static_cast<std::size_t>(back.skeleton.size()));
        rest_pose(back.skeleton, at_rest);
        std::vector<RigJoint> joints;
        for (std::size_t k = 0; k < at_rest.size(); ++k)
          joints.push_back({names[k], back.skeleton.parents[k], at_rest[k].translation, true});
        joint = map_by_structure(joints, c.file).bone;
      }
    }
    const auto has = [&](int j) { return joint[static_cast<std::size_t>(j)] >= 0; };
    std::vector<Transform> rest(static_cast<std::size_t>(back.skeleton.size()));
    rest_pose(back.skeleton, rest);
    const float rest_hips_y = rest[static_cast<std::size_t>(joint[kHips])].translation.y();
    float worst = 0;
    for (int f = 0; f < dance.num_frames; f += 3) {
      const std::vector<Vec3> want = positions(skeleton(), dance, f),
                              got = positions(back.skeleton, m, f);
      const auto at = [&](int j) {
        return got[static_cast<std::size_t>(joint[static_cast<std::size_t>(j)])];
      };
      const auto canon = [&](int j) { return want[static_cast<std::size_t>(j)]; };
      // Limbs: a bone and the next one down (both mapped) point the canonical way.
      for (const auto& [from, to] : {std::pair{kLeftUpperArm, kLeftLowerArm},
                                     {kLeftLowerArm, kLeftHand},
                                     {kRightUpperArm, kRightLowerArm},
                                     {kRightLowerArm, kRightHand},
                                     {kLeftUpperLeg, kLeftLowerLeg},
                                     {kRightUpperLeg, kRightLowerLeg},
                                     {kLeftLowerLeg, kLeftFoot},
                                     {kRightLowerLeg, kRightFoot}}) {
        if (!has(from) || !has(to)) continue;
        // (a foot the rig hangs elsewhere, IK-style, is carried by the leg all the same)
        const float err = angle_deg(at(to) - at(from), canon(to) - canon(from));
        worst = std::max(worst, err);
        EXPECT_LT(err, 1.0f) << "frame " << f << " " << joint_name(from);
      }
      // Facing: the line across the thighs.
      EXPECT_LT(angle_deg(at(kLeftUpperLeg) - at(kRightUpperLeg),
                          canon(kLeftUpperLeg) - canon(kRightUpperLeg)),
                12.0f)
          << "frame " << f;
      // The chest turned with the body: the line across the shoulders (a chest modelled facing
      // another way than the hips would show here, turned by its rest twist).
      // (the shoulder joints, which hang from the chest alone, so long clavicles do not count).
      if (has(kLeftShoulder) && has(kRightShoulder)) {
        EXPECT_LT(angle_deg(at(kLeftShoulder) - at(kRightShoulder),
                            canon(kLeftShoulder) - canon(kRightShoulder)),
                  12.0f)
            << "frame " << f;
      }
      // The hips where the canonical root puts them, scaled to the avatar.
      const Vec3& root = dance.root_translation[static_cast<std::size_t>(f)];
      const Vec3 hips = at(kHips);
      EXPECT_NEAR(hips.x(), root.x() * e.scale, 1e-3f * e.scale);
      EXPECT_NEAR(hips.z(), root.z() * e.scale, 1e-3f * e.scale);
      EXPECT_NEAR(hips.y() - rest_hips_y, (root.y() - 0.95f) * e.scale, 1e-3f * e.scale);
    }
    std::cout << "[ export   ] " << c.file << ": " << e.animated_bones << " bones, scale "
              << e.scale << ", worst limb direction " << worst << " deg, " << e.bytes.size()
              << " bytes\n";
  }
  EXPECT_GE(tested, 7);
}

// CesiumMan's COLLADA names ("Skeleton_torso_joint_1", "leg_joint_L_1") match no rule: its
// bones come from its skeleton's shape, the bones the web client maps (web/test/
// rig-structure.test.js), and the dance moves them.
TEST(GltfExport, CesiumManDancesByItsSkeletonsShape) {
  const fs::path path = kAvatars / "khronos-cesiumman.glb";
  if (!fs::exists(path)) GTEST_SKIP() << "no " << path;
  const std::string in = read(path);
  const GlbExport e = export_glb(swinging_dance(), bytes_of(in), "CesiumMan");
  EXPECT_FALSE(e.vrm_humanoid);
  EXPECT_EQ(e.missing, (std::vector<int>{kUpperChest, kLeftShoulder, kRightShoulder}));
  EXPECT_EQ(e.animated_bones, kJointCount - 3);
  const json doc = glb_json(e.bytes);
  std::set<std::string> rotated;
  for (const json& ch : doc["animations"][0]["channels"])
    if (ch["target"]["path"] == "rotation")
      rotated.insert(doc["nodes"][ch["target"]["node"].get<std::size_t>()].value("name", ""));
  for (const char* bone :
       {"Skeleton_torso_joint_1", "Skeleton_neck_joint_2", "Skeleton_arm_joint_L__4_",
        "Skeleton_arm_joint_R__3_", "leg_joint_L_2", "leg_joint_R_3", "leg_joint_R_5"})
    EXPECT_TRUE(rotated.count(bone)) << bone;
  // Played back, the left thigh is on the dancer's left and the left shin goes where the
  // canonical one goes.
  const GltfRig back = parse_glb(e.bytes, "CesiumMan dance");
  ASSERT_EQ(back.animations[0].name, "dancecraft");
  const Motion dance = swinging_dance();
  const int thigh = back.skeleton.find("leg_joint_L_1"), knee = back.skeleton.find("leg_joint_L_2"),
            other = back.skeleton.find("leg_joint_R_1");
  ASSERT_TRUE(thigh >= 0 && knee >= 0 && other >= 0);
  for (int f = 0; f < dance.num_frames; f += 5) {
    const std::vector<Vec3> want = positions(skeleton(), dance, f),
                            got = positions(back.skeleton, back.animations[0].motion, f);
    const auto at = [&](int k) { return got[static_cast<std::size_t>(k)]; };
    EXPECT_LT(angle_deg(at(knee) - at(thigh), want[kLeftLowerLeg] - want[kLeftUpperLeg]), 1.0f);
    EXPECT_LT(angle_deg(at(thigh) - at(other), want[kLeftUpperLeg] - want[kRightUpperLeg]), 12.0f);
  }
}

// Every avatar in the shared data exports: by its VRM humanoid, its bone names or its shape.
TEST(GltfExport, EverySharedAvatarExports) {
  if (!fs::exists(kAvatars)) GTEST_SKIP() << "no " << kAvatars;
  const Motion dance = swinging_dance(4);
  int exported = 0;
  for (const auto& f : fs::directory_iterator(kAvatars)) {
    const std::string ext = f.path().extension().string();
    if (ext != ".glb" && ext != ".vrm") continue;
    SCOPED_TRACE(f.path().filename().string());
    const std::string in = read(f.path());
    const GlbExport e = export_glb(dance, bytes_of(in), f.path().filename().string());
    EXPECT_GE(e.animated_bones, 17);
    for (const int j : required_humanoid_joints())
      EXPECT_EQ(std::count(e.missing.begin(), e.missing.end(), j), 0) << joint_name(j);
    EXPECT_EQ(parse_glb(e.bytes, "exported").animations.at(0).name, "dancecraft");
    ++exported;
  }
  EXPECT_EQ(exported, 18);
}

// The weights of a "weights" channel's output accessor: frames x targets floats.
std::vector<float> channel_floats(std::span<const std::byte> glb, const json& doc, int accessor) {
  std::uint32_t json_length = 0;
  std::memcpy(&json_length, glb.data() + 12, 4);
  const json& a = doc["accessors"][static_cast<std::size_t>(accessor)];
  const json& v = doc["bufferViews"][a["bufferView"].get<std::size_t>()];
  const std::size_t at = 20 + json_length + 8 + v.value("byteOffset", std::size_t{0}) +
                         a.value("byteOffset", std::size_t{0});
  std::vector<float> out(a["count"].get<std::size_t>());
  std::memcpy(out.data(), glb.data() + at, out.size() * 4);
  return out;
}

struct WeightsChannel {
  int node = -1, mesh = -1;
  std::vector<float> values;
};
std::vector<WeightsChannel> weights_channels(std::span<const std::byte> glb) {
  const json doc = glb_json(glb);
  const json& anim = doc["animations"][0];
  std::vector<WeightsChannel> out;
  for (const json& c : anim["channels"]) {
    if (c["target"]["path"] != "weights") continue;
    const int node = c["target"]["node"].get<int>();
    const int sampler = c["sampler"].get<int>();
    out.push_back(
        {node, doc["nodes"][static_cast<std::size_t>(node)]["mesh"].get<int>(),
         channel_floats(glb, doc,
                        anim["samplers"][static_cast<std::size_t>(sampler)]["output"].get<int>())});
  }
  return out;
}

// ARKit blend shapes by their morph target names, VRM 0.x expressions through their binds.
TEST(GltfExport, TheFaceDrivesMorphTargetsByNameAndVrmExpressions) {
  const int frames = 6;
  const Motion dance = swinging_dance(frames);
  GlbExportOptions o;
  o.face.names = {"eyeBlinkLeft", "mouthSmileLeft", "blink"};
  for (int f = 0; f < frames; ++f)
    o.face.weights.insert(o.face.weights.end(), {f == 2 ? 1.0f : 0.0f, 0.5f, f == 4 ? 1.0f : 0.0f});

  const fs::path rpm = kAvatars / "rpm-brunette-tpose.glb";
  if (fs::exists(rpm)) {
    const std::string in = read(rpm);
    const GlbExport e = export_glb(dance, bytes_of(in), "rpm", o);
    EXPECT_GE(e.face_targets, 2);
    const json doc = glb_json(e.bytes);
    int checked = 0;
    for (const WeightsChannel& c : weights_channels(e.bytes)) {
      const json& names = doc["meshes"][static_cast<std::size_t>(c.mesh)]["extras"]["targetNames"];
      const std::size_t targets = names.size();
      ASSERT_EQ(c.values.size(), targets * frames);
      for (std::size_t t = 0; t < targets; ++t) {
        const std::string n = names[t];
        for (int f = 0; f < frames; ++f) {
          const float want = n == "eyeBlinkLeft"     ? (f == 2 ? 1.0f : 0.0f)
                             : n == "mouthSmileLeft" ? 0.5f
                                                     : 0.0f;
          EXPECT_FLOAT_EQ(c.values[static_cast<std::size_t>(f) * targets + t], want)
              << n << " frame " << f;
        }
        checked += n == "eyeBlinkLeft";
      }
    }
    EXPECT_GE(checked, 1) << "no mesh with eyeBlinkLeft was animated";
    EXPECT_EQ(parse_glb(e.bytes, "rpm face").animations.at(0).name, "dancecraft");

    // A node's own weights override its mesh's: they stay on the targets the face leaves alone.
    json in_doc = glb_json(bytes_of(in));
    int node_with_face = -1;
    for (std::size_t n = 0; n < in_doc["nodes"].size() && node_with_face < 0; ++n)
      if (in_doc["nodes"][n].contains("mesh")) {
        const json& names = in_doc["meshes"][in_doc["nodes"][n]["mesh"].get<std::size_t>()]
                                .value("extras", json::object())
                                .value("targetNames", json::array());
        for (const json& nm : names)
          if (nm == "eyeBlinkLeft") node_with_face = static_cast<int>(n);
      }
    ASSERT_GE(node_with_face, 0);
    const std::size_t mesh =
        in_doc["nodes"][static_cast<std::size_t>(node_with_face)]["mesh"].get<std::size_t>();
    const std::size_t targets = in_doc["meshes"][mesh]["extras"]["targetNames"].size();
    in_doc["nodes"][static_cast<std::size_t>(node_with_face)]["weights"] =
        std::vector<float>(targets, 0.25f);
    const GlbExport own = export_glb(dance, with_json(bytes_of(in), in_doc), "rpm own weights", o);
    const json own_doc = glb_json(own.bytes);
    for (const WeightsChannel& c : weights_channels(own.bytes)) {
      const json& names =
          own_doc["meshes"][static_cast<std::size_t>(c.mesh)]["extras"]["targetNames"];
      for (std::size_t t = 0; t < names.size(); ++t) {
        const std::string n = names[t];
        if (n == "eyeBlinkLeft" || n == "mouthSmileLeft") continue;
        EXPECT_FLOAT_EQ(c.values[t], c.node == node_with_face ? 0.25f : 0.0f)
            << n << " on node " << c.node;
      }
    }
  }

  const fs::path godette = kAvatars / "godette.vrm";
  if (fs::exists(godette)) {
    const std::string in = read(godette);
    const GlbExport e = export_glb(dance, bytes_of(in), "godette", o);
    const json doc = glb_json(e.bytes);
    // The blink group's binds: weight / 100 on their morph targets while "blink" is 1.
    json blink;
    for (const json& g : doc["extensions"]["VRM"]["blendShapeMaster"]["blendShapeGroups"])
      if (g.value("presetName", "") == "blink") blink = g;
    ASSERT_FALSE(blink.is_null());
    ASSERT_FALSE(blink["binds"].empty());
    EXPECT_EQ(e.face_targets, static_cast<int>(blink["binds"].size()));
    const std::vector<WeightsChannel> channels = weights_channels(e.bytes);
    for (const json& b : blink["binds"]) {
      const int mesh = b["mesh"].get<int>(), index = b["index"].get<int>();
      bool found = false;
      for (const WeightsChannel& c : channels) {
        if (c.mesh != mesh) continue;
        found = true;
        const std::size_t targets = c.values.size() / frames;
        EXPECT_NEAR(c.values[4 * targets + static_cast<std::size_t>(index)],
                    std::min(1.0f, b["weight"].get<float>() / 100), 1e-6f);
        EXPECT_NEAR(c.values[3 * targets + static_cast<std::size_t>(index)], 0.0f, 1e-6f);
      }
      EXPECT_TRUE(found) << "mesh " << mesh;
    }
  }

  // A face track that does not fit the dance, or holds a NaN, is refused.
  GlbExportOptions bad = o;
  bad.face.weights.pop_back();
  EXPECT_THROW(export_glb(dance, bad), Error);
  bad = o;
  bad.face.weights[3] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(export_glb(dance, bad), Error);
  // The mannequin has no morph targets: nothing is driven, nothing breaks.
  EXPECT_EQ(export_glb(dance, o).face_targets, 0);
}

TEST(GltfExport, BadInputIsAnErrorNamingIt) {
  const Motion dance = swinging_dance(4);
  const auto message = [](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string junk = "this is not a glb at all, not even close";
  EXPECT_NE(message([&] { export_glb(dance, bytes_of(junk), "junk.glb"); }).find("junk.glb"),
            std::string::npos);
  // A figure whose bones have names no rule knows dances by its shape; with no shape either
  // (every bone at one point) it is refused for both.
  const std::vector<std::byte> m = mannequin_glb();
  json doc = glb_json(m);
  for (auto& n : doc["nodes"]) n["name"] = "bone";
  EXPECT_EQ(export_glb(dance, with_json(m, doc), "anonymous.glb").animated_bones, kJointCount);
  for (auto& n : doc["nodes"]) n["translation"] = {0.0, 0.0, 0.0};
  const std::string anon = message([&] { export_glb(dance, with_json(m, doc), "anonymous.glb"); });
  EXPECT_NE(anon.find("anonymous.glb: not a humanoid rig"), std::string::npos) << anon;
  EXPECT_NE(anon.find("anonymous.glb: not a humanoid skeleton (no height)"), std::string::npos)
      << anon;
  // Hips under a node scaled to nothing: the way into its frame cannot be inverted.
  doc = glb_json(m);
  doc["nodes"].push_back({{"name", "armature"}, {"scale", {0.0, 0.0, 0.0}}, {"children", {0}}});
  doc["scenes"][0]["nodes"] = {static_cast<int>(doc["nodes"].size()) - 1, kJointCount};
  const std::string flat = message([&] { export_glb(dance, with_json(m, doc), "flat.glb"); });
  EXPECT_NE(flat.find("flat.glb"), std::string::npos) << flat;
  // A dance with a NaN, or on another skeleton.
  Motion bad = dance;
  bad.rotation(2, kLeftHand).x() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(message([&] { export_glb(bad); }).find("dance"), std::string::npos);
  const Motion small = Motion::with_size(3, 5, 30.0f);
  EXPECT_NE(message([&] { export_glb(small); }).find("joints"), std::string::npos);
  EXPECT_NE(
      message([&] { export_glb(Motion::with_size(0, kJointCount, 30.0f)); }).find("no frames"),
      std::string::npos);
  // Truncated avatar.
  const std::vector<std::byte> cut(m.begin(),
                                   m.begin() + static_cast<std::ptrdiff_t>(m.size() / 2));
  EXPECT_NE(message([&] { export_glb(dance, cut, "cut.glb"); }).find("cut.glb: truncated GLB"),
            std::string::npos);
}

TEST(GltfExport, WritesTheFileAtomically) {
  const fs::path dir = fs::temp_directory_path() / "dancecraft_glb_export_test";
  fs::create_directories(dir);
  const fs::path out = dir / "dance.glb";
  const GlbExport e = write_dance_glb(out, swinging_dance(6), {});
  EXPECT_EQ(fs::file_size(out), e.bytes.size());
  const GltfRig back = import_gltf(out);
  EXPECT_EQ(back.animations.at(0).motion.num_frames, 6);
  EXPECT_THROW(write_dance_glb(dir / "x.glb", swinging_dance(2), dir / "missing.vrm"), Error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dancecraft::motion
