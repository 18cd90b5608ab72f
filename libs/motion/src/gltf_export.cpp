#include "dancecraft/motion/gltf_export.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/gltf.hpp"
#include "dancecraft/motion/humanoid_names.hpp"
#include "dancecraft/motion/rig_structure.hpp"
#include "glb_container.hpp"

// The avatar's JSON is edited as JSON (nlohmann) and its BIN chunk is copied, rather than
// round-tripping the file through tinygltf's writer: that writer would re-encode images,
// drop the byte length of EXT_meshopt_compression fallback buffers and rewrite extensions it
// does not model, so a VRM or a compressed avatar would not come back as it went in.

namespace dancecraft::motion {
namespace {

using nlohmann::json;
using namespace canonical;
using Affine = Eigen::Affine3f;

constexpr int kFloat = 5126;
constexpr int kUnsignedShort = 5123;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr std::size_t kMaxNodes = 100'000;

// The forearm's share of the hand's roll. The library carries pronation as the hand's roll
// about the forearm (docs/motion.md, twist); left all at the wrist, the skin there pinches.
// Half goes to the forearm bone, the page's FOREARM_ROLL_SHARE (web/src/retarget.js); the hand's
// world rotation and every joint's place stay as the dance has them.
constexpr float kForearmRollShare = 0.5f;

// That share of `hand` (a local rotation under the forearm, whose bone runs along X), as a
// roll about X; a bend of the wrist passes nothing on.
Quat forearm_roll(const Quat& hand) {
  const float n = std::hypot(hand.w(), hand.x());
  if (n < 1e-6f) return Quat::Identity();  // a half-turn swing: no roll to speak of
  const float half = kForearmRollShare * std::atan2(hand.x() / n, hand.w() / n);
  return Quat(std::cos(half), std::sin(half), 0.0f, 0.0f);
}

// The new bytes of a file: appended to the BIN chunk, each piece on a 4-byte boundary.
class BinWriter {
 public:
  explicit BinWriter(std::vector<unsigned char> bin) : bin_(std::move(bin)) { pad(); }
  // A bufferView of `bytes` (and its index in `views`).
  int view(std::span<const unsigned char> bytes, json& views, int target = 0) {
    json v = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes.size()}};
    if (target != 0) v["target"] = target;
    bin_.insert(bin_.end(), bytes.begin(), bytes.end());
    pad();
    views.push_back(std::move(v));
    return static_cast<int>(views.size()) - 1;
  }
  template <class T>
  int accessor(std::span<const T> values, int component, int count, std::string_view type,
               json& doc, int target = 0) {
    const auto* p = reinterpret_cast<const unsigned char*>(values.data());
    const int v = view({p, values.size_bytes()}, doc["bufferViews"], target);
    doc["accessors"].push_back(
        {{"bufferView", v}, {"componentType", component}, {"count", count}, {"type", type}});
    return static_cast<int>(doc["accessors"].size()) - 1;
  }
  const std::vector<unsigned char>& bytes() const { return bin_; }

 private:
  void pad() { bin_.resize((bin_.size() + 3) / 4 * 4, 0); }
  std::vector<unsigned char> bin_;
};

json& array_at(json& doc, const char* key) {
  if (!doc.contains(key)) doc[key] = json::array();
  if (!doc[key].is_array())
    throw std::runtime_error(std::string("\"") + key + "\" is not an array");
  return doc[key];
}

float number(const json& v, float fallback) { return v.is_number() ? v.get<float>() : fallback; }

// A node's rest transform in its parent.
struct NodeRest {
  Quat rotation = Quat::Identity();
  Vec3 translation = Vec3::Zero();
  Vec3 scale = Vec3::Ones();
  Affine local = Affine::Identity();
  int parent = -1;
  int depth = 0;
  bool has_matrix = false;
};

std::vector<NodeRest> read_nodes(const json& nodes, std::string_view source) {
  if (nodes.size() > kMaxNodes) fail(source, "more than 100000 nodes");
  std::vector<NodeRest> out(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const json& n = nodes[i];
    NodeRest& r = out[i];
    if (const auto m = n.find("matrix"); m != n.end() && m->is_array() && m->size() == 16) {
      Eigen::Matrix4f mat;
      for (int k = 0; k < 16; ++k) mat(k % 4, k / 4) = number((*m)[static_cast<std::size_t>(k)], 0);
      r.local.matrix() = mat;
      r.has_matrix = true;
      Mat3 rot, scale;
      r.local.computeRotationScaling(&rot, &scale);
      r.rotation = Quat(rot).normalized();
      r.translation = r.local.translation();
      r.scale = scale.diagonal();
    } else {
      if (const auto t = n.find("translation"); t != n.end() && t->is_array() && t->size() == 3)
        r.translation = Vec3(number((*t)[0], 0), number((*t)[1], 0), number((*t)[2], 0));
      if (const auto q = n.find("rotation"); q != n.end() && q->is_array() && q->size() == 4)
        r.rotation =
            Quat(number((*q)[3], 1), number((*q)[0], 0), number((*q)[1], 0), number((*q)[2], 0));
      if (const auto s = n.find("scale"); s != n.end() && s->is_array() && s->size() == 3)
        r.scale = Vec3(number((*s)[0], 1), number((*s)[1], 1), number((*s)[2], 1));
      if (r.rotation.norm() < 1e-6f) r.rotation = Quat::Identity();
      r.rotation.normalize();
      r.local = Affine::Identity();
      r.local.translate(r.translation).rotate(r.rotation).scale(r.scale);
    }
    if (!r.local.matrix().allFinite())
      fail(source, "node " + std::to_string(i) + " has a non-finite transform");
  }
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const auto c = nodes[i].find("children");
    if (c == nodes[i].end() || !c->is_array()) continue;
    for (const json& child : *c) {
      if (!child.is_number_integer())
        fail(source, "node " + std::to_string(i) + " has a child that is not an index");
      const auto k = child.get<long long>();
      if (k < 0 || static_cast<std::size_t>(k) >= out.size() ||
          out[static_cast<std::size_t>(k)].parent >= 0 || static_cast<std::size_t>(k) == i)
        fail(source, "node " + std::to_string(i) + " has a bad child " + std::to_string(k));
      out[static_cast<std::size_t>(k)].parent = static_cast<int>(i);
    }
  }
  // Depths, refusing cycles (a node that is its own ancestor): each node's path up to the
  // first node whose depth is known, then back down it, so a deep chain costs O(nodes).
  std::vector<char> known(out.size(), 0);
  std::vector<int> path;
  for (std::size_t i = 0; i < out.size(); ++i) {
    path.clear();
    int n = static_cast<int>(i);
    while (n >= 0 && !known[static_cast<std::size_t>(n)]) {
      path.push_back(n);
      if (path.size() > out.size()) fail(source, "the node hierarchy has a cycle");
      n = out[static_cast<std::size_t>(n)].parent;
    }
    int d = n < 0 ? -1 : out[static_cast<std::size_t>(n)].depth;
    for (auto it = path.rbegin(); it != path.rend(); ++it) {
      out[static_cast<std::size_t>(*it)].depth = ++d;
      known[static_cast<std::size_t>(*it)] = 1;
    }
  }
  return out;
}

