#include "dancecraft/motion/rig_map.hpp"

#include <gtest/gtest.h>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/bvh.hpp"

namespace dancecraft::motion {
namespace {

using namespace canonical;
const std::filesystem::path kData = DANCECRAFT_TEST_DATA;

Skeleton named(std::span<const std::string_view> names, std::string_view prefix) {
  Skeleton s;
  for (std::size_t i = 0; i < names.size(); ++i)
    if (!names[i].empty())
      s.add_joint(std::string(prefix) + std::string(names[i]), s.size() - 1, Vec3(0, 0.1f, 0));
  return s;
}

TEST(RigMap, DetectsMixamoWithAndWithoutPrefix) {
  const RigMap* mixamo = find_rig_map("mixamo");
  ASSERT_NE(mixamo, nullptr);
  for (std::string_view prefix : {"", "mixamorig:", "mixamorig1:"}) {
    const BoundRig b = detect_rig(named(std::span(mixamo->sources).first(kJointCount), prefix));
    ASSERT_NE(b.map, nullptr) << prefix;
    EXPECT_EQ(b.map->name, "mixamo") << prefix;
  }
}

TEST(RigMap, UnknownSkeletonIsRefused) {
  Skeleton s;
  s.add_joint("a", -1, Vec3::Zero());
  s.add_joint("b", 0, Vec3::UnitY());
  EXPECT_EQ(detect_rig(s).map, nullptr);
  Motion m = Motion::with_size(1, 2, 30);
  EXPECT_THROW(targets_from_skeleton(s, m, detect_rig(s), "odd.bvh"), Error);
}

// Each BVH source binds its map, and its figure stands the right way round.
TEST(RigMapData, BvhSourcesBindAndAreCorrectlySided) {
  struct Case {
    const char* file;
    const char* map;
    float fps;
    float scale;
    PositionChannels pos;
  };
  const Case cases[] = {
      {"motion/cmu/60/60_01_scaled.bvh.gz", "cmu-daz", 60, 1.28f, PositionChannels::kAuto},
      {"motion/cmu/61/61_05_scaled.bvh.gz", "cmu-daz", 60, 1.28f, PositionChannels::kAuto},
      {"motion/cmu-05-cc3/005_06.bvh.gz", "cc3", 60, 0.01f, PositionChannels::kAddToOffset},
      {"motion/bandai-1/data/dataset-1_dance-short_normal_001.bvh.gz", "bandai", 30, 0.01f,
       PositionChannels::kReplaceOffset},
      {"motion/bandai-2/data/dataset-2_walk_normal_001.bvh.gz", "bandai", 30, 0.01f,
       PositionChannels::kReplaceOffset},
  };
  for (const Case& c : cases) {
    BvhImportOptions o;
    o.fps = c.fps;
    o.positions = c.pos;
    const BvhClip bvh = import_bvh(kData / c.file, o);
    const BoundRig rig = detect_rig(bvh.skeleton);
    ASSERT_NE(rig.map, nullptr) << c.file;
    EXPECT_EQ(rig.map->name, c.map) << c.file;
    const PoseTargets pt = targets_from_skeleton(bvh.skeleton, bvh.motion, rig, c.file, c.scale);
    EXPECT_GT(left_side_agreement(pt), 0.9f) << c.file;
    // Standing human proportions in metres: hips 0.7-1.1 m over the lowest foot point.
    float low = 1e9f;
    double hips = 0;
    for (int f = 0; f < pt.num_frames; ++f) {
      low = std::min({low, pt.at(f, kLeftToes).y(), pt.at(f, kRightToes).y()});
      hips += pt.at(f, kHips).y();
    }
    hips /= pt.num_frames;
    EXPECT_GT(hips - low, 0.7) << c.file;
    EXPECT_LT(hips - low, 1.1) << c.file;
    EXPECT_NEAR(low, 0.0f, 0.08f) << c.file << ": feet should rest on the floor";
  }
}

}  // namespace
}  // namespace dancecraft::motion

#include "dancecraft/motion/gltf.hpp"

namespace dancecraft::motion {
namespace {

// The avatar rigs users bring: each binds a bone map, straight or through its VRM humanoid.
TEST(RigMapData, AvatarRigsBind) {
  struct Case {
    const char* file;
    const char* map;
  };
  const Case cases[] = {
      {"rpm-brunette-tpose.glb", "mixamo"},
      {"m2m-quaternius-male.glb", "ue-mannequin"},
      {"m2m-sintel.glb", "ue-mannequin"},
      {"m2m-rig-human-skeleton-only.glb", "ue-mannequin"},
      {"godette.vrm", "vrm"},
      {"cryptovoxels.vrm", "vrm"},
      {"vrm1-debug-robot.vrm", "vrm"},
      {"vrm1-isbinary-test-skeleton.vrm", "vrm"},
  };
  for (const Case& c : cases) {
    GltfImportOptions o;
    o.load_animations = false;
    GltfRig rig = import_gltf(kData / "avatars" / c.file, o);
    // A VRM's node names are its author's; its humanoid table names the bones.
    for (const auto& [bone, joint] : rig.humanoid) rig.skeleton.names[joint] = bone;
    const BoundRig b = detect_rig(rig.skeleton);
    ASSERT_NE(b.map, nullptr) << c.file;
    EXPECT_EQ(b.map->name, c.map) << c.file;
    // The rest pose of the rig gives targets a fit can use: no missing required joint.
    Motion rest = Motion::with_size(1, rig.skeleton.size(), 30);
    for (int j = 0; j < rig.skeleton.size(); ++j)
      rest.rotation(0, j) = rig.skeleton.rest_rotations[j];
    rest.root_translation[0] = rig.skeleton.offsets[0];
    EXPECT_NO_THROW(targets_from_skeleton(rig.skeleton, rest, b, c.file)) << c.file;
  }
}

TEST(RigMapData, MixamoPrefixedAvatarBinds) {
  // No avatar with "mixamorig:" names could be shipped: add the prefix to the plain-named one.
  GltfImportOptions o;
  o.load_animations = false;
  GltfRig rig = import_gltf(kData / "avatars/rpm-brunette-tpose.glb", o);
  for (std::string& n : rig.skeleton.names) n = "mixamorig:" + n;
  const BoundRig b = detect_rig(rig.skeleton);
  ASSERT_NE(b.map, nullptr);
  EXPECT_EQ(b.map->name, "mixamo");
  EXPECT_GE(b.matched, 22);
}

}  // namespace
}  // namespace dancecraft::motion
