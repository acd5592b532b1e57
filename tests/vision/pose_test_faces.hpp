#pragma once
// Synthetic carton faces for the pose tests: a W x H rectangle in the face frame of
// docs/frames.md (sensor looking along +x, face normal -x towards it), rotated in its plane,
// sampled uniformly, with Gaussian range noise and optional defects.

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "vision/geometry.hpp"

namespace stevedore::test {

struct SyntheticFace {
  Eigen::Vector3d center{2.0, 0.1, 0.5};
  Eigen::Vector3d normal, x_axis, y_axis;  ///< truth face frame
  double width = 0.40, height = 0.30;
  std::vector<Eigen::Vector3d> points;
  Plane plane() const { return {normal, -normal.dot(center)}; }
};

struct FaceSpec {
  double width = 0.40, height = 0.30;   ///< [m]
  double in_plane_deg = 0;              ///< rotation of the face about its normal
  double yaw_deg = 12, pitch_deg = -8;  ///< tilt of the face normal away from -x
  int num_points = 15000;
  double noise_m = 0.001;    ///< along the normal, 1 sigma
  double outlier_share = 0;  ///< gross outliers (veil/stray), behind the face
  double edge_band_m = 0;    ///< rounded-edge band at the left and bottom borders
  bool l_shape = false;      ///< drop the upper-right quadrant
  unsigned seed = 1;
};

inline SyntheticFace MakeFace(const FaceSpec& s) {
  constexpr double kDeg = M_PI / 180.0;
  SyntheticFace f;
  f.width = s.width;
  f.height = s.height;
  const Eigen::Matrix3d tilt = (Eigen::AngleAxisd(s.yaw_deg * kDeg, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(s.pitch_deg * kDeg, Eigen::Vector3d::UnitY()))
                                   .toRotationMatrix();
  f.normal = tilt * -Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x0 = tilt * -Eigen::Vector3d::UnitY(), y0 = tilt * Eigen::Vector3d::UnitZ();
  const double a = s.in_plane_deg * kDeg;
  f.x_axis = std::cos(a) * x0 + std::sin(a) * y0;
  f.y_axis = f.normal.cross(f.x_axis);
  std::mt19937 rng(s.seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5), unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, s.noise_m);
  const int num_outliers = static_cast<int>(s.outlier_share * s.num_points);
  const int num_face = s.num_points - num_outliers;
  while (static_cast<int>(f.points.size()) < num_face) {
    const double x = u(rng) * s.width, y = u(rng) * s.height;
    if (s.l_shape && x > 0 && y > 0) continue;
    double depth = noise(rng);  // along -normal (away from the sensor) is positive
    // Rounded edge: a quarter circle of radius edge_band_m at the left and bottom borders.
    const double r = s.edge_band_m;
    if (r > 0) {
      const double tx = r - (x + 0.5 * s.width), ty = r - (y + 0.5 * s.height);
      if (tx > 0) depth += r - std::sqrt(r * r - tx * tx);
      if (ty > 0) depth += r - std::sqrt(r * r - ty * ty);
    }
    f.points.push_back(f.center + x * f.x_axis + y * f.y_axis - depth * f.normal);
  }
  // Gross outliers: veil points between the face and what is behind it, 1-30 cm behind,
  // clustered towards the right half (as a veil trails one depth edge).
  for (int i = 0; i < num_outliers; ++i) {
    const double x = (0.5 * unit(rng)) * s.width, y = u(rng) * s.height;
    const double depth = 0.01 + 0.29 * unit(rng);
    f.points.push_back(f.center + x * f.x_axis + y * f.y_axis - depth * f.normal);
  }
  return f;
}

/// Angle between two planes' normals [deg], sign-agnostic.
inline double NormalErrorDeg(const Plane& a, const Plane& b) {
  return std::acos(std::min(1.0, std::abs(a.normal.dot(b.normal)))) * 180.0 / M_PI;
}

}  // namespace stevedore::test