// World rest matrices, parents first.
std::vector<Affine> world_rest(const std::vector<NodeRest>& nodes, std::span<const int> order) {
  std::vector<Affine> world(nodes.size(), Affine::Identity());
  for (const int n : order) {
    const NodeRest& r = nodes[static_cast<std::size_t>(n)];
    world[static_cast<std::size_t>(n)] =
        r.parent < 0 ? r.local : world[static_cast<std::size_t>(r.parent)] * r.local;
  }
  return world;
}

Quat rotation_of(const Affine& m) {
  Mat3 rot, scale;
  m.computeRotationScaling(&rot, &scale);
  return Quat(rot).normalized();
}

// Canonical rest world positions of the joints.
std::array<Vec3, kJointCount> canonical_rest() {
  std::vector<Transform> w(kJointCount);
  rest_pose(skeleton(), w);
  std::array<Vec3, kJointCount> out;
  for (int j = 0; j < kJointCount; ++j)
    out[static_cast<std::size_t>(j)] = w[static_cast<std::size_t>(j)].translation;
  return out;
}

// Below this distance (glTF units) two joints are one point: Godette's spine sits on its hips.
constexpr float kSamePoint = 1e-4f;

// The first mapped joint down j's primary chain (its main child, that one's, ...) that is
// not at j's own place, or -1.
int next_mapped(int j, const std::array<int, kJointCount>& node_of,
                const std::vector<Affine>& world) {
  const auto at = [&](int t) {
    return Vec3(
        world[static_cast<std::size_t>(node_of[static_cast<std::size_t>(t)])].translation());
  };
  for (int t = primary_child_target(j); t < kJointCount; t = primary_child_target(t))
    if (node_of[static_cast<std::size_t>(t)] >= 0 && (at(t) - at(j)).norm() > kSamePoint) return t;
  return -1;
}

int nearest_mapped_ancestor(int j, const std::array<int, kJointCount>& node_of) {
  for (int p = skeleton().parents[static_cast<std::size_t>(j)]; p >= 0;
       p = skeleton().parents[static_cast<std::size_t>(p)])
    if (node_of[static_cast<std::size_t>(p)] >= 0) return p;
  return -1;
}

// Avatar frame -> canonical axes from the hips, thighs and spine, or nullopt when degenerate.
std::optional<Quat> hips_align(const std::array<int, kJointCount>& node_of,
                               const std::vector<Affine>& world) {
  const auto pos = [&](int j) {
    return Vec3(
        world[static_cast<std::size_t>(node_of[static_cast<std::size_t>(j)])].translation());
  };
  for (const int j : {kHips, kLeftUpperLeg, kRightUpperLeg})
    if (node_of[static_cast<std::size_t>(j)] < 0) return std::nullopt;
  const Vec3 across = pos(kLeftUpperLeg) - pos(kRightUpperLeg);
  if (across.norm() < 1e-6f) return std::nullopt;
  const Vec3 left = across.normalized();
  const int above = next_mapped(kHips, node_of, world);
  if (above < 0) return std::nullopt;
  Vec3 up = pos(above) - pos(kHips);
  up -= up.dot(left) * left;
  if (up.norm() < kSamePoint) return std::nullopt;
  up.normalize();
  Mat3 basis;
  basis.col(0) = left;
  basis.col(1) = up;
  basis.col(2) = left.cross(up);
  return Quat(basis).conjugate();
}

struct Mapping {
  std::array<int, kJointCount> node_of{};
  std::vector<int> missing;
  bool vrm = false;
};

Mapping map_bones(const GltfRig& rig, const json& nodes, const std::vector<Affine>& world,
                  std::string_view source) {
  Mapping m;
  m.node_of.fill(-1);
  const auto node_of_joint = [&](int joint) {
    return joint >= 0 && static_cast<std::size_t>(joint) < rig.node_of_joint.size()
               ? rig.node_of_joint[static_cast<std::size_t>(joint)]
               : -1;
  };
  if (!rig.humanoid.empty()) {
    m.vrm = true;
    for (int j = 0; j < kJointCount; ++j)
      m.node_of[static_cast<std::size_t>(j)] = node_of_joint(rig.humanoid_joint(joint_name(j)));
    std::string lacking;
    for (const int j : required_humanoid_joints())
      if (m.node_of[static_cast<std::size_t>(j)] < 0)
        lacking += (lacking.empty() ? "" : ", ") + std::string(joint_name(j));
    if (!lacking.empty()) fail(source, "its VRM humanoid has no bone for " + lacking);
  } else {
    // The skin joints by their own node names (the importer's names are made unique), with
    // their nearest listed ancestors, rest world positions and whether a vertex follows them
    // (the importer reads the skins' vertex weights), as the web client's GltfRig gives them
    // to mapRig: names win, the skeleton's shape fills what they miss or maps it alone.
    std::vector<RigJoint> joints;
    std::vector<int> node_index;
    std::vector<int> listed(rig.node_of_joint.size(), -1);  // rig joint -> index in `joints`
    for (std::size_t k = 0; k < rig.node_of_joint.size(); ++k) {
      const int n = rig.node_of_joint[k];
      if (n < 0) continue;
      const json& node = nodes[static_cast<std::size_t>(n)];
      const auto name = node.find("name");
      const int p = rig.skeleton.parents[k];  // parents first: already listed, or none
      listed[k] = static_cast<int>(joints.size());
      joints.push_back({name != node.end() && name->is_string() ? name->get<std::string>() : "",
                        p >= 0 ? listed[static_cast<std::size_t>(p)] : -1,
                        world[static_cast<std::size_t>(n)].translation(),
                        rig.weighted.size() != rig.node_of_joint.size() || rig.weighted[k]});
      node_index.push_back(n);
    }
    // The named hips stay even where they carry no thigh (Quaternius' CharacterArmature): the
    // exporter carries such thighs with them (below), where the browser takes the shape's hips.
    MapRigOptions options;
    options.hips_carry_legs = false;
    const RigMap g = map_rig(joints, source, options);
    for (int j = 0; j < kJointCount; ++j) {
      const int b = g.bone[static_cast<std::size_t>(j)];
      m.node_of[static_cast<std::size_t>(j)] = b < 0 ? -1 : node_index[static_cast<std::size_t>(b)];
    }
  }
  for (int j = 0; j < kJointCount; ++j) {
    if (m.node_of[static_cast<std::size_t>(j)] < 0) {
      m.missing.push_back(j);
      continue;
    }
    for (int k = 0; k < j; ++k)
      if (m.node_of[static_cast<std::size_t>(k)] == m.node_of[static_cast<std::size_t>(j)])
        fail(source, "one node is both its " + std::string(joint_name(k)) + " and its " +
                         std::string(joint_name(j)));
  }
  return m;
}

