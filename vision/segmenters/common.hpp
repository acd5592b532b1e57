#pragma once
// Internal helpers shared by the segmenters: result bookkeeping, segment statistics, a
// union-find, and point neighbourhoods (k nearest / within a radius / the scan grid) as CSR
// adjacency over point indices (our k-d tree, neighbours.cpp).

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <deque>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "core/status.hpp"
#include "vision/normals/normals.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore::segmenters {

/// Records stage timings in order; Total() appends "total" since construction.
class StageClock {
 public:
  StageClock() : start_(Now()), last_(start_) {}
  void Mark(PlaneSegmentation& r, const std::string& stage) {
    const auto t = Now();
    r.timing_ms.push_back({stage, Ms(last_, t)});
    last_ = t;
  }
  /// Starts the next stage now (time since the last mark was recorded by hand).
  void Skip() { last_ = Now(); }
  void Total(PlaneSegmentation& r) { r.timing_ms.push_back({"total", Ms(start_, Now())}); }

 private:
  using Clock = std::chrono::steady_clock;
  static Clock::time_point Now() { return Clock::now(); }
  static double Ms(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  }
  Clock::time_point start_, last_;
};

/// Checks the scan (Scan::Validate) and sets up `r`: method, all labels 0, valid_points.
/// `needs_colour`: FAILED_PRECONDITION if the scan is non-empty and has no rgb.
Status Begin(const Scan& scan, const std::string& method, bool needs_colour, PlaneSegmentation& r);

/// Per point: 1 if valid (finite, status kValid).
std::vector<uint8_t> ValidMask(const Scan& scan);

/// Relabels `r.labels` densely (largest segment = 1), drops segments with fewer than
/// `min_points` points (their points become 0), fills `r.segments` (plane, RMSE, centroid,
/// convex hull) and labelled_points, and sets status OK. Classes are left kUnclassified.
void Finish(const Scan& scan, size_t min_points, PlaneSegmentation& r);

/// The opening every method shares: its name, parameter validation, Begin's input checks and
/// the result for a scan without valid points. False: `r` is final (an error status, or the
/// empty result); the method returns it as it is.
template <typename Params>
bool Open(const Scan& scan,
          const Params& params,
          const char* method,
          bool needs_colour,
          PlaneSegmentation& r,
          StageClock& clock) {
  r.method = method;
  if (Status s = params.Validate(); !s.ok()) {
    r.status = s;
    return false;
  }
  if (Status s = Begin(scan, r.method, needs_colour, r); !s.ok()) return false;
  if (r.valid_points == 0) {
    Finish(scan, 1, r);
    clock.Total(r);
    return false;
  }
  return true;
}

/// Ordered convex hull of `points` projected onto `plane`, as 3D points on the plane.
std::vector<Eigen::Vector3d> ConvexHullOnPlane(const std::vector<Eigen::Vector3d>& points,
                                               const Plane& plane);

/// PCA plane of the points `indices`, normal towards their viewpoint; false if fewer than 3
/// points or degenerate (collinear).
bool FitSegmentPlane(const Scan& scan,
                     const std::vector<uint32_t>& indices,
                     Plane& plane,
                     double& rmse,
                     Eigen::Vector3d& centroid);

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n), size_(n, 1) {
    std::iota(parent_.begin(), parent_.end(), uint32_t{0});
  }
  uint32_t Find(uint32_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  /// Joins the sets of a and b; returns the new root.
  uint32_t Union(uint32_t a, uint32_t b) {
    a = Find(a), b = Find(b);
    if (a == b) return a;
    if (size_[a] < size_[b]) std::swap(a, b);
    parent_[b] = a;
    size_[a] += size_[b];
    return a;
  }
  uint32_t Size(uint32_t x) { return size_[Find(x)]; }

 private:
  std::vector<uint32_t> parent_;
  std::vector<uint32_t> size_;
};

/// Adjacency in CSR form over scan point indices: neighbours of i are
/// index[offset[i] .. offset[i + 1]), nearest first where the builder sorts. Invalid points have
/// no neighbours and are nobody's neighbour. The point itself is not listed.
struct Neighbours {
  std::vector<uint32_t> offset;  ///< size() + 1 entries
  std::vector<uint32_t> index;
  size_t size() const { return offset.empty() ? 0 : offset.size() - 1; }
  const uint32_t* begin(size_t i) const { return index.data() + offset[i]; }
  const uint32_t* end(size_t i) const { return index.data() + offset[i + 1]; }
};

/// The k nearest valid points of every valid point (exact, k-d tree), optionally only those
/// closer than max_distance (<= 0: no limit). Sorted nearest first, ties by scan index.
Neighbours KNearest(
    const Scan& scan, const std::vector<uint8_t>& valid, int k, double max_distance, int threads);

/// All valid points within `radius` of every valid point (k-d tree), sorted nearest first;
/// at most `max_neighbours` (<= 0: no limit).
Neighbours WithinRadius(const Scan& scan,
                        const std::vector<uint8_t>& valid,
                        double radius,
                        int max_neighbours,
                        int threads);

/// Organised scans: the 8 grid neighbours (4 if `four`) that are valid and closer than
/// max_distance in 3D (<= 0: no limit). Grid order, not sorted.
Neighbours GridNeighbours(const Scan& scan,
                          const std::vector<uint8_t>& valid,
                          bool four,
                          double max_distance);

/// Breadth-first region growing over `nb` (Rabbani et al. 2006, as pcl::RegionGrowing): every
/// seed of `order` (by increasing key) that is still unlabelled starts the next region (labels
/// 1, 2, ... in `labels`, which holds 0 for unlabelled points); a neighbour q of a front point
/// p joins when joins(p, q), and becomes a front point itself when grows(q). Returns the size of
/// each region, indexed by label ([0] = 0).
template <typename Joins, typename Grows>
std::vector<uint32_t> GrowRegions(const Neighbours& nb,
                                  const std::vector<std::pair<float, uint32_t>>& order,
                                  Joins joins,
                                  Grows grows,
                                  std::vector<uint32_t>& labels) {
  std::vector<uint32_t> sizes(1, 0);
  std::deque<uint32_t> front;
  for (const auto& [key, start] : order) {
    if (labels[start] != 0) continue;
    const uint32_t label = static_cast<uint32_t>(sizes.size());
    labels[start] = label;
    uint32_t count = 1;
    front.assign(1, start);
    while (!front.empty()) {
      const uint32_t cur = front.front();
      front.pop_front();
      for (const uint32_t* it = nb.begin(cur); it != nb.end(cur); ++it) {
        const uint32_t q = *it;
        if (labels[q] != 0 || !joins(cur, q)) continue;
        labels[q] = label;
        ++count;
        if (grows(q)) front.push_back(q);
      }
    }
    sizes.push_back(count);
  }
  return sizes;
}

/// Majority filter: every valid point with label 0 gets the most frequent label > 0 among the
/// labelled points around it (ties: the smaller label); points with none around keep 0. The
/// neighbourhood is the set of voxels (edge radius / 2) whose centres lie within `radius` of
/// the point, an approximation of the ball that is exact to half a voxel. One pass, computed
/// from the input labels only.
void MajorityFill(const Scan& scan,
                  const std::vector<uint8_t>& valid,
                  double radius,
                  std::vector<uint32_t>& labels);

/// Normals from vision/normals/normals.hpp (the organised fast path on organised scans).
Normals SegmenterNormals(const Scan& scan, double radius_m, int threads);

}  // namespace stevedore::segmenters
