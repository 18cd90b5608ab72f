#pragma once
// A dance on the canonical skeleton written as a GLB: onto an avatar the user brings (GLB or
// VRM, its meshes, skins, materials and extensions kept byte for byte, the dance added as its
// first animation), or onto a built-in mannequin (boxes skinned to the canonical joints) when
// there is none. Blender, three.js and glTF viewers play it as is.
//
// Each mapped bone's world rotation becomes G * A * R, as the web client's GltfRig does
// (web/src/retarget.js): G the canonical joint's world rotation, R the bone's rest world
// rotation. For the hips A matches the whole frame (up the spine, left across the thighs);
// for every other bone A is that same turn of the body followed by the swing that brings the
// bone's rest direction (towards its next mapped joint down the chain) onto the canonical
// one. So avatars modelled in an A-pose, arms down, facing -Z (VRM 0.x) or +X dance like
// T-posed ones facing +Z. The hips move with the canonical root, scaled by the avatar's hip
// height above its ankles.
#include <cstddef>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/motion/motion.hpp"

namespace dancecraft::motion {

// Expression weights over the dance, as named channels (0..1). A name drives the avatar's
// morph targets of that name (a mesh's extras.targetNames: ARKit's "eyeBlinkLeft" ...) and its
// VRM expression of that name: VRM 1.0 presets ("happy", "blink" ...) through their morph
// target binds, VRM 0.x blend shape groups by preset, with "happy" read as "joy", "sad" as
// "sorrow" and "relaxed" as "fun".
struct FaceTrack {
  std::vector<std::string> names;
  std::vector<float> weights;  // frame-major: weights[f * names.size() + i], one row per frame
};

struct GlbExportOptions {
  std::string animation_name = "dancecraft";
  FaceTrack face;  // empty: no morph-target animation
};

struct GlbExport {
  std::vector<std::byte> bytes;  // the GLB file
  int animated_bones = 0;        // bones that got a rotation channel
  std::vector<int> missing;      // canonical joints the avatar has no bone for
  float scale = 1.0f;            // avatar units per canonical metre
  bool vrm_humanoid = false;     // bones from the file's VRM humanoid map, not from names
  int face_targets = 0;          // morph targets the face channel drives
};

// `motion` is on motion::canonical::skeleton(); `avatar` a GLB or VRM file's bytes, named
// `source` in errors (not a GLB, damaged, not a humanoid rig, non-finite motion).
GlbExport export_glb(const Motion& motion, std::span<const std::byte> avatar,
                     std::string_view source, const GlbExportOptions& = {});
// The same on the built-in mannequin.
GlbExport export_glb(const Motion& motion, const GlbExportOptions& = {});
// The mannequin itself, at rest: a skinned GLB of the canonical skeleton, 1.75 m tall.
std::vector<std::byte> mannequin_glb();

// Writes `motion` to `out` (atomically) on the avatar file, or on the mannequin when
// `avatar` is empty.
GlbExport write_dance_glb(const std::filesystem::path& out, const Motion& motion,
                          const std::filesystem::path& avatar, const GlbExportOptions& = {});

}  // namespace dancecraft::motion
