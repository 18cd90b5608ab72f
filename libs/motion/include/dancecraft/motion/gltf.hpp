#pragma once
// glTF 2.0 rig and animation import (.glb, .gltf, .vrm) through tinygltf. It reads what a
// skeleton and its clips need: node transforms, skins and animation accessors. Meshes and
// images are never decoded, so a file whose meshes need a decoder we lack still gives its rig;
// EXT_meshopt_compression views that the rig needs are decoded with meshoptimizer. Errors
// name the file (dancecraft::Error), and a required extension that cannot be handled is named;
// a file over one of the GltfLimits is refused, naming the cap.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dancecraft/core/math.hpp"
#include "dancecraft/motion/motion.hpp"
#include "dancecraft/motion/skeleton.hpp"

namespace dancecraft::motion {

struct GltfAnimation {
  std::string name;  // the animation's name, or "animation_<index>" when it has none
  Motion motion;     // on GltfRig::skeleton; joint_translation is set only when a joint
                     // other than the root moves away from its rest offset (IK-style rigs)
};

struct GltfRig {
  // The skin joints (union over skins, first skin first) or, for a VRM without a skin, the
  // humanoid nodes and their ancestors; parents-first, parent = nearest listed ancestor.
  // Names are node names ("node_<i>" when empty, "<name>#<i>" when repeated). The root joint
  // carries every transform above it (scene Y-up conversion, armature rotation and scale),
  // and node scales are folded into the offsets, so FK gives glTF world positions (Y up,
  // glTF units, which are metres by the spec).
  Skeleton skeleton;
  std::vector<int> node_of_joint;  // glTF node of each joint; -1 for an added common root
  // Per joint: world_j (from forward_kinematics) * inverse_bind[j] is glTF's joint matrix,
  // i.e. the skin's inverse bind matrix re-expressed for the rigid joint frames above.
  // Joints in no skin get the inverse of their rest transform (bound at rest).
  std::vector<Eigen::Matrix4f> inverse_bind;
  std::vector<GltfAnimation> animations;
  // VRM humanoid bone ("hips", "leftUpperArm", ...) -> joint index, from VRM 0.x
  // (extensions.VRM) or VRM 1.0 (extensions.VRMC_vrm); empty for a plain glTF.
  std::vector<std::pair<std::string, int>> humanoid;
  std::vector<std::string> extensions_required;
  // Per joint, with GltfImportOptions::read_skin_weights (else empty): whether a vertex of a
  // skinned mesh has weight on it (JOINTS_0 / WEIGHTS_0) or a mesh without a skin hangs from
  // it (a rigid part: the nearest joint at or above the mesh's node). IK targets and control
  // bones have none. All true when no skinned primitive has both attributes, and a skin whose
  // weights cannot be read here (Draco, sparse, malformed) counts all its joints.
  std::vector<bool> weighted;

  // Joint of a VRM humanoid bone, or -1.
  int humanoid_joint(std::string_view bone) const;
  // Animation with this exact name, or nullptr.
  const GltfAnimation* find_animation(std::string_view name) const;
};

// Caps on what one glTF file may hold, checked before tinygltf builds its model (counts and
// nesting, from a scan of the JSON) and while the importer decodes (bytes), so that a hostile
// upload or fetched avatar cannot exhaust memory, time or the stack. They are generous: the
// largest files in shared/data hold 121 nodes, 7 skins, 10 meshes, 7064 accessors and
// bufferViews, 2 buffers, 44 animations, JSON 9 levels deep and about 45 MB decoded.
struct GltfLimits {
  std::size_t max_nodes = 65'536;
  std::size_t max_skins = 1'024;
  std::size_t max_meshes = 16'384;
  std::size_t max_accessors = 262'144;
  std::size_t max_buffer_views = 262'144;
  std::size_t max_buffers = 256;
  std::size_t max_animations = 16'384;
  // tinygltf turns "extras" and "extensions" into values recursively; deeper JSON would
  // overflow the stack.
  std::size_t max_json_depth = 64;
  // Buffers as loaded, plus EXT_meshopt_compression views as decoded, plus accessors as read
  // into floats, over the whole import.
  std::size_t max_decoded_bytes = std::size_t{512} << 20;
};

struct GltfImportOptions {
  // Sampling rate of every clip. Default: the key rate the file was baked at (e.g. 24).
  std::optional<float> fps;
  bool load_animations = true;
  bool read_skin_weights = false;  // fills GltfRig::weighted
  GltfLimits limits;
};

// Reads a .glb, .vrm or .gltf file (gzip is inflated; a .gltf may reference .bin files).
GltfRig import_gltf(const std::filesystem::path& path, const GltfImportOptions& = {});
// Parses GLB bytes (for tests and fuzzing); never reads other files. `source` names the input.
GltfRig parse_glb(std::span<const std::byte> bytes, std::string_view source,
                  const GltfImportOptions& = {});

}  // namespace dancecraft::motion
