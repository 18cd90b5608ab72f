// libFuzzer target for the GLB parser, the structural bone map and the GLB exporter that reads
// an avatar: bad input may only throw dancecraft::Error, what the parser accepts must pass the
// skeleton's and the clips' own checks, and a dance the exporter writes onto an input must
// parse back with it.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <span>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/gltf.hpp"
#include "dancecraft/motion/gltf_export.hpp"
#include "dancecraft/motion/rig_structure.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace motion = dancecraft::motion;
  const auto bytes = std::as_bytes(std::span(data, size));
  std::optional<motion::GltfRig> rig;
  try {
    rig = motion::parse_glb(bytes, "fuzz.glb");
  } catch (const dancecraft::Error&) {
    return 0;
  }
  rig->skeleton.validate("fuzz.glb");
  for (const auto& a : rig->animations) a.motion.validate("fuzz.glb");
  // The structural bone map on the rig at rest (the exporter below maps rigs that carry no VRM
  // humanoid by names and by this): a refusal is an Error, never a crash.
  std::vector<dancecraft::Transform> rest(static_cast<std::size_t>(rig->skeleton.size()));
  motion::rest_pose(rig->skeleton, rest);
  std::vector<motion::RigJoint> joints;
  for (std::size_t j = 0; j < rest.size(); ++j)
    joints.push_back({rig->skeleton.names[j], rig->skeleton.parents[j], rest[j].translation, true});
  try {
    motion::map_by_structure(joints, "fuzz.glb");
  } catch (const dancecraft::Error&) {
  }

  motion::Motion dance = motion::Motion::with_size(2, motion::canonical::kJointCount, 30.0f);
  dance.rotation(1, motion::canonical::kLeftUpperArm) = dancecraft::Quat(0.8f, 0.0f, 0.6f, 0.0f);
  dance.root_translation[1] = dancecraft::Vec3(0.1f, 0.9f, 0.0f);
  std::optional<motion::GlbExport> out;
  try {
    out = motion::export_glb(dance, bytes, "fuzz.glb");
  } catch (const dancecraft::Error&) {
    return 0;
  }
  const motion::GltfRig back = motion::parse_glb(out->bytes, "exported fuzz.glb");
  if (back.animations.empty() || back.animations[0].name != "dancecraft") std::abort();
  return 0;
}