Quat same_hemisphere(const Quat& q, const Quat& previous) {
  return q.dot(previous) < 0 ? Quat(-q.w(), -q.x(), -q.y(), -q.z()) : q;
}

// One morph target a face channel drives: target `index` of mesh `mesh`, at `scale` of the
// channel's weight.
struct MorphBind {
  int mesh, index, channel;
  float scale;
};

int morph_count(const json& meshes, int mesh) {
  if (mesh < 0 || static_cast<std::size_t>(mesh) >= meshes.size()) return 0;
  const json& m = meshes[static_cast<std::size_t>(mesh)];
  const auto p = m.find("primitives");
  if (p == m.end() || !p->is_array() || p->empty() || !(*p)[0].is_object()) return 0;
  const auto t = (*p)[0].find("targets");
  return t != (*p)[0].end() && t->is_array() ? static_cast<int>(t->size()) : 0;
}

int int_or(const json& j, const char* key, int fallback) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number_integer() && it->get<long long>() >= 0 &&
                 it->get<long long>() < (1LL << 30)
             ? static_cast<int>(it->get<long long>())
             : fallback;
}

// The face channels' binds in this file: morph targets by name, then VRM expressions. Binds
// that point outside the file are left out.
// `expressions_only`: the file has a VRM humanoid (map_bones found it), so its face is its
// expressions.
std::vector<MorphBind> face_binds(const json& doc, const FaceTrack& face, bool expressions_only) {
  std::vector<MorphBind> binds;
  const json empty = json::array();
  const json& meshes = doc.contains("meshes") && doc["meshes"].is_array() ? doc["meshes"] : empty;
  const json& nodes = doc.contains("nodes") && doc["nodes"].is_array() ? doc["nodes"] : empty;
  const auto add = [&](int mesh, int index, int channel, float scale) {
    if (index >= 0 && index < morph_count(meshes, mesh) && std::isfinite(scale))
      binds.push_back({mesh, index, channel, scale});
  };
  const auto channel_of = [&](std::string_view name) {
    for (std::size_t i = 0; i < face.names.size(); ++i)
      if (face.names[i] == name) return static_cast<int>(i);
    return -1;
  };
  // A VRM's face is its expressions, as in the browser (three-vrm): its target names are not
  // read as well, or a target named like an expression would be driven twice.
  for (std::size_t m = 0; m < meshes.size() && !expressions_only; ++m) {
    const json* names = nullptr;
    if (meshes[m].is_object() && meshes[m].contains("extras") && meshes[m]["extras"].is_object() &&
        meshes[m]["extras"].contains("targetNames"))
      names = &meshes[m]["extras"]["targetNames"];
    if (!names || !names->is_array()) continue;
    for (std::size_t t = 0; t < names->size(); ++t)
      if ((*names)[t].is_string())
        if (const int c = channel_of((*names)[t].get<std::string>()); c >= 0)
          add(static_cast<int>(m), static_cast<int>(t), c, 1.0f);
  }
  const json* ext =
      doc.contains("extensions") && doc["extensions"].is_object() ? &doc["extensions"] : nullptr;
  // VRM 1.0: expressions.preset.<name>.morphTargetBinds [{node, index, weight 0..1}].
  if (ext && ext->contains("VRMC_vrm") && (*ext)["VRMC_vrm"].is_object()) {
    const json& vrm = (*ext)["VRMC_vrm"];
    if (vrm.contains("expressions") && vrm["expressions"].is_object())
      for (const char* group : {"preset", "custom"}) {
        const auto g = vrm["expressions"].find(group);
        if (g == vrm["expressions"].end() || !g->is_object()) continue;
        for (const auto& [name, expression] : g->items()) {
          const int c = channel_of(name);
          if (c < 0 || !expression.is_object() || !expression.contains("morphTargetBinds") ||
              !expression["morphTargetBinds"].is_array())
            continue;
          for (const json& b : expression["morphTargetBinds"]) {
            if (!b.is_object()) continue;
            const int node = int_or(b, "node", -1);
            if (node < 0 || static_cast<std::size_t>(node) >= nodes.size() ||
                !nodes[static_cast<std::size_t>(node)].is_object())
              continue;
            add(int_or(nodes[static_cast<std::size_t>(node)], "mesh", -1), int_or(b, "index", -1),
                c,
                b.contains("weight") && b["weight"].is_number() ? b["weight"].get<float>() : 1.0f);
          }
        }
      }
  }
  // VRM 0.x: blendShapeMaster.blendShapeGroups [{presetName, binds [{mesh, index, weight
  // 0..100}]}].
  if (ext && ext->contains("VRM") && (*ext)["VRM"].is_object()) {
    const json& vrm = (*ext)["VRM"];
    static constexpr std::pair<std::string_view, std::string_view> kVrm0[] = {
        {"happy", "joy"},   {"sad", "sorrow"},          {"relaxed", "fun"},
        {"angry", "angry"}, {"surprised", "surprised"}, {"blink", "blink"}};
    if (vrm.contains("blendShapeMaster") && vrm["blendShapeMaster"].is_object() &&
        vrm["blendShapeMaster"].contains("blendShapeGroups") &&
        vrm["blendShapeMaster"]["blendShapeGroups"].is_array())
      for (const json& g : vrm["blendShapeMaster"]["blendShapeGroups"]) {
        if (!g.is_object() || !g.contains("presetName") || !g["presetName"].is_string()) continue;
        const std::string preset = g["presetName"].get<std::string>();
        int c = -1;
        for (const auto& [ours, theirs] : kVrm0)
          if (preset == theirs) c = channel_of(ours);
        if (c < 0 || !g.contains("binds") || !g["binds"].is_array()) continue;
        for (const json& b : g["binds"])
          if (b.is_object())
            add(int_or(b, "mesh", -1), int_or(b, "index", -1), c,
                (b.contains("weight") && b["weight"].is_number() ? b["weight"].get<float>()
                                                                 : 100.0f) /
                    100.0f);
      }
  }
  return binds;
}

// ---------------------------------------------------------------------------------------
// bake(): the dance onto the avatar, as passes in the order bake() runs them.

// Refuses a dance or face track that does not fit the canonical skeleton, before the avatar
// is read, so the error names the dance rather than a symptom in the file.
void check_dance(const Motion& motion, const FaceTrack& face, std::string_view source) {
  if (motion.num_joints != kJointCount)
    fail(source, "the dance has " + std::to_string(motion.num_joints) +
                     " joints, the canonical skeleton " +
                     std::to_string(static_cast<int>(kJointCount)));
  if (motion.num_frames < 1) fail(source, "the dance has no frames");
  if (!(motion.fps > 0.0f) || !std::isfinite(motion.fps))
    fail(source, "the dance has no frame rate");
  motion.validate("dance for " + std::string(source));
  if (face.weights.size() != face.names.size() * static_cast<std::size_t>(motion.num_frames))
    fail(source, "the face track has " + std::to_string(face.weights.size()) + " weights for " +
                     std::to_string(face.names.size()) + " names and " +
                     std::to_string(motion.num_frames) + " frames");
  for (const float w : face.weights)
    if (!std::isfinite(w)) fail(source, "the face track has a weight that is not finite");
}

