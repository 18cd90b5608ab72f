#pragma once
// Math types on Eigen. Motion data is float; fitting code may promote to double locally.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>

namespace dancecraft {

using Vec3 = Eigen::Vector3f;
using Quat = Eigen::Quaternionf;
using Mat3 = Eigen::Matrix3f;

inline constexpr float kPi = 3.14159265358979323846f;
inline constexpr float deg_to_rad(float d) { return d * kPi / 180.0f; }
inline constexpr float rad_to_deg(float r) { return r * 180.0f / kPi; }

// A rigid transform: rotation then translation (x' = r * x + t).
struct Transform {
  Quat rotation = Quat::Identity();
  Vec3 translation = Vec3::Zero();

  Transform operator*(const Transform& child) const {
    return {rotation * child.rotation, rotation * child.translation + translation};
  }
  Vec3 operator*(const Vec3& p) const { return rotation * p + translation; }
};

// Euler orders as a BVH file spells them: axes applied left to right, R = R_a * R_b * R_c.
using EulerOrder = std::array<int, 3>;  // 0 = X, 1 = Y, 2 = Z

Quat quat_from_euler_deg(const EulerOrder& order, const std::array<float, 3>& degrees);
std::array<float, 3> euler_deg_from_quat(const EulerOrder& order, const Quat& q);

// Rotation taking unit vector `from` to unit vector `to` by the shortest arc.
Quat shortest_arc(const Vec3& from, const Vec3& to);

// Rotation whose columns map the frame (primary, secondary) at rest onto the observed
// (primary, secondary): primary aligned exactly, secondary as close as it can be.
Quat align_two_axes(const Vec3& rest_primary, const Vec3& rest_secondary, const Vec3& primary,
                    const Vec3& secondary);

// Angle between two vectors in degrees, 0 when either is zero.
float angle_deg(const Vec3& a, const Vec3& b);

// Keeps successive quaternions in one hemisphere so interpolation takes the short way.
inline Quat same_hemisphere(const Quat& reference, const Quat& q) {
  return reference.dot(q) < 0.0f ? Quat(-q.w(), -q.x(), -q.y(), -q.z()) : q;
}

}  // namespace dancecraft
