#include "vision/normals.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>

#include "vision/parallel.hpp"

namespace stevedore {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

/// Running sums of a neighbourhood, centred on the query point for precision. Float: the
/// offsets are within the 2 cm radius, so 25-100 squared offsets sum to <= 0.04 m^2 with an
/// error ~1e-9 m^2, three orders below the variance of the sensor noise (0.8 mm)^2. (Measured:
/// no change of the organised normals' time against double sums, 112-125 ms either way on
/// the 1.1 M-point bench; DoN's accuracy unchanged.) The eigen solve below is in double.
struct Moments {
  float n = 0, sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  void Add(float x, float y, float z) {
    n += 1, sx += x, sy += y, sz += z;
    xx += x * x, xy += x * y, xz += x * z, yy += y * y, yz += y * z, zz += z * z;
  }
  /// Add() if `in`, else adds zeros (x, y, z may then be NaN): the organised stencil's
  /// point-by-point path, the same arithmetic as its side-by-side one (LaneMoments).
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
    // closed form (acos + cos: a sixth of the normals' perf samples) stays as the fallback.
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

/// Points of the organised stencil handled side by side.
constexpr int kLanes = 4;

/// The Moments of kLanes neighbouring points of a grid row that share their stencil steps,
/// as arrays the compiler vectorises. Per lane the same operations in the same order as
/// Moments::AddMasked over the same samples.
struct LaneMoments {
  float n[kLanes] = {}, sx[kLanes] = {}, sy[kLanes] = {}, sz[kLanes] = {};
  float xx[kLanes] = {}, xy[kLanes] = {}, xz[kLanes] = {}, yy[kLanes] = {}, yz[kLanes] = {},
        zz[kLanes] = {};
  /// Planes x, y, z with row stride `stride`; the points at g0 .. g0 + kLanes - 1 (a NaN point
  /// gets n = 0); samples at (dr, dc) = k (step_r, step_c), |k| <= half.
  void Sum(const float* x, const float* y, const float* z, size_t g0, int stride, int half,
           int step_r, int step_c, float r2) {
    // GCC/Clang vector types (SSE2 on x86-64, NEON on arm64): plain loops were left scalar
    // ("control flow in loop": the NaN comparison may trap, so it is not if-converted).
    using V = float __attribute__((vector_size(4 * kLanes)));
    using M = int32_t __attribute__((vector_size(4 * kLanes)));
    auto load = [](const float* p) {
      V v;
      std::memcpy(&v, p, sizeof(v));
      return v;
    };
    auto keep = [](V v, M m) { return reinterpret_cast<V>(reinterpret_cast<M>(v) & m); };
    const V px = load(x + g0), py = load(y + g0), pz = load(z + g0);
    const V rr = V{} + r2, one = V{} + 1.0f;
    V an{}, asx{}, asy{}, asz{}, axx{}, axy{}, axz{}, ayy{}, ayz{}, azz{};
    for (int dr = -half * step_r; dr <= half * step_r; dr += step_r) {
      const ptrdiff_t row = static_cast<ptrdiff_t>(g0) + static_cast<ptrdiff_t>(dr) * stride;
      for (int dc = -half * step_c; dc <= half * step_c; dc += step_c) {
        const V dx0 = load(x + row + dc) - px, dy0 = load(y + row + dc) - py,
                dz0 = load(z + row + dc) - pz;
        const M in = dx0 * dx0 + dy0 * dy0 + dz0 * dz0 <= rr;  // all-zero lanes for NaN
        const V dx = keep(dx0, in), dy = keep(dy0, in), dz = keep(dz0, in);
        an += keep(one, in), asx += dx, asy += dy, asz += dz;
        axx += dx * dx, axy += dx * dy, axz += dx * dz;
        ayy += dy * dy, ayz += dy * dz, azz += dz * dz;
      }
    }
    for (int l = 0; l < kLanes; ++l) {
      n[l] = an[l], sx[l] = asx[l], sy[l] = asy[l], sz[l] = asz[l];
      xx[l] = axx[l], xy[l] = axy[l], xz[l] = axz[l], yy[l] = ayy[l], yz[l] = ayz[l],
      zz[l] = azz[l];
    }
  }
  Moments Lane(int l) const {
    Moments m;
    m.n = n[l], m.sx = sx[l], m.sy = sy[l], m.sz = sz[l];
    m.xx = xx[l], m.xy = xy[l], m.xz = xz[l], m.yy = yy[l], m.yz = yz[l], m.zz = zz[l];
    return m;
  }
};

void Orient(Eigen::Vector3f& n, const Eigen::Vector3f& p, const Eigen::Vector3f& viewpoint) {
  if (n.dot(viewpoint - p) < 0) n = -n;
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// 1 where the point is valid: the organised paths test it for every neighbour.
std::vector<uint8_t> ValidMask(const Scan& scan) {
  std::vector<uint8_t> valid(scan.size());
  for (size_t i = 0; i < scan.size(); ++i) valid[i] = scan.IsValid(i);
  return valid;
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

  // The grid as three float planes with a NaN border as wide as the farthest sample
  // (half_samples * step <= max_stencil_half): no bounds test in the loops below, and an
  // invalid cell is NaN, so "valid and within the radius" is one comparison (NaN fails it).
  const int pad = params.max_stencil_half;
  const int pcols = cols + 2 * pad + kLanes;  // kLanes more on the right: a row's last block
  const size_t plane_size = static_cast<size_t>(rows + 2 * pad) * static_cast<size_t>(pcols);
  std::vector<float> gx(plane_size, kNaN), gy(plane_size, kNaN), gz(plane_size, kNaN);
  auto at = [&](int r, int c) {
    return static_cast<size_t>(r + pad) * static_cast<size_t>(pcols) + static_cast<size_t>(c + pad);
  };
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(r) * cols + c;
      if (!scan.IsValid(i)) continue;
      const size_t g = at(r, c);
      gx[g] = pts[i].x, gy[g] = pts[i].y, gz[g] = pts[i].z;
    }

  // Spacing to the next valid cell along an axis, used to size the stencil per point. (A NaN
  // cell is skipped; the grid's edge ends the search.) It is the distance to the neighbouring
  // point, range noise included: sizing from the rays' spacing instead (noise-free) was
  // measured worse, `eval --scene all --seeds 3` mean F1 0.988 -> 0.979 and 24 -> 12 top-face
  // depths, since the stencil then no longer shrinks where neighbours drift apart at edges.
  auto spacing = [&](int r, int c, int dr, int dc, size_t g0) -> float {
    for (int k = 1; k <= 2; ++k) {
      const int rr = r + k * dr, cc = c + k * dc;
      if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) break;
      const size_t j = at(rr, cc);
      const float dx = gx[j] - gx[g0], dy = gy[j] - gy[g0], dz = gz[j] - gz[g0];
      const float d2 = dx * dx + dy * dy + dz * dz;
      if (std::isnan(d2)) continue;
      const float d = std::sqrt(d2);
      if (d * d < r2) return d / static_cast<float>(k);
    }
    return 0.0f;
  };
  auto half_width = [&](float s) {
    if (s <= 0) return 1;
    return std::clamp(static_cast<int>(std::lround(params.radius_m / s)), 1,
                      params.max_stencil_half);
  };

