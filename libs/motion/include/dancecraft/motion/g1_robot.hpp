#pragma once
// The Unitree G1 robot (29 hinge joints, MJCF) and its joint-angle clips (G1 Moves CSV), read
// into canonical position targets. The robot's links are a rigid tree; forward kinematics of
// it gives points on the robot (hip, knee, ankle centres ...) that stand in for the human
// joints. The MJCF world is MuJoCo's: metres, Z up, the robot facing +X with its left on +Y.
#include <array>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/core/math.hpp"
#include "dancecraft/motion/pose_targets.hpp"

namespace dancecraft::motion {

// A hinge: turns its body by the angle about `axis` through `anchor` (both in the body frame).
struct G1Hinge {
  std::string name;
  int body = -1;
  Vec3 axis = Vec3::UnitZ();
  Vec3 anchor = Vec3::Zero();
};

// A sphere geom (the robot's sole contact points), in its body's frame.
struct G1Sphere {
  int body = -1;
  Vec3 center = Vec3::Zero();
  float radius = 0.0f;
};

struct G1Body {
  std::string name;
  int parent = -1;               // -1 for the free-floating root
  Vec3 pos = Vec3::Zero();       // in the parent's frame
  Quat quat = Quat::Identity();  // in the parent's frame
  std::vector<int> hinges;       // applied in this order after pos and quat
};

// A point fixed on one body; body == -1 means "not on the robot".
struct G1Point {
  int body = -1;
  Vec3 offset = Vec3::Zero();
};

struct G1Model {
  std::string source;
  std::vector<G1Body> bodies;   // parents first; bodies[0] is the root (free joint)
  std::vector<G1Hinge> hinges;  // in MJCF (qpos) order, the order of a clip's angle columns
  std::vector<G1Sphere> spheres;
  // Where each canonical target sits on the robot (body -1: left to complete_targets()).
  std::array<G1Point, canonical::kTargetCount> targets{};
  std::vector<int> sole_spheres;  // the feet's contact spheres, which define the floor

  int find_body(std::string_view name) const;   // -1 if absent
  int find_hinge(std::string_view name) const;  // -1 if absent
};

// Parses an MJCF robot: one free-floating root body, hinge joints below it. Throws Error
// naming `source` (and the XML line) on malformed XML, unsupported MJCF features, or a tree
// that lacks the G1 links the canonical map needs.
G1Model parse_g1_model(std::string_view xml, std::string_view source);
G1Model load_g1_model(const std::filesystem::path& path);

// A robot trajectory in the MuJoCo world (Z up): the root body's pose and the hinge angles.
struct G1Clip {
  float fps = 60.0f;
  int num_frames = 0;
  int num_angles = 0;
  std::vector<Vec3> root_position;
  std::vector<Quat> root_rotation;
  std::vector<float> angles;  // frames x angles, radians

  std::span<const float> frame_angles(int f) const {
    return {angles.data() + static_cast<std::size_t>(f) * num_angles,
            static_cast<std::size_t>(num_angles)};
  }
};

// Upper bound on a clip's rows (2.3 hours at 60 fps); more is taken as a broken file.
inline constexpr int kMaxG1Frames = 500000;

// G1 Moves CSV: no header, one frame per line, root position x,y,z, root quaternion x,y,z,w,
// then `num_angles` hinge angles. Throws Error naming `source` and the line on a wrong column
// count, a value that is not a finite number, a quaternion far from unit length, no rows, or
// more than kMaxG1Frames rows.
G1Clip parse_g1_csv(std::string_view text, int num_angles, std::string_view source,
                    float fps = 60.0f);
G1Clip load_g1_csv(const std::filesystem::path& path, int num_angles, float fps = 60.0f);

// World transform of every body (MuJoCo world) for one pose. world.size() must equal
// model.bodies.size() and angles.size() model.hinges.size().
void g1_forward_kinematics(const G1Model& model, const Vec3& root_position,
                           const Quat& root_rotation, std::span<const float> angles,
                           std::span<Transform> world);
// Body origins (MuJoCo world) for one pose, for tests and plots.
std::vector<Vec3> g1_link_positions(const G1Model& model, const Vec3& root_position,
                                    const Quat& root_rotation, std::span<const float> angles);

// MuJoCo world (Z up, robot facing +X, left +Y) to canonical (Y up, facing +Z, left +X): a
// cyclic permutation of the axes, so a proper rotation that keeps the robot's left on the
// canonical left.
inline Vec3 g1_to_canonical(const Vec3& p) { return {p.y(), p.z(), p.x()}; }

// Canonical targets of a clip: the model's target points per frame, Y up, shifted vertically
// so that the lowest sole point over the clip is at y = 0, then complete_targets().
PoseTargets g1_targets(const G1Model& model, const G1Clip& clip);
// Reads a G1 Moves CSV (plain or .gz) and returns its targets at 60 fps.
PoseTargets import_g1_clip(const G1Model& model, const std::filesystem::path& csv);

}  // namespace dancecraft::motion
