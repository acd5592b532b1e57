#pragma once
// A small synthetic scene with known planes for the segmenter tests: a range camera at the
// origin (x forward, y left, z up) looking at a back wall, a floor and two boxes (front and top
// faces), each rectangle with its own colour. Organised (rows x cols rays), seeded Gaussian
// range noise, per-point plane labels (0 = no hit).

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "vision/scan.hpp"

namespace stevedore::testing {

struct SyntheticRect {
  Eigen::Vector3d centre, normal, u;  ///< normal towards the camera; u in-plane unit
  double half_u = 0, half_v = 0;
  Rgb colour;
};

struct SyntheticScene {
  Scan scan;
  std::vector<uint32_t> truth;  ///< per point: plane id (1-based index into rects), 0 = none
  std::vector<SyntheticRect> rects;
};

inline std::vector<SyntheticRect> DefaultRects() {
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(),
                        z = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d yawed = Eigen::AngleAxisd(0.35, z) * (-x);  // a box turned 20 deg
  // The camera looks down on the scene; the floor ends at the box fronts so that it is one
  // connected surface in the scan (behind the boxes rays fall through to nothing).
  return {
      {{2.2, 0, -0.2}, -x, y, 1.4, 0.8, {200, 200, 200}},     // 1 back wall
      {{1.1, 0, -1.0}, z, y, 1.4, 0.4, {90, 90, 90}},         // 2 floor (v along x)
      {{1.5, 0.35, -0.9}, -x, y, 0.25, 0.1, {181, 140, 96}},  // 3 box A front
      {{1.8, 0.35, -0.8}, z, y, 0.25, 0.3, {160, 120, 80}},   // 4 box A top
      {{1.6, -0.45, -0.75}, yawed, yawed.cross(z).normalized(), 0.22, 0.25, {60, 90, 160}},  // 5
  };
}

/// rows x cols rays over azimuth [-az, az] and elevation [el_lo, el_hi].
inline SyntheticScene MakeSyntheticScene(int rows = 240,
                                         int cols = 300,
                                         double noise_m = 0.0005,
                                         uint32_t seed = 7) {
  SyntheticScene s;
  s.rects = DefaultRects();
  s.scan = Scan::Organised(rows, cols);
  s.scan.rgb.assign(s.scan.size(), Rgb{});
  s.truth.assign(s.scan.size(), 0);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_m);
  const double az = 0.50, el_lo = -0.75, el_hi = 0.0;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double a = az - 2 * az * c / (cols - 1);
      const double e = el_hi - (el_hi - el_lo) * r / (rows - 1);
      const Eigen::Vector3d d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
      double best = std::numeric_limits<double>::infinity();
      int hit = -1;
      for (size_t k = 0; k < s.rects.size(); ++k) {
        const auto& R = s.rects[k];
        const double den = R.normal.dot(d);
        if (std::abs(den) < 1e-9) continue;
        const double t = R.normal.dot(R.centre) / den;
        if (!(t > 0) || t >= best) continue;
        const Eigen::Vector3d q = t * d - R.centre;
        const Eigen::Vector3d v = R.normal.cross(R.u);
        if (std::abs(q.dot(R.u)) > R.half_u || std::abs(q.dot(v)) > R.half_v) continue;
        best = t;
        hit = static_cast<int>(k);
      }
      const size_t i = static_cast<size_t>(r) * cols + c;
      const double n = noise(rng);  // drawn for every ray so noise does not depend on hits
      if (hit < 0) continue;
      const Eigen::Vector3f p = ((best + n) * d).cast<float>();
      (*s.scan.points)[i] = pcl::PointXYZ(p.x(), p.y(), p.z());
      s.scan.status[i] = ReturnStatus::kValid;
      s.scan.rgb[i] = s.rects[static_cast<size_t>(hit)].colour;
      s.truth[i] = static_cast<uint32_t>(hit + 1);
    }
  }
  return s;
}

/// The valid points of an organised scan as an unorganised one (attributes and truth kept).
inline SyntheticScene Unorganised(const SyntheticScene& in) {
  SyntheticScene out;
  out.rects = in.rects;
  size_t n = in.scan.CountValid();
  out.scan = Scan::Unorganised(n);
  if (in.scan.HasRgb()) out.scan.rgb.resize(n);
  out.scan.status.clear();
  out.truth.resize(n);
  size_t k = 0;
  for (size_t i = 0; i < in.scan.size(); ++i) {
    if (!in.scan.IsValid(i)) continue;
    (*out.scan.points)[k] = (*in.scan.points)[i];
    if (in.scan.HasRgb()) out.scan.rgb[k] = in.scan.rgb[i];
    out.truth[k] = in.truth[i];
    ++k;
  }
  out.scan.points->is_dense = true;
  return out;
}

}  // namespace stevedore::testing
