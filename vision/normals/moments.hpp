#pragma once
// Internal to vision/normals/: the neighbourhood moments every estimator sums, their PCA plane
// fit, and the Normals they fill.

#include <Eigen/Core>
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "vision/normals/normals.hpp"

namespace stevedore::normals_internal {

inline constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// Running sums of a neighbourhood, centred on the query point for precision. Float: the
/// offsets are within the 2 cm default radius, so 25-100 squared offsets sum to <= 0.04 m^2
/// with an error ~1e-9 m^2, three orders below the variance of the sensor noise (0.8 mm)^2
/// (double sums were no faster nor more accurate: docs/detection.md, "Normals"). The eigen
/// solve (Fit) is in double.
struct Moments {
  float n = 0, sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  void Add(float x, float y, float z) {
    n += 1, sx += x, sy += y, sz += z;
    xx += x * x, xy += x * y, xz += x * z, yy += y * y, yz += y * z, zz += z * z;
  }
  /// Add() if `in`, else adds zeros (x, y, z may then be NaN): the organised stencil's
  /// point-by-point path, the same arithmetic as its side-by-side one (Sum4).
  void AddMasked(bool in, float x, float y, float z) {
    const float w = in ? 1.0f : 0.0f;
    x = in ? x : 0.0f, y = in ? y : 0.0f, z = in ? z : 0.0f;
    n += w, sx += x, sy += y, sz += z;
    xx += x * x, xy += x * y, xz += x * z, yy += y * y, yz += y * z, zz += z * z;
  }
  /// Adds `b`, whose sums are centred on a point at offset `o` from this one's centre.
  void AddShifted(const Moments& b, double ox, double oy, double oz) {
    n += b.n;
    sx += b.sx + b.n * ox, sy += b.sy + b.n * oy, sz += b.sz + b.n * oz;
    xx += b.xx + 2 * b.sx * ox + b.n * ox * ox;
    yy += b.yy + 2 * b.sy * oy + b.n * oy * oy;
    zz += b.zz + 2 * b.sz * oz + b.n * oz * oz;
    xy += b.xy + b.sx * oy + b.sy * ox + b.n * ox * oy;
    xz += b.xz + b.sx * oz + b.sz * ox + b.n * ox * oz;
    yz += b.yz + b.sy * oz + b.sz * oy + b.n * oy * oz;
  }
  /// Smallest-eigenvalue eigenvector of the covariance, and the surface variation.
  bool Fit(Eigen::Vector3f& normal, float& curvature) const {
    const double inv = 1.0 / n;
    const double mx = sx * inv, my = sy * inv, mz = sz * inv;
    Eigen::Matrix3d c;
    c(0, 0) = double{xx} * inv - mx * mx;
    c(0, 1) = c(1, 0) = double{xy} * inv - mx * my;
    c(0, 2) = c(2, 0) = double{xz} * inv - mx * mz;
    c(1, 1) = double{yy} * inv - my * my;
    c(1, 2) = c(2, 1) = double{yz} * inv - my * mz;
    c(2, 2) = double{zz} * inv - mz * mz;
    // Smallest eigenpair only: the smallest root of the characteristic cubic
    // f(l) = l^3 - a l^2 + b l - det by Newton's method from l = 0 (f is concave and rising on
    // [0, lambda_min] since its inflection a/3 is the mean eigenvalue, so the iterates rise
    // monotonically to the root; 2-4 steps for a plane-like neighbourhood), then the
    // eigenvector as the largest cross product of two rows of C - lambda I. The trigonometric
    // closed form (acos + cos, slower: docs/detection.md, "Normals") stays as the fallback.
    const double sum = c.trace();
    if (!(sum > 0)) return false;
    const double b = c(0, 0) * c(1, 1) - c(0, 1) * c(0, 1) + c(0, 0) * c(2, 2) - c(0, 2) * c(0, 2) +
                     c(1, 1) * c(2, 2) - c(1, 2) * c(1, 2);
    const double det = c.determinant();
    double lambda_min = 0;
    bool converged = false;
    for (int it = 0; it < 32; ++it) {
      const double f = ((lambda_min - sum) * lambda_min + b) * lambda_min - det;
      const double df = (3 * lambda_min - 2 * sum) * lambda_min + b;
      if (!(df > 0)) break;
      const double step = f / df;
      lambda_min -= step;
      if (std::abs(step) <= 1e-13 * sum) {
        converged = true;
        break;
      }
    }
    if (!converged) {
      const double q = sum / 3;
      const double p1 = c(0, 1) * c(0, 1) + c(0, 2) * c(0, 2) + c(1, 2) * c(1, 2);
      const double p2 = (c(0, 0) - q) * (c(0, 0) - q) + (c(1, 1) - q) * (c(1, 1) - q) +
                        (c(2, 2) - q) * (c(2, 2) - q) + 2 * p1;
      if (p2 <= 1e-30 * sum * sum) return false;  // isotropic: no preferred normal
      const double pp = std::sqrt(p2 / 6);
      const Eigen::Matrix3d bm = (c - q * Eigen::Matrix3d::Identity()) / pp;
      const double r = std::clamp(bm.determinant() / 2, -1.0, 1.0);
      lambda_min = q + 2 * pp * std::cos(std::acos(r) / 3 + 2 * M_PI / 3);
    }
    const Eigen::Matrix3d m = c - lambda_min * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d r0 = m.row(0), r1 = m.row(1), r2 = m.row(2);
    const Eigen::Vector3d c01 = r0.cross(r1), c02 = r0.cross(r2), c12 = r1.cross(r2);
    const double n01 = c01.squaredNorm(), n02 = c02.squaredNorm(), n12 = c12.squaredNorm();
    const Eigen::Vector3d& best = n01 >= n02 && n01 >= n12 ? c01 : (n02 >= n12 ? c02 : c12);
    const double best_norm = std::max({n01, n02, n12});
    if (!(best_norm > 0)) return false;
    normal = (best / std::sqrt(best_norm)).cast<float>();
    curvature = static_cast<float>(std::max(0.0, lambda_min) / sum);
    return std::isfinite(normal.x());
  }
};

/// Flips n to face the viewpoint from p.
inline void Orient(Eigen::Vector3f& n, const Eigen::Vector3f& p, const Eigen::Vector3f& viewpoint) {
  if (n.dot(viewpoint - p) < 0) n = -n;
}

/// Milliseconds since t0.
inline double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// n points, every normal and curvature NaN (the output contract for a point not estimated).
inline Normals Empty(size_t n) {
  Normals out;
  out.status = {};
  out.normal.assign(n, Eigen::Vector3f(kNaN, kNaN, kNaN));
  out.curvature.assign(n, kNaN);
  return out;
}

}  // namespace stevedore::normals_internal
