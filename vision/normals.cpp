#include "vision/normals.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "vision/parallel.hpp"

namespace stevedore {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// Running sums of a neighbourhood, centred on the query point for precision. Float: the
/// offsets are within the 2 cm radius, so 25-100 squared offsets sum to <= 0.04 m^2 with an
/// error ~1e-9 m^2, three orders below the variance of the sensor noise (0.8 mm)^2; float
/// halves the cost of the stencil loop. The eigen solve below is in double.
struct Moments {
  float n = 0, sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  void Add(float x, float y, float z) {
    n += 1, sx += x, sy += y, sz += z;
    xx += x * x, xy += x * y, xz += x * z, yy += y * y, yz += y * z, zz += z * z;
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
    // closed form (acos + cos) cost a sixth of the normals' time; it stays as the fallback.
    const double sum = c.trace();
    if (!(sum > 0)) return false;
    const double b = c(0, 0) * c(1, 1) - c(0, 1) * c(0, 1) + c(0, 0) * c(2, 2) -
                     c(0, 2) * c(0, 2) + c(1, 1) * c(2, 2) - c(1, 2) * c(1, 2);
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

void Orient(Eigen::Vector3f& n, const Eigen::Vector3f& p, const Eigen::Vector3f& viewpoint) {
  if (n.dot(viewpoint - p) < 0) n = -n;
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

Normals Empty(size_t n) {
  Normals out;
  out.normal.assign(n, Eigen::Vector3f(kNaN, kNaN, kNaN));
  out.curvature.assign(n, kNaN);
  return out;
}

}  // namespace

Status NormalParams::Validate() const {
  if (!(radius_m > 0 && radius_m <= 0.5))
    return OutOfRange("normals.radius_m = " + std::to_string(radius_m) + ", must be in (0, 0.5]");
  if (max_stencil_half < 1)
    return OutOfRange("normals.max_stencil_half = " + std::to_string(max_stencil_half) +
                      ", must be >= 1");
  if (samples_per_axis < 3 || samples_per_axis % 2 == 0)
    return OutOfRange("normals.samples_per_axis = " + std::to_string(samples_per_axis) +
                      ", must be odd and >= 3");
  if (min_neighbours < 3)
    return OutOfRange("normals.min_neighbours = " + std::to_string(min_neighbours) +
                      ", must be >= 3");
  if (threads < 0)
    return OutOfRange("normals.threads = " + std::to_string(threads) + ", must be >= 0");
  return {};
}

Eigen::Vector3f ViewpointOf(const Scan& scan, size_t i) {
  if (scan.IsOrganised() && !scan.profiles.empty()) {
    const double s = scan.profiles[i / static_cast<size_t>(scan.cols())].sweep_position_m;
    if (std::isfinite(s)) return {0.0f, 0.0f, static_cast<float>(s)};
  }
  return Eigen::Vector3f::Zero();
}

Expected<Normals> EstimateNormals(const Scan& scan, const NormalParams& params) {
  return scan.IsOrganised() ? EstimateNormalsOrganised(scan, params)
                            : EstimateNormalsUnorganised(scan, params);
}

Expected<Normals> EstimateNormalsOrganised(const Scan& scan, const NormalParams& params) {
  if (Status s = params.Validate(); !s.ok()) return s;
  if (!scan.IsOrganised()) return FailedPrecondition("organised normals need an organised scan");
  const auto t0 = std::chrono::steady_clock::now();
  const int rows = scan.rows(), cols = scan.cols();
  Normals out = Empty(scan.size());
  out.organised_path = true;
  const auto& pts = scan.points->points;
  const float r2 = static_cast<float>(params.radius_m * params.radius_m);
  const int half_samples = params.samples_per_axis / 2;

  std::vector<uint8_t> valid(scan.size());
  for (size_t i = 0; i < scan.size(); ++i) valid[i] = scan.IsValid(i);

  // Spacing to the next valid cell along an axis, used to size the stencil per point.
  auto spacing = [&](int r, int c, int dr, int dc) -> float {
    for (int k = 1; k <= 2; ++k) {
      const int rr = r + k * dr, cc = c + k * dc;
      if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) break;
      const size_t j = static_cast<size_t>(rr) * cols + cc;
      if (!valid[j]) continue;
      const float d =
          (pts[j].getVector3fMap() - pts[static_cast<size_t>(r) * cols + c].getVector3fMap())
              .norm();
      if (d * d < r2) return d / static_cast<float>(k);
    }
    return 0.0f;
  };
  auto half_width = [&](float s) {
    if (s <= 0) return 1;
    return std::clamp(static_cast<int>(std::lround(params.radius_m / s)), 1,
                      params.max_stencil_half);
  };

  std::vector<size_t> counts(static_cast<size_t>(rows), 0);
  ParallelBlocks(static_cast<size_t>(rows), params.threads, [&](size_t r0, size_t r1) {
    for (int r = static_cast<int>(r0); r < static_cast<int>(r1); ++r) {
      for (int c = 0; c < cols; ++c) {
        const size_t i = static_cast<size_t>(r) * cols + c;
        if (!valid[i]) continue;
        const Eigen::Vector3f p = pts[i].getVector3fMap();
        const float sc = std::max(spacing(r, c, 0, 1), spacing(r, c, 0, -1));
        const float sr = std::max(spacing(r, c, 1, 0), spacing(r, c, -1, 0));
        const int hc = half_width(sc), hr = half_width(sr);
        const int step_c = std::max(1, hc / half_samples);  // outermost sample within hc
        const int step_r = std::max(1, hr / half_samples);
        Moments m;
        for (int dr = -half_samples * step_r; dr <= half_samples * step_r; dr += step_r) {
          const int rr = r + dr;
          if (rr < 0 || rr >= rows) continue;
          for (int dc = -half_samples * step_c; dc <= half_samples * step_c; dc += step_c) {
            const int cc = c + dc;
            if (cc < 0 || cc >= cols) continue;
            const size_t j = static_cast<size_t>(rr) * cols + cc;
            if (!valid[j]) continue;
            const Eigen::Vector3f d = pts[j].getVector3fMap() - p;
            if (d.squaredNorm() > r2) continue;
            m.Add(d.x(), d.y(), d.z());
          }
        }
        if (m.n < params.min_neighbours) continue;
        Eigen::Vector3f n;
        float curv;
        if (!m.Fit(n, curv)) continue;
        Orient(n, p, ViewpointOf(scan, i));
        out.normal[i] = n;
        out.curvature[i] = curv;
        ++counts[static_cast<size_t>(r)];
      }
    }
  });
  out.estimated = std::accumulate(counts.begin(), counts.end(), size_t{0});
  out.elapsed_ms = MsSince(t0);
  return out;
}

Expected<Normals> EstimateNormalsUnorganised(const Scan& scan, const NormalParams& params) {
  if (Status s = params.Validate(); !s.ok()) return s;
  const auto t0 = std::chrono::steady_clock::now();
  const size_t n = scan.size();
  Normals out = Empty(n);
  const auto& pts = scan.points->points;
  const double cell = params.radius_m;
  const float r2 = static_cast<float>(params.radius_m * params.radius_m);

  // Voxel grid: sort valid points by cell key so each cell is a contiguous run.
  struct Entry {
    uint64_t key;
    uint32_t index;
  };
  auto coord = [cell](float v) { return static_cast<int64_t>(std::floor(v / cell)); };
  auto key_of = [](int64_t x, int64_t y, int64_t z) {
    const uint64_t ox = static_cast<uint64_t>(x + (1 << 20)) & 0x1FFFFF;
    const uint64_t oy = static_cast<uint64_t>(y + (1 << 20)) & 0x1FFFFF;
    const uint64_t oz = static_cast<uint64_t>(z + (1 << 20)) & 0x1FFFFF;
    return (ox << 42) | (oy << 21) | oz;
  };
  std::vector<Entry> entries;
  entries.reserve(n);
  for (size_t i = 0; i < n; ++i)
    if (scan.IsValid(i))
      entries.push_back(
          {key_of(coord(pts[i].x), coord(pts[i].y), coord(pts[i].z)), static_cast<uint32_t>(i)});
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.key != b.key ? a.key < b.key : a.index < b.index;
  });
  auto run_of = [&](uint64_t key) {
    auto lo = std::lower_bound(entries.begin(), entries.end(), key,
                               [](const Entry& e, uint64_t k) { return e.key < k; });
    auto hi = lo;
    while (hi != entries.end() && hi->key == key) ++hi;
    return std::make_pair(lo, hi);
  };

