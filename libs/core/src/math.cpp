#include "dancecraft/core/math.hpp"

namespace dancecraft {

Quat quat_from_euler_deg(const EulerOrder& order, const std::array<float, 3>& degrees) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < 3; ++i) {
    const double rad = static_cast<double>(degrees[i]) * 3.14159265358979323846 / 180.0;
    q = q * Eigen::Quaterniond(Eigen::AngleAxisd(rad, Eigen::Vector3d::Unit(order[i])));
  }
  return q.normalized().cast<float>();
}

std::array<float, 3> euler_deg_from_quat(const EulerOrder& order, const Quat& q) {
  const Eigen::Matrix3d m = q.cast<double>().normalized().toRotationMatrix();
  const Eigen::Vector3d a = m.eulerAngles(order[0], order[1], order[2]);
  constexpr double k = 180.0 / 3.14159265358979323846;
  return {static_cast<float>(a[0] * k), static_cast<float>(a[1] * k), static_cast<float>(a[2] * k)};
}

Quat shortest_arc(const Vec3& from, const Vec3& to) {
  return Quat::FromTwoVectors(from, to).normalized();
}

Quat align_two_axes(const Vec3& rest_primary, const Vec3& rest_secondary, const Vec3& primary,
                    const Vec3& secondary) {
  auto basis = [](const Vec3& p, const Vec3& s) {
    const Vec3 x = p.normalized();
    Vec3 y = s - s.dot(x) * x;
    if (y.squaredNorm() < 1e-12f) y = x.unitOrthogonal();
    y.normalize();
    Mat3 b;
    b.col(0) = x;
    b.col(1) = y;
    b.col(2) = x.cross(y);
    return b;
  };
  const Mat3 r = basis(primary, secondary) * basis(rest_primary, rest_secondary).transpose();
  return Quat(r).normalized();
}

float angle_deg(const Vec3& a, const Vec3& b) {
  if (a.squaredNorm() <= 0.0f || b.squaredNorm() <= 0.0f) return 0.0f;
  // atan2 keeps precision for tiny angles, where acos of a dot product loses it.
  return rad_to_deg(std::atan2(a.cross(b).norm(), a.dot(b)));
}

}  // namespace dancecraft