// The avatar's skins through the importer, which alone knows their joints and vertex
// weights; its animations are not needed, the dance replaces them as the first.
GltfRig read_rig(glb::Bytes avatar, std::string_view source) {
  GltfImportOptions rig_only;
  rig_only.load_animations = false;
  rig_only.read_skin_weights = true;
  return parse_glb(std::as_bytes(avatar), source, rig_only);
}

// The JSON chunk as a document to edit (see the top of this file for why not tinygltf's).
json read_json(const glb::Layout& layout, std::string_view source) {
  json doc = json::parse(layout.json.begin(), layout.json.end(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) fail(source, "its JSON chunk does not parse");
  return doc;
}

// The avatar at rest: every node's transform, in parents-first order, and in the world.
struct RestPose {
  std::vector<NodeRest> nodes;
  std::vector<int> order;  // by depth, parents first
  std::vector<Affine> world;
};

// The nodes' rest, which every later pass measures the bones against.
RestPose read_rest_pose(const json& nodes_json, std::string_view source) {
  RestPose rest;
  rest.nodes = read_nodes(nodes_json, source);
  const std::vector<NodeRest>& nodes = rest.nodes;
  rest.order.resize(nodes.size());
  for (std::size_t i = 0; i < rest.order.size(); ++i) rest.order[i] = static_cast<int>(i);
  std::stable_sort(rest.order.begin(), rest.order.end(), [&](int a, int b) {
    return nodes[static_cast<std::size_t>(a)].depth < nodes[static_cast<std::size_t>(b)].depth;
  });
  rest.world = world_rest(nodes, rest.order);
  return rest;
}

// A per mapped joint, so every rig dances from the canonical rest pose whatever its own. The hips'
// frame comes first and every other bone's A starts from it: a bone's swing onto the
// canonical direction alone would leave its twist about that direction as modelled, so on an
// avatar modelled facing -Z (VRM 0.x) or +X the legs would turn to face +Z and the chest
// would not.
std::array<std::optional<Quat>, kJointCount> align_bones(
    const Mapping& map, const std::vector<Affine>& world,
    const std::array<Vec3, kJointCount>& canon) {
  const auto node = [&](int j) { return map.node_of[static_cast<std::size_t>(j)]; };
  const auto pos = [&](int j) {
    return Vec3(world[static_cast<std::size_t>(node(j))].translation());
  };
  std::array<std::optional<Quat>, kJointCount> align{};
  const std::optional<Quat> facing = hips_align(map.node_of, world);
  const Quat body = facing.value_or(Quat::Identity());
  for (int j = 0; j < kJointCount; ++j) {
    if (node(j) < 0) continue;
    if (j == kHips && facing) {
      align[kHips] = facing;
      continue;
    }
    const int c = next_mapped(j, map.node_of, world);
    if (c < 0) continue;
    const Vec3 have = body * (pos(c) - pos(j));
    const Vec3 want = canon[static_cast<std::size_t>(c)] - canon[static_cast<std::size_t>(j)];
    if (have.norm() > 1e-7f && want.norm() > 1e-7f)
      align[static_cast<std::size_t>(j)] =
          Quat::FromTwoVectors(have.normalized(), want.normalized()) * body;
  }
  // A bone with nothing mapped below it (hands, head, toes) keeps its rest relation to the
  // bone above it.
  for (int j = 0; j < kJointCount; ++j) {
    if (node(j) < 0 || align[static_cast<std::size_t>(j)]) continue;
    const int a = nearest_mapped_ancestor(j, map.node_of);
    align[static_cast<std::size_t>(j)] =
        a >= 0 && align[static_cast<std::size_t>(a)] ? *align[static_cast<std::size_t>(a)] : body;
  }
  return align;
}

// The canonical joint each mapped bone turns as. A bone that stands for canonical joints the
// rig lacks below it (a torso for chest and upper chest) turns as the last of them, so what
// hangs from it (the shoulders, the neck) turns as it does on the canonical skeleton.
std::array<int, kJointCount> stand_in_joints(const Mapping& map, const std::vector<Affine>& world) {
  const auto node = [&](int j) { return map.node_of[static_cast<std::size_t>(j)]; };
  std::array<int, kJointCount> turns_as{};
  for (int j = 0; j < kJointCount; ++j) {
    turns_as[static_cast<std::size_t>(j)] = j;
    if (node(j) < 0) continue;
    const int c = next_mapped(j, map.node_of, world);
    if (c < 0) continue;
    for (int t = primary_child_target(j); t < kJointCount && t != c && node(t) < 0;
         t = primary_child_target(t))
      turns_as[static_cast<std::size_t>(j)] = t;
  }
  return turns_as;
}

// Each mapped bone's target world rotation at rest, A * R, and the joint of each node.
struct BoneTargets {
  std::vector<int> joint_of_node;  // -1: a node the dance does not drive
  std::array<Quat, kJointCount> target{};
};

// What the frame loop looks up per node: which joint drives it, and at what rest rotation.
BoneTargets bone_targets(const Mapping& map, const std::vector<Affine>& world,
                         const std::array<std::optional<Quat>, kJointCount>& align) {
  const auto node = [&](int j) { return map.node_of[static_cast<std::size_t>(j)]; };
  BoneTargets b;
  b.joint_of_node.assign(world.size(), -1);
  for (int j = 0; j < kJointCount; ++j) {
    if (node(j) < 0) continue;
    b.joint_of_node[static_cast<std::size_t>(node(j))] = j;
    b.target[static_cast<std::size_t>(j)] = (*align[static_cast<std::size_t>(j)] *
                                             rotation_of(world[static_cast<std::size_t>(node(j))]))
                                                .normalized();
  }
  return b;
}

// Where the canonical root lands in the avatar's units.
struct Placement {
  float scale = 1.0f;  // avatar units per canonical metre
  float ground = 0;    // the avatar's floor height
};

// Scale and ground from the hips' height above the ankles (the knees when the rig has no
// feet), so the mesh is never decoded and hair or props do not count.
Placement place_hips(const Mapping& map, const std::vector<Affine>& world,
                     const std::array<Vec3, kJointCount>& canon) {
  const auto node = [&](int j) { return map.node_of[static_cast<std::size_t>(j)]; };
  const auto pos = [&](int j) {
    return Vec3(world[static_cast<std::size_t>(node(j))].translation());
  };
  Placement p;
  const float hips_y = pos(kHips).y();
  const bool feet = node(kLeftFoot) >= 0 && node(kRightFoot) >= 0;
  const int low_l = feet ? kLeftFoot : kLeftLowerLeg, low_r = feet ? kRightFoot : kRightLowerLeg;
  const float avatar_drop = hips_y - 0.5f * (pos(low_l).y() + pos(low_r).y());
  const float canon_drop = canon[kHips].y() - 0.5f * (canon[static_cast<std::size_t>(low_l)].y() +
                                                      canon[static_cast<std::size_t>(low_r)].y());
  p.scale = avatar_drop > 1e-6f ? avatar_drop / canon_drop : 1.0f;
  p.ground = hips_y - canon[kHips].y() * p.scale;
  return p;
}

// Mapped bones that do not hang below their canonical parent's bone, per node.
struct Carried {
  std::vector<int> carrier;  // node whose motion carries a detached bone, or -1
  std::vector<Vec3> offset;  // its rest position in that node's rest frame
};

// A mapped bone that does not hang below the bone of its canonical parent (IK-style feet
// under the rig's root, thighs beside the hips) is carried by that bone as it was at rest:
// its rest position in that bone's rest frame, a translation channel of its own.
Carried detached_bones(const Mapping& map, const RestPose& rest) {
  const std::vector<NodeRest>& nodes = rest.nodes;
  const auto node = [&](int j) { return map.node_of[static_cast<std::size_t>(j)]; };
  const auto pos = [&](int j) {
    return Vec3(rest.world[static_cast<std::size_t>(node(j))].translation());
  };
  const auto is_ancestor = [&](int a, int n) {
    for (int p = nodes[static_cast<std::size_t>(n)].parent; p >= 0;
         p = nodes[static_cast<std::size_t>(p)].parent)
      if (p == a) return true;
    return false;
  };
  Carried c{std::vector<int>(nodes.size(), -1), std::vector<Vec3>(nodes.size(), Vec3::Zero())};
  for (int j = 0; j < kJointCount; ++j) {
    if (node(j) < 0 || j == kHips) continue;
    const int a = nearest_mapped_ancestor(j, map.node_of);
    if (a < 0 || is_ancestor(node(a), node(j))) continue;
    c.carrier[static_cast<std::size_t>(node(j))] = node(a);
    c.offset[static_cast<std::size_t>(node(j))] =
        rest.world[static_cast<std::size_t>(node(a))].inverse() * pos(j);
  }
  return c;
}

// The order the frame loop visits nodes in: parents first, and a carried bone after its
// carrier, so each node's parent and carrier are placed before it is.
// (Levels start at the depths and are swept parents first, so each pass settles one carried
// bone under another; rigs have a few.)
std::vector<int> bake_order(const RestPose& rest, const std::vector<int>& carrier,
                            std::string_view source) {
  const std::vector<NodeRest>& nodes = rest.nodes;
  std::vector<int> order = rest.order;
  std::vector<int> level(nodes.size());
  for (std::size_t n = 0; n < nodes.size(); ++n) level[n] = nodes[n].depth;
  for (int pass = 0;; ++pass) {
    bool changed = false;
    for (const int i : order) {
      const auto n = static_cast<std::size_t>(i);
      int l = nodes[n].parent < 0 ? 0 : level[static_cast<std::size_t>(nodes[n].parent)] + 1;
      if (carrier[n] >= 0) l = std::max(l, level[static_cast<std::size_t>(carrier[n])] + 1);
      if (l != level[n]) level[n] = l, changed = true;
    }
    if (!changed) break;
    if (pass > 64) fail(source, "its bones and its humanoid map loop into each other");
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return level[static_cast<std::size_t>(a)] < level[static_cast<std::size_t>(b)];
  });
  return order;
}