  // Rows in chunks handed out one at a time: the valid points are not spread evenly over the
  // sweep (floor and no-echo rows), so two fixed halves left one core idle.
  constexpr int kChunkRows = 16;
  const size_t chunks = static_cast<size_t>((rows + kChunkRows - 1) / kChunkRows);
  std::vector<size_t> counts(chunks, 0);
  ParallelTasks(chunks, params.threads, [&](size_t chunk) {
    size_t estimated = 0;  // local: neighbouring chunks' counts share a cache line
    const int r_end = std::min(rows, static_cast<int>(chunk + 1) * kChunkRows);
    for (int r = static_cast<int>(chunk) * kChunkRows; r < r_end; ++r) {
      // kLanes neighbouring points of a row at a time. Where they share their stencil steps
      // (27 % of the blocks of the default scene: the steps follow the neighbour distances,
      // range noise included, so neighbouring points often differ by one), the samples of the
      // kLanes points are contiguous in the planes and their sums are computed side by side;
      // elsewhere point by point. Both add the same samples in the same order with the same
      // float operations per point, so the result does not depend on the path.
      for (int c0 = 0; c0 < cols; c0 += kLanes) {
        int step_r[kLanes], step_c[kLanes];
        bool live[kLanes];
        bool any = false, shared = true;
        for (int l = 0; l < kLanes; ++l) {
          const int c = c0 + l;
          live[l] = c < cols && !std::isnan(gx[at(r, c)]);
          if (!live[l]) continue;
          const size_t g0 = at(r, c);
          const float sc = std::max(spacing(r, c, 0, 1, g0), spacing(r, c, 0, -1, g0));
          const float sr = std::max(spacing(r, c, 1, 0, g0), spacing(r, c, -1, 0, g0));
          step_c[l] = std::max(1, half_width(sc) / half_samples);  // outermost sample within hc
          step_r[l] = std::max(1, half_width(sr) / half_samples);
          if (any && (step_c[l] != step_c[0] || step_r[l] != step_r[0])) shared = false;
          if (!any) step_c[0] = step_c[l], step_r[0] = step_r[l];
          any = true;
        }
        if (!any) continue;
        Moments m[kLanes];
        if (shared) {
          LaneMoments lanes;
          lanes.Sum(gx.data(), gy.data(), gz.data(), at(r, c0), pcols, half_samples, step_r[0],
                    step_c[0], r2);
          for (int l = 0; l < kLanes; ++l) m[l] = lanes.Lane(l);
        } else {
          for (int l = 0; l < kLanes; ++l) {
            if (!live[l]) continue;
            const size_t g0 = at(r, c0 + l);
            const float px = gx[g0], py = gy[g0], pz = gz[g0];
            for (int dr = -half_samples * step_r[l]; dr <= half_samples * step_r[l];
                 dr += step_r[l]) {
              const size_t row = g0 + static_cast<size_t>(static_cast<ptrdiff_t>(dr) * pcols);
              for (int dc = -half_samples * step_c[l]; dc <= half_samples * step_c[l];
                   dc += step_c[l]) {
                const size_t j = row + static_cast<size_t>(static_cast<ptrdiff_t>(dc));
                const float dx = gx[j] - px, dy = gy[j] - py, dz = gz[j] - pz;
                const bool in = dx * dx + dy * dy + dz * dz <= r2;  // false for NaN
                m[l].AddMasked(in, dx, dy, dz);
              }
            }
          }
        }
        for (int l = 0; l < kLanes; ++l) {
          if (!live[l] || m[l].n < params.min_neighbours) continue;
          Eigen::Vector3f n;
          float curv;
          if (!m[l].Fit(n, curv)) continue;
          const size_t g0 = at(r, c0 + l);
          const size_t i = static_cast<size_t>(r) * cols + (c0 + l);
          Orient(n, Eigen::Vector3f(gx[g0], gy[g0], gz[g0]), ViewpointOf(scan, i));
          out.normal[i] = n;
          out.curvature[i] = curv;
          ++estimated;
        }
      }
    }
    counts[chunk] = estimated;
  });
  out.estimated = std::accumulate(counts.begin(), counts.end(), size_t{0});
  out.elapsed_ms = MsSince(t0);
  return out;
}

GridWindow RadiusWindow(
    const Scan& scan, const std::vector<uint8_t>& valid, size_t i, double radius_m, int max_half) {
  const int rows = scan.rows(), cols = scan.cols();
  const int r = static_cast<int>(i / static_cast<size_t>(cols));
  const int c = static_cast<int>(i % static_cast<size_t>(cols));
  const auto& pts = scan.points->points;
  const Eigen::Vector3f p = pts[i].getVector3fMap();
  // Distance from p to the ray of the nearest valid cell along (dr, dc), per cell of offset:
  // how far apart neighbouring rays are at p's range, whatever surface they hit.
  auto ray_step = [&](int dr, int dc) -> float {
    for (int k = 1; k <= 64; ++k) {
      const int rr = r + k * dr, cc = c + k * dc;
      if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) break;
      const size_t j = static_cast<size_t>(rr) * cols + cc;
      if (!valid[j]) continue;
      const Eigen::Vector3f o = ViewpointOf(scan, j);
      const Eigen::Vector3f u = (pts[j].getVector3fMap() - o).normalized();
      return (p - o).cross(u).norm() / static_cast<float>(k);
    }
    return 0.0f;
  };
  auto smaller = [](float a, float b) { return a <= 0 ? b : (b <= 0 ? a : std::min(a, b)); };
  float sr = smaller(ray_step(1, 0), ray_step(-1, 0));
  float sc = smaller(ray_step(0, 1), ray_step(0, -1));
  if (!(sr > 0)) sr = sc;  // a lone row or column: the other axis's angular step
  if (!(sc > 0)) sc = sr;
  // Cells farther than r / step along an axis cannot hold a point within r; one more for
  // uneven angular steps.
  auto half = [&](float step) {
    if (!(step > 0)) return max_half;
    return std::clamp(static_cast<int>(radius_m / step) + 1, 1, max_half);
  };
  return {half(sr), half(sc)};
}