  std::vector<size_t> counts(entries.size(), 0);
  ParallelBlocks(entries.size(), params.threads, [&](size_t b, size_t e) {
    for (size_t k = b; k < e; ++k) {
      const size_t i = entries[k].index;
      const Eigen::Vector3f p = pts[i].getVector3fMap();
      const int64_t cx = coord(p.x()), cy = coord(p.y()), cz = coord(p.z());
      Moments m;
      for (int64_t dx = -1; dx <= 1; ++dx)
        for (int64_t dy = -1; dy <= 1; ++dy)
          for (int64_t dz = -1; dz <= 1; ++dz) {
            auto [lo, hi] = run_of(key_of(cx + dx, cy + dy, cz + dz));
            for (auto it = lo; it != hi; ++it) {
              const Eigen::Vector3f d = pts[it->index].getVector3fMap() - p;
              if (d.squaredNorm() <= r2) m.Add(d.x(), d.y(), d.z());
            }
          }
      if (m.n < params.min_neighbours) continue;
      Eigen::Vector3f nrm;
      float curv;
      if (!m.Fit(nrm, curv)) continue;
      Orient(nrm, p, Eigen::Vector3f::Zero());
      out.normal[i] = nrm;
      out.curvature[i] = curv;
      counts[k] = 1;
    }
  });
  out.estimated = std::accumulate(counts.begin(), counts.end(), size_t{0});
  out.elapsed_ms = MsSince(t0);
  return out;
}

}  // namespace stevedore