// One animated bone's keys, frame by frame.
struct Channel {
  int node;
  bool moves;  // the hips and carried bones
  std::vector<float> rotation, translation;
  Quat previous = Quat::Identity();
};

// The dance itself. Per frame: canonical world rotations, then every node's new world
// transform parents first, the mapped ones' local rotations (and translations) read off
// against their parents.
std::vector<Channel> bake_frames(const Motion& motion, const RestPose& rest,
                                 std::span<const int> order, const BoneTargets& bones,
                                 const std::array<int, kJointCount>& turns_as,
                                 const Carried& carried, const Placement& place) {
  const std::vector<NodeRest>& nodes = rest.nodes;
  const std::vector<Affine>& world = rest.world;
  const std::vector<int>& joint_of_node = bones.joint_of_node;
  const std::vector<int>& carrier = carried.carrier;
  // Each node's world scale (and shear) at rest, which a new rotation keeps.
  std::vector<Mat3> stretch(nodes.size());
  for (std::size_t n = 0; n < nodes.size(); ++n)
    stretch[n] = rotation_of(world[n]).toRotationMatrix().transpose() * world[n].linear();

  const int frames = motion.num_frames;
  std::vector<Channel> channels_out;
  std::vector<int> channel_of(nodes.size(), -1);
  for (const int n : order) {
    if (joint_of_node[static_cast<std::size_t>(n)] < 0) continue;
    channel_of[static_cast<std::size_t>(n)] = static_cast<int>(channels_out.size());
    const bool moves = joint_of_node[static_cast<std::size_t>(n)] == kHips ||
                       carrier[static_cast<std::size_t>(n)] >= 0;
    channels_out.push_back({n, moves, std::vector<float>(static_cast<std::size_t>(frames) * 4),
                            std::vector<float>(moves ? static_cast<std::size_t>(frames) * 3 : 0)});
  }
  std::vector<Affine> world_now(nodes.size(), Affine::Identity());
  std::array<Quat, kJointCount> g{};
  const std::vector<int>& parents = skeleton().parents;
  for (int f = 0; f < frames; ++f) {
    const std::span<const Quat> local = motion.frame(f);
    for (int j = 0; j < kJointCount; ++j) {
      const int p = parents[static_cast<std::size_t>(j)];
      g[static_cast<std::size_t>(j)] =
          p < 0 ? local[0] : g[static_cast<std::size_t>(p)] * local[static_cast<std::size_t>(j)];
    }
    // The forearm's share of the hand's roll, after the hands' own rotations were composed.
    g[kLeftLowerArm] = g[kLeftLowerArm] * forearm_roll(local[kLeftHand]);
    g[kRightLowerArm] = g[kRightLowerArm] * forearm_roll(local[kRightHand]);
    const Vec3& root = motion.root_translation[static_cast<std::size_t>(f)];
    const Vec3 hips_at(root.x() * place.scale, place.ground + root.y() * place.scale,
                       root.z() * place.scale);
    for (const int n : order) {
      const NodeRest& r = nodes[static_cast<std::size_t>(n)];
      const Affine parent_now =
          r.parent < 0 ? Affine::Identity() : world_now[static_cast<std::size_t>(r.parent)];
      const int j = joint_of_node[static_cast<std::size_t>(n)];
      if (j < 0) {
        world_now[static_cast<std::size_t>(n)] = parent_now * r.local;
        continue;
      }
      Channel& c = channels_out[static_cast<std::size_t>(channel_of[static_cast<std::size_t>(n)])];
      const Quat w = g[static_cast<std::size_t>(turns_as[static_cast<std::size_t>(j)])] *
                     bones.target[static_cast<std::size_t>(j)];
      const Vec3 at =
          j == kHips ? hips_at
          : c.moves
              ? Vec3(world_now[static_cast<std::size_t>(carrier[static_cast<std::size_t>(n)])] *
                     carried.offset[static_cast<std::size_t>(n)])
              : Vec3(parent_now * r.translation);
      Affine now = Affine::Identity();
      now.linear() = w.toRotationMatrix() * stretch[static_cast<std::size_t>(n)];
      now.translation() = at;
      world_now[static_cast<std::size_t>(n)] = now;
      const Quat l =
          same_hemisphere((rotation_of(parent_now).conjugate() * w).normalized(), c.previous);
      c.previous = l;
      float* q = c.rotation.data() + static_cast<std::size_t>(f) * 4;
      q[0] = l.x(), q[1] = l.y(), q[2] = l.z(), q[3] = l.w();
      if (c.moves) {
        const Vec3 t = parent_now.inverse() * at;
        std::copy(t.data(), t.data() + 3, c.translation.data() + static_cast<std::size_t>(f) * 3);
      }
    }
  }
  return channels_out;
}

