// EstimateRadiusNormalsOrganised and RadiusWindow: every valid point within the radius, found
// through the organised grid and a pyramid of cell blocks.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <vector>

#include "core/parallel.hpp"
#include "vision/normals/grid.hpp"
#include "vision/normals/moments.hpp"
#include "vision/normals/normals.hpp"

namespace stevedore {

using normals_internal::Empty;
using normals_internal::Moments;
using normals_internal::MsSince;
using normals_internal::Orient;
using normals_internal::ValidMask;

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

Normals EstimateRadiusNormalsOrganised(const Scan& scan, const NormalParams& params) {
  if (Status s = params.Validate(); !s.ok()) return Failed<Normals>(s);
  if (!scan.IsOrganised())
    return Failed<Normals>(FailedPrecondition("organised normals need an organised scan"));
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

}  // namespace stevedore