namespace {

/// Moments and bounding box of the valid points of each k x k block of grid cells; moments
/// centred on `centre` (a point of the block) for precision.
struct CellBlocks {
  struct Block {
    Moments m;
    Eigen::Vector3f centre = Eigen::Vector3f::Zero(), lo = centre, hi = centre;
    Eigen::Vector3f mid = centre;  ///< bounding sphere: centre and radius (after Seal)
    float half = 0;
    void Seal() { mid = (lo + hi) / 2, half = (hi - lo).norm() / 2; }
    void Merge(const Block& o) {
      if (o.m.n == 0) return;
      if (m.n == 0) {
        *this = o;
        return;
      }
      const Eigen::Vector3f d = o.centre - centre;
      m.AddShifted(o.m, d.x(), d.y(), d.z());
      lo = lo.cwiseMin(o.lo), hi = hi.cwiseMax(o.hi);
    }
  };
  int k = 1, rows = 0, cols = 0;  ///< block edge [cells], block grid size
  std::vector<Block> blocks;
  const Block& At(int br, int bc) const { return blocks[static_cast<size_t>(br) * cols + bc]; }
};

CellBlocks PointBlocks(const Scan& scan, const std::vector<uint8_t>& valid, int k, int threads) {
  CellBlocks g;
  g.k = k, g.rows = (scan.rows() + k - 1) / k, g.cols = (scan.cols() + k - 1) / k;
  g.blocks.resize(static_cast<size_t>(g.rows) * g.cols);
  const auto& pts = scan.points->points;
  const int cols = scan.cols(), rows = scan.rows();
  ParallelBlocks(static_cast<size_t>(g.rows), threads, [&](size_t b0, size_t b1) {
    for (int br = static_cast<int>(b0); br < static_cast<int>(b1); ++br)
      for (int bc = 0; bc < g.cols; ++bc) {
        CellBlocks::Block& b = g.blocks[static_cast<size_t>(br) * g.cols + bc];
        for (int r = br * k; r < std::min(rows, (br + 1) * k); ++r)
          for (int c = bc * k; c < std::min(cols, (bc + 1) * k); ++c) {
            const size_t i = static_cast<size_t>(r) * cols + c;
            if (!valid[i]) continue;
            const Eigen::Vector3f q = pts[i].getVector3fMap();
            if (b.m.n == 0) b.centre = b.lo = b.hi = q;
            b.lo = b.lo.cwiseMin(q), b.hi = b.hi.cwiseMax(q);
            const Eigen::Vector3f d = q - b.centre;
            b.m.Add(d.x(), d.y(), d.z());
          }
        b.Seal();
      }
  });
  return g;
}

/// Blocks of `factor` x `factor` blocks of `fine`.
CellBlocks Coarser(const CellBlocks& fine, int factor) {
  CellBlocks g;
  g.k = fine.k * factor;
  g.rows = (fine.rows + factor - 1) / factor, g.cols = (fine.cols + factor - 1) / factor;
  g.blocks.resize(static_cast<size_t>(g.rows) * g.cols);
  for (int br = 0; br < g.rows; ++br)
    for (int bc = 0; bc < g.cols; ++bc)
      for (int fr = br * factor; fr < std::min(fine.rows, (br + 1) * factor); ++fr)
        for (int fc = bc * factor; fc < std::min(fine.cols, (bc + 1) * factor); ++fc)
          g.blocks[static_cast<size_t>(br) * g.cols + bc].Merge(fine.At(fr, fc));
  for (auto& b : g.blocks) b.Seal();
  return g;
}

enum class BoxVsBall { kOutside, kInside, kStraddles };
/// Through the block's bounding sphere: one distance per block.
BoxVsBall Classify(const CellBlocks::Block& b, const Eigen::Vector3f& p, float r) {
  if (b.m.n == 0) return BoxVsBall::kOutside;
  const float d2 = (b.mid - p).squaredNorm();
  if (d2 > (r + b.half) * (r + b.half)) return BoxVsBall::kOutside;
  return b.half <= r && d2 <= (r - b.half) * (r - b.half) ? BoxVsBall::kInside
                                                          : BoxVsBall::kStraddles;
}

}  // namespace