// A zero scale above a bone (its parent's matrix cannot be inverted) shows up here, as an
// error naming the node rather than a file no viewer plays.
void check_finite(const std::vector<Channel>& channels, const json& nodes_json,
                  std::string_view source) {
  for (const Channel& c : channels) {
    const auto finite = [](const std::vector<float>& v) {
      return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
    };
    if (!finite(c.rotation) || !finite(c.translation)) {
      const json& n = nodes_json[static_cast<std::size_t>(c.node)];
      fail(source, "the dance on node " + std::to_string(c.node) + " (" +
                       n.value("name", std::string()) + ") is not finite: a zero scale above it?");
    }
  }
}

// The BIN chunk starts as the avatar's buffer 0, so its meshes and images stay byte for byte
// and the animation is appended after them.
BinWriter start_bin(json& doc, const glb::Layout& layout, std::string_view source) {
  json& buffers = array_at(doc, "buffers");
  if (buffers.empty() || buffers[0].contains("uri"))
    fail(source, "its first buffer is not the GLB's BIN chunk, so the dance has nowhere to go");
  const std::size_t declared = buffers[0].value("byteLength", std::size_t{0});
  if (declared > layout.bin.size()) fail(source, "its first buffer is longer than its BIN chunk");
  BinWriter bin(std::vector<unsigned char>(
      layout.bin.begin(), layout.bin.begin() + static_cast<std::ptrdiff_t>(declared)));
  array_at(doc, "bufferViews");
  array_at(doc, "accessors");
  return bin;
}

// The animation being written: its samplers and channels, all keyed on one time accessor.
struct AnimationWriter {
  int input = -1;
  json samplers = json::array(), channels = json::array();
  void add(int node_index, const char* path, int output) {
    samplers.push_back({{"input", input}, {"output", output}, {"interpolation", "LINEAR"}});
    channels.push_back(
        {{"sampler", samplers.size() - 1}, {"target", {{"node", node_index}, {"path", path}}}});
  }
};

// One time per frame, shared by every sampler; glTF asks for its min and max.
AnimationWriter start_animation(const Motion& motion, BinWriter& bin, json& doc) {
  const int frames = motion.num_frames;
  std::vector<float> times(static_cast<std::size_t>(frames));
  for (int f = 0; f < frames; ++f)
    times[static_cast<std::size_t>(f)] = static_cast<float>(f) / motion.fps;
  AnimationWriter a;
  a.input = bin.accessor<float>(times, kFloat, frames, "SCALAR", doc);
  doc["accessors"][static_cast<std::size_t>(a.input)]["min"] = json::array({times.front()});
  doc["accessors"][static_cast<std::size_t>(a.input)]["max"] = json::array({times.back()});
  return a;
}

// The bones' keys into the file. An animated node may not carry a matrix (glTF 2.0, 5.25),
// so its rest is rewritten as TRS.
void write_bone_channels(const std::vector<Channel>& channels, const std::vector<NodeRest>& nodes,
                         json& nodes_json, int frames, BinWriter& bin, json& doc,
                         AnimationWriter& animation, std::string_view source) {
  for (const Channel& c : channels) {
    animation.add(c.node, "rotation", bin.accessor<float>(c.rotation, kFloat, frames, "VEC4", doc));
    if (c.moves)
      animation.add(c.node, "translation",
                    bin.accessor<float>(c.translation, kFloat, frames, "VEC3", doc));
    json& n = nodes_json[static_cast<std::size_t>(c.node)];
    if (n.contains("matrix")) {
      const NodeRest& r = nodes[static_cast<std::size_t>(c.node)];
      const Mat3 stretch_of = r.rotation.toRotationMatrix().transpose() * r.local.linear();
      const Mat3 off = stretch_of - Mat3(stretch_of.diagonal().asDiagonal());
      if (r.local.linear().determinant() <= 0 ||
          off.cwiseAbs().maxCoeff() > 1e-4f * stretch_of.diagonal().cwiseAbs().maxCoeff())
        fail(source, "node " + std::to_string(c.node) +
                         " has a mirrored or sheared matrix, which an animated node cannot keep");
      n.erase("matrix");
      n["translation"] = json::array({r.translation.x(), r.translation.y(), r.translation.z()});
      n["rotation"] = json::array({r.rotation.x(), r.rotation.y(), r.rotation.z(), r.rotation.w()});
      n["scale"] = json::array({r.scale.x(), r.scale.y(), r.scale.z()});
    }
  }
}

// The face: each mesh with driven morph targets gets a weights channel on every node that
// shows it; undriven targets keep the mesh's own default weight. Returns the targets driven.
int write_face_channels(const FaceTrack& face, bool vrm, int frames, json& nodes_json,
                        BinWriter& bin, json& doc, AnimationWriter& animation) {
  const std::vector<MorphBind> binds = face_binds(doc, face, vrm);
  std::vector<int> meshes;
  for (const MorphBind& b : binds)
    if (std::find(meshes.begin(), meshes.end(), b.mesh) == meshes.end()) meshes.push_back(b.mesh);
  const std::size_t names = face.names.size();
  for (const int mesh : meshes) {
    const json& m = doc["meshes"][static_cast<std::size_t>(mesh)];
    const auto targets = static_cast<std::size_t>(morph_count(doc["meshes"], mesh));
    std::vector<char> driven(targets, 0);
    for (const MorphBind& b : binds)
      if (b.mesh == mesh) driven[static_cast<std::size_t>(b.index)] = 1;
    // Targets no expression drives keep their default: the node's own weights where it has
    // them (they override the mesh's), else the mesh's. One output per default.
    const auto defaults_of = [&](const json& holder) {
      std::vector<float> d(targets, 0.0f);
      if (holder.contains("weights") && holder["weights"].is_array())
        for (std::size_t t = 0; t < targets && t < holder["weights"].size(); ++t)
          d[t] = number(holder["weights"][t], 0.0f);
      return d;
    };
    const std::vector<float> mesh_defaults = defaults_of(m);
    std::vector<std::pair<std::vector<float>, int>> outputs;  // defaults, accessor
    for (std::size_t n = 0; n < nodes_json.size(); ++n) {
      if (!nodes_json[n].is_object() || int_or(nodes_json[n], "mesh", -1) != mesh) continue;
      const std::vector<float> defaults =
          nodes_json[n].contains("weights") ? defaults_of(nodes_json[n]) : mesh_defaults;
      int output = -1;
      for (const auto& [d, a] : outputs)
        if (d == defaults) output = a;
      if (output < 0) {
        std::vector<float> w(static_cast<std::size_t>(frames) * targets);
        for (int f = 0; f < frames; ++f) {
          float* row = w.data() + static_cast<std::size_t>(f) * targets;
          for (std::size_t t = 0; t < targets; ++t) row[t] = driven[t] ? 0.0f : defaults[t];
          for (const MorphBind& b : binds)
            if (b.mesh == mesh)
              row[b.index] += b.scale * face.weights[static_cast<std::size_t>(f) * names +
                                                     static_cast<std::size_t>(b.channel)];
          for (std::size_t t = 0; t < targets; ++t)
            if (driven[t]) row[t] = std::clamp(row[t], 0.0f, 1.0f);
        }
        output = bin.accessor<float>(w, kFloat, static_cast<int>(w.size()), "SCALAR", doc);
        outputs.emplace_back(defaults, output);
      }
      animation.add(static_cast<int>(n), "weights", output);
    }
  }
  return static_cast<int>(binds.size());
}

