// EstimateNormalsUnorganised: every valid point within the radius, found through a voxel grid.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

#include "core/parallel.hpp"
#include "vision/normals/moments.hpp"
#include "vision/normals/normals.hpp"
#include "vision/normals/voxel_grid.hpp"

namespace stevedore {

using normals_internal::Empty;
using normals_internal::Moments;
using normals_internal::MsSince;
using normals_internal::Orient;

Normals EstimateNormalsUnorganised(const Scan& scan, const NormalParams& params) {
  if (Status s = params.Validate(); !s.ok()) return Failed<Normals>(s);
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
  const VoxelGrid grid{cell};
  std::vector<Entry> entries;
  entries.reserve(n);
  for (size_t i = 0; i < n; ++i)
    if (scan.IsValid(i))
      entries.push_back({grid.KeyOf(pts[i].x, pts[i].y, pts[i].z), static_cast<uint32_t>(i)});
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
      const int64_t cx = grid.Coord(p.x()), cy = grid.Coord(p.y()), cz = grid.Coord(p.z());
      Moments m;
      for (int64_t dx = -1; dx <= 1; ++dx)
        for (int64_t dy = -1; dy <= 1; ++dy)
          for (int64_t dz = -1; dz <= 1; ++dz) {
            auto [lo, hi] = run_of(VoxelGrid::Key(cx + dx, cy + dy, cz + dz));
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