Expected<Normals> EstimateRadiusNormalsOrganised(const Scan& scan, const NormalParams& params) {
  if (Status s = params.Validate(); !s.ok()) return s;
  if (!scan.IsOrganised()) return FailedPrecondition("organised normals need an organised scan");
  const auto t0 = std::chrono::steady_clock::now();
  const int rows = scan.rows(), cols = scan.cols();
  Normals out = Empty(scan.size());
  out.organised_path = true;
  const auto& pts = scan.points->points;
  const float r2 = static_cast<float>(params.radius_m * params.radius_m);
  const std::vector<uint8_t> valid = ValidMask(scan);

  // A pyramid of 2 x 2, 4 x 4, 8 x 8 and 16 x 16 cell blocks. Blocks inside the ball are
  // added whole, blocks outside skipped, straddling ones split; only the points of
  // straddling 2 x 2 blocks are tested one by one.
  constexpr int kLeaf = 2, kLevels = 4;
  std::vector<CellBlocks> levels;
  levels.push_back(PointBlocks(scan, valid, kLeaf, params.threads));
  while (static_cast<int>(levels.size()) < kLevels) levels.push_back(Coarser(levels.back(), 2));
  const float radius = static_cast<float>(params.radius_m);

  std::vector<size_t> counts(static_cast<size_t>(rows), 0);
  ParallelBlocks(static_cast<size_t>(rows), params.threads, [&](size_t row0, size_t row1) {
    for (int r = static_cast<int>(row0); r < static_cast<int>(row1); ++r) {
      for (int c = 0; c < cols; ++c) {
        const size_t i = static_cast<size_t>(r) * cols + c;
        if (!valid[i]) continue;
        const Eigen::Vector3f p = pts[i].getVector3fMap();
        const GridWindow w = RadiusWindow(scan, valid, i, params.radius_m, params.max_stencil_half);
        const int r0 = std::max(0, r - w.rows), r1 = std::min(rows - 1, r + w.rows);
        const int c0 = std::max(0, c - w.cols), c1 = std::min(cols - 1, c + w.cols);
        Moments m;
        auto points = [&](int ra, int rb, int ca, int cb) {  // cells [ra, rb) x [ca, cb)
          for (int rr = ra; rr < rb; ++rr)
            for (int cc = ca; cc < cb; ++cc) {
              const size_t j = static_cast<size_t>(rr) * cols + cc;
              if (!valid[j]) continue;
              const Eigen::Vector3f d = pts[j].getVector3fMap() - p;
              if (d.squaredNorm() <= r2) m.Add(d.x(), d.y(), d.z());
            }
        };
        auto visit = [&](auto&& self, int level, int br, int bc) -> void {
          const CellBlocks& g = levels[static_cast<size_t>(level)];
          if (br >= g.rows || bc >= g.cols) return;
          const CellBlocks::Block& b = g.At(br, bc);
          const BoxVsBall v = Classify(b, p, radius);
          if (v == BoxVsBall::kOutside) return;
          if (v == BoxVsBall::kInside) {
            const Eigen::Vector3f o = b.centre - p;
            m.AddShifted(b.m, o.x(), o.y(), o.z());
            return;
          }
          if (level == 0) {
            points(br * g.k, std::min(rows, (br + 1) * g.k), bc * g.k,
                   std::min(cols, (bc + 1) * g.k));
            return;
          }
          for (int dr = 0; dr < 2; ++dr)
            for (int dc = 0; dc < 2; ++dc) self(self, level - 1, 2 * br + dr, 2 * bc + dc);
        };
        if ((r1 - r0 + 1) * (c1 - c0 + 1) <= 256) {
          points(r0, r1 + 1, c0, c1 + 1);  // a small window: testing every cell is cheaper
        } else {
          // The coarsest level whose blocks are at most half the window.
          int top = kLevels - 1;
          while (top > 0 && levels[static_cast<size_t>(top)].k * 2 > std::min(w.rows, w.cols))
            --top;
          const int k = levels[static_cast<size_t>(top)].k;
          for (int br = r0 / k; br <= r1 / k; ++br)
            for (int bc = c0 / k; bc <= c1 / k; ++bc) visit(visit, top, br, bc);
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