// The dance goes in as the first animation, so players that start the first one play it;
// the file is the edited JSON and the grown BIN chunk.
std::vector<std::byte> write_file(json& doc, const BinWriter& bin, AnimationWriter animation,
                                  const std::string& name, std::string_view source) {
  json& animations = array_at(doc, "animations");
  animations.insert(animations.begin(), json{{"name", name},
                                             {"samplers", std::move(animation.samplers)},
                                             {"channels", std::move(animation.channels)}});
  doc["buffers"][0]["byteLength"] = bin.bytes().size();
  const std::vector<unsigned char> file = glb::write(doc.dump(), bin.bytes(), source);
  std::vector<std::byte> bytes(file.size());
  std::memcpy(bytes.data(), file.data(), file.size());
  return bytes;
}

// The passes in order; JSON that is not shaped as glTF says so, naming the file.
GlbExport bake(const Motion& motion, glb::Bytes avatar, std::string_view source,
               const GlbExportOptions& options) {
  check_dance(motion, options.face, source);
  const glb::Layout layout = glb::check(avatar, source);
  const GltfRig rig = read_rig(avatar, source);
  json doc = read_json(layout, source);

  GlbExport out;
  try {
    json& nodes_json = array_at(doc, "nodes");
    const RestPose rest = read_rest_pose(nodes_json, source);
    const Mapping map = map_bones(rig, nodes_json, rest.world, source);
    out.missing = map.missing;
    out.vrm_humanoid = map.vrm;
    const std::array<Vec3, kJointCount> canon = canonical_rest();
    const auto align = align_bones(map, rest.world, canon);
    const std::array<int, kJointCount> turns_as = stand_in_joints(map, rest.world);
    const BoneTargets bones = bone_targets(map, rest.world, align);
    const Placement place = place_hips(map, rest.world, canon);
    out.scale = place.scale;
    const Carried carried = detached_bones(map, rest);
    const std::vector<int> order = bake_order(rest, carried.carrier, source);
    const std::vector<Channel> channels =
        bake_frames(motion, rest, order, bones, turns_as, carried, place);
    check_finite(channels, nodes_json, source);

    BinWriter bin = start_bin(doc, layout, source);
    AnimationWriter animation = start_animation(motion, bin, doc);
    write_bone_channels(channels, rest.nodes, nodes_json, motion.num_frames, bin, doc, animation,
                        source);
    out.animated_bones = static_cast<int>(channels.size());
    if (!options.face.names.empty())
      out.face_targets = write_face_channels(options.face, map.vrm, motion.num_frames, nodes_json,
                                             bin, doc, animation);
    out.bytes = write_file(doc, bin, std::move(animation), options.animation_name, source);
  } catch (const json::exception& e) {
    fail(source, std::string("its glTF JSON is not as expected: ") + e.what());
  } catch (const std::runtime_error& e) {
    if (dynamic_cast<const Error*>(&e)) throw;
    fail(source, std::string("its glTF JSON is not as expected: ") + e.what());
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// The mannequin: one box per bone, each skinned wholly to its joint.

struct BoxSpec {
  int joint;
  // Across the bone: `width` along bone x Z (left-right for the spine and legs, up-down for
  // the arms), `depth` along bone x width (front-back, or up-down for the feet and toes).
  float width, depth;
};
constexpr BoxSpec kBoxes[] = {
    {kHips, 0.26f, 0.16f},
    {kSpine, 0.24f, 0.15f},
    {kChest, 0.28f, 0.17f},
    {kUpperChest, 0.30f, 0.17f},
    {kNeck, 0.08f, 0.08f},
    {kHead, 0.16f, 0.19f},
    {kLeftShoulder, 0.07f, 0.07f},
    {kLeftUpperArm, 0.08f, 0.08f},
    {kLeftLowerArm, 0.065f, 0.065f},
    {kLeftHand, 0.03f, 0.08f},
    {kRightShoulder, 0.07f, 0.07f},
    {kRightUpperArm, 0.08f, 0.08f},
    {kRightLowerArm, 0.065f, 0.065f},
    {kRightHand, 0.03f, 0.08f},
    {kLeftUpperLeg, 0.13f, 0.13f},
    {kLeftLowerLeg, 0.095f, 0.095f},
    {kLeftFoot, 0.09f, 0.07f},
    {kLeftToes, 0.09f, 0.04f},
    {kRightUpperLeg, 0.13f, 0.13f},
    {kRightLowerLeg, 0.095f, 0.095f},
    {kRightFoot, 0.09f, 0.07f},
    {kRightToes, 0.09f, 0.04f},
};

}  // namespace

std::vector<std::byte> mannequin_glb() {
  const Skeleton& sk = skeleton();
  std::vector<Transform> rest(kJointCount);
  rest_pose(sk, rest);
  std::vector<Vec3> sites(sk.sites.size());
  site_positions(sk, rest, sites);
  const auto target_pos = [&](int t) {
    return t < kJointCount ? rest[static_cast<std::size_t>(t)].translation
                           : sites[static_cast<std::size_t>(t - kSiteBase)];
  };

  std::vector<float> positions, normals, weights;
  std::vector<std::uint16_t> joints, indices;
  for (const BoxSpec& b : kBoxes) {
    Vec3 from = rest[static_cast<std::size_t>(b.joint)].translation;
    Vec3 to = target_pos(primary_child_target(b.joint));
    if (b.joint == kHips) from.y() -= 0.10f;              // down to the hip joints
    if (b.joint == kLeftFoot || b.joint == kRightFoot) {  // heel to ball, sole on the floor
      from = Vec3(from.x(), 0.035f, from.z() - 0.05f);
      to.y() = 0.035f;
    }
    if (b.joint == kLeftToes || b.joint == kRightToes)
      from.y() = to.y() = 0.02f;  // flat on the floor
    const Vec3 along = (to - from).normalized();
    const Vec3 side =
        std::abs(along.z()) > 0.9f ? Vec3::UnitX() : along.cross(Vec3::UnitZ()).normalized();
    const Vec3 front = along.cross(side).normalized();
    const Vec3 u = side * (b.width / 2), v = front * (b.depth / 2);
    // Six faces, four corners each, so every face has its own flat normal.
    const Vec3 corner[8] = {from - u - v, from + u - v, from + u + v, from - u + v,
                            to - u - v,   to + u - v,   to + u + v,   to - u + v};
    constexpr int kFaces[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                  {2, 3, 7, 6}, {1, 2, 6, 5}, {3, 0, 4, 7}};
    for (const auto& face : kFaces) {
      const Vec3 n =
          (corner[face[1]] - corner[face[0]]).cross(corner[face[2]] - corner[face[0]]).normalized();
      const auto base = static_cast<std::uint16_t>(positions.size() / 3);
      for (const int c : face) {
        positions.insert(positions.end(), {corner[c].x(), corner[c].y(), corner[c].z()});
        normals.insert(normals.end(), {n.x(), n.y(), n.z()});
        joints.insert(joints.end(), {static_cast<std::uint16_t>(b.joint), 0, 0, 0});
        weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
      }
      indices.insert(
          indices.end(),
          {base, static_cast<std::uint16_t>(base + 1), static_cast<std::uint16_t>(base + 2), base,
           static_cast<std::uint16_t>(base + 2), static_cast<std::uint16_t>(base + 3)});
    }
  }
  const int vertices = static_cast<int>(positions.size() / 3);

  json doc = {{"asset", {{"version", "2.0"}, {"generator", "dancecraft mannequin"}}},
              {"scene", 0},
              {"buffers", json::array({json::object()})},
              {"bufferViews", json::array()},
              {"accessors", json::array()}};
  json nodes = json::array();
  for (int j = 0; j < kJointCount; ++j) {
    const Vec3& o = sk.offsets[static_cast<std::size_t>(j)];
    json n = {{"name", sk.names[static_cast<std::size_t>(j)]},
              {"translation", {o.x(), o.y(), o.z()}}};
    json children = json::array();
    for (int c = 0; c < kJointCount; ++c)
      if (sk.parents[static_cast<std::size_t>(c)] == j) children.push_back(c);
    if (!children.empty()) n["children"] = children;
    nodes.push_back(std::move(n));
  }
  nodes.push_back({{"name", "mannequin"}, {"mesh", 0}, {"skin", 0}});
  doc["nodes"] = std::move(nodes);
  doc["scenes"] = json::array({{{"name", "dancecraft"}, {"nodes", {0, kJointCount}}}});

  BinWriter bin({});
  std::vector<float> inverse_bind;
  for (int j = 0; j < kJointCount; ++j) {
    Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
    m.block<3, 1>(0, 3) = -rest[static_cast<std::size_t>(j)].translation;
    inverse_bind.insert(inverse_bind.end(), m.data(), m.data() + 16);
  }
  const int ibm = bin.accessor<float>(inverse_bind, kFloat, kJointCount, "MAT4", doc);
  const int pos = bin.accessor<float>(positions, kFloat, vertices, "VEC3", doc, kArrayBuffer);
  Vec3 lo = Vec3::Constant(1e9f), hi = Vec3::Constant(-1e9f);
  for (int i = 0; i < vertices; ++i) {
    const Vec3 p(positions[static_cast<std::size_t>(3 * i)],
                 positions[static_cast<std::size_t>(3 * i + 1)],
                 positions[static_cast<std::size_t>(3 * i + 2)]);
    lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  }
  doc["accessors"][static_cast<std::size_t>(pos)]["min"] = json::array({lo.x(), lo.y(), lo.z()});
  doc["accessors"][static_cast<std::size_t>(pos)]["max"] = json::array({hi.x(), hi.y(), hi.z()});
  const int nrm = bin.accessor<float>(normals, kFloat, vertices, "VEC3", doc, kArrayBuffer);
  const int jnt =
      bin.accessor<std::uint16_t>(joints, kUnsignedShort, vertices, "VEC4", doc, kArrayBuffer);
  const int wgt = bin.accessor<float>(weights, kFloat, vertices, "VEC4", doc, kArrayBuffer);
  const int idx =
      bin.accessor<std::uint16_t>(indices, kUnsignedShort, static_cast<int>(indices.size()),
                                  "SCALAR", doc, kElementArrayBuffer);
  json skin_joints = json::array();
  for (int j = 0; j < kJointCount; ++j) skin_joints.push_back(j);
  doc["skins"] = json::array({{{"name", "canonical"},
                               {"joints", skin_joints},
                               {"inverseBindMatrices", ibm},
                               {"skeleton", 0}}});
  doc["materials"] = json::array({{{"name", "mannequin"},
                                   {"pbrMetallicRoughness",
                                    {{"baseColorFactor", {0.55, 0.62, 0.75, 1.0}},
                                     {"metallicFactor", 0.0},
                                     {"roughnessFactor", 0.6}}}}});
  doc["meshes"] = json::array(
      {{{"name", "mannequin"},
        {"primitives",
         json::array(
             {{{"attributes",
                {{"POSITION", pos}, {"NORMAL", nrm}, {"JOINTS_0", jnt}, {"WEIGHTS_0", wgt}}},
               {"indices", idx},
               {"material", 0}}})}}});
  doc["buffers"][0]["byteLength"] = bin.bytes().size();
  const std::vector<unsigned char> file = glb::write(doc.dump(), bin.bytes(), "mannequin");
  std::vector<std::byte> out(file.size());
  std::memcpy(out.data(), file.data(), file.size());
  return out;
}

GlbExport export_glb(const Motion& motion, std::span<const std::byte> avatar,
                     std::string_view source, const GlbExportOptions& options) {
  return bake(motion, {reinterpret_cast<const unsigned char*>(avatar.data()), avatar.size()},
              source, options);
}

GlbExport export_glb(const Motion& motion, const GlbExportOptions& options) {
  const std::vector<std::byte> mannequin = mannequin_glb();
  return export_glb(motion, mannequin, "mannequin", options);
}

GlbExport write_dance_glb(const std::filesystem::path& out, const Motion& motion,
                          const std::filesystem::path& avatar, const GlbExportOptions& options) {
  GlbExport e;
  if (avatar.empty()) {
    e = export_glb(motion, options);
  } else {
    const std::string bytes = core::read_file(avatar, std::size_t{256} << 20);
    e = export_glb(motion, std::as_bytes(std::span(bytes.data(), bytes.size())), avatar.string(),
                   options);
  }
  core::write_file_atomic(out, e.bytes);
  return e;
}

}  // namespace dancecraft::motion
