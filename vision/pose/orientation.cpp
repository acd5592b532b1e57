#include "vision/pose/orientation.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

namespace stevedore {

const char* EulerConventionName(EulerConvention convention) {
  switch (convention) {
    case EulerConvention::kZyxKukaAbc:
      return "zyx_kuka_abc";
    case EulerConvention::kXyzFixed:
      return "xyz_fixed";
    case EulerConvention::kQuaternion:
      return "quaternion";
  }
  return "unknown";
}

Expected<EulerConvention> ParseEulerConvention(std::string_view name) {
  for (EulerConvention c :
       {EulerConvention::kZyxKukaAbc, EulerConvention::kXyzFixed, EulerConvention::kQuaternion})
    if (name == EulerConventionName(c)) return c;
  return InvalidArgument("orientation convention '" + std::string(name) +
                         "' is unknown; valid: zyx_kuka_abc, xyz_fixed, quaternion");
}

Eigen::Matrix3d RotationFromZyx(double a, double b, double c) {
  return (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(c, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d ZyxFromRotation(const Eigen::Matrix3d& R) {
  // R = [cA cB, ., .; sA cB, ., .; -sB, cB sC, cB cC]. B from atan2 rather than asin(-R20):
  // asin loses half the digits near +-90 deg, where the near-lock tests live.
  const double cos_b = std::hypot(R(0, 0), R(1, 0));
  const double b = std::atan2(-R(2, 0), cos_b);
  if (cos_b < kGimbalLockCos) {
    // Lock: with A = 0, R = Ry(B) Rx(C), whose row 1 is (0, cos C, -sin C).
    return {0.0, b, std::atan2(-R(1, 2), R(1, 1))};
  }
  return {std::atan2(R(1, 0), R(0, 0)), b, std::atan2(R(2, 1), R(2, 2))};
}

Eigen::Matrix3d RotationFromXyzFixed(double roll, double pitch, double yaw) {
  return RotationFromZyx(yaw, pitch, roll);
}

Eigen::Vector3d XyzFixedFromRotation(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d abc = ZyxFromRotation(R);
  return {abc(2), abc(1), abc(0)};
}

Eigen::Vector4d CanonicalQuaternionWxyz(const Eigen::Vector4d& q) {
  for (int i = 0; i < 4; ++i) {
    if (q(i) > 0) return q;
    if (q(i) < 0) return -q;
  }
  return q;  // zero: nothing to choose
}

Eigen::Vector4d QuaternionWxyzFromRotation(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);  // Shepperd's method, stable for every rotation
  q.normalize();
  return CanonicalQuaternionWxyz(Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()));
}

Expected<Eigen::Matrix3d> RotationFromQuaternionWxyz(const Eigen::Vector4d& q) {
  if (!q.allFinite()) return InvalidArgument("quaternion has a non-finite component");
  const double norm = q.norm();
  if (!(norm >= 1e-9)) return InvalidArgument("quaternion norm is (near) zero");
  const Eigen::Vector4d u = q / norm;
  return Eigen::Quaterniond(u(0), u(1), u(2), u(3)).toRotationMatrix();
}

std::vector<double> RotationToValues(const Eigen::Matrix3d& R, EulerConvention convention) {
  switch (convention) {
    case EulerConvention::kZyxKukaAbc: {
      const Eigen::Vector3d v = ZyxFromRotation(R);
      return {v(0), v(1), v(2)};
    }
    case EulerConvention::kXyzFixed: {
      const Eigen::Vector3d v = XyzFixedFromRotation(R);
      return {v(0), v(1), v(2)};
    }
    case EulerConvention::kQuaternion: {
      const Eigen::Vector4d q = QuaternionWxyzFromRotation(R);
      return {q(0), q(1), q(2), q(3)};
    }
  }
  return {};
}

Expected<Eigen::Matrix3d> RotationFromValues(const std::vector<double>& values,
                                             EulerConvention convention) {
  const size_t expected = convention == EulerConvention::kQuaternion ? 4 : 3;
  const std::string name = EulerConventionName(convention);
  if (values.size() != expected)
    return InvalidArgument(name + " needs " + std::to_string(expected) + " values, got " +
                           std::to_string(values.size()));
  for (size_t i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]))
      return InvalidArgument(name + " value " + std::to_string(i) + " is not finite");
  switch (convention) {
    case EulerConvention::kZyxKukaAbc:
      return RotationFromZyx(values[0], values[1], values[2]);
    case EulerConvention::kXyzFixed:
      return RotationFromXyzFixed(values[0], values[1], values[2]);
    case EulerConvention::kQuaternion:
      return RotationFromQuaternionWxyz({values[0], values[1], values[2], values[3]});
  }
  return Internal("unhandled orientation convention");
}

}  // namespace stevedore
