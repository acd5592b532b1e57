#include "vision/segmenters/difference_of_normals.hpp"

#include <algorithm>
#include <cmath>

#include "vision/normals/normals.hpp"
#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

Normals NormalsAt(const Scan& scan, double radius, const DifferenceOfNormalsParams& p) {
  NormalParams np;
  np.radius_m = radius;
  np.threads = p.threads;
  if (!scan.IsOrganised()) return EstimateNormalsUnorganised(scan, np);
  // 001 eq. (4) takes n(p, r) over every point within r, as PCL's radius search does. The
  // sampled grid stencil of EstimateNormalsOrganised is not that at r_l = 7.5 cm: it sizes
  // itself from the spacing to the next cell, which a depth jump next to the point (carton
  // to carton, a veil point) inflates, so at the very edges DoN must find, the "large" normal
  // shrank to a few cells and matched the small one (full LMS4000 sweep: p99 deviation from
  // the radius normal 80 deg, accuracy 17.9 % vs PCL's 39.7 %).
  np.max_stencil_half = 256;  // r_l spans ~35 rows of a 1200-profile sweep
  return EstimateRadiusNormalsOrganised(scan, np);
}

}  // namespace

const ParamTable<DifferenceOfNormalsParams>& DifferenceOfNormalsParamTable() {
  using P = DifferenceOfNormalsParams;
  static const ParamTable<P> table = {
      Row("small_radius_m", &P::small_radius_m, "m", OpenClosed(0, 0.05), "[Paper001] sec. 3.1",
          "r_s, the small normal scale; < large_radius_m."),
      Row("large_radius_m", &P::large_radius_m, "m", OpenClosed(0, 0.15), "[Paper001] sec. 3.1",
          "r_l, the large normal scale (5 r_s, Ioannou's advice); at most 15 cm, the smallest "
          "carton face: both scales read every point within their radius."),
      Row("threshold", &P::threshold, "", OpenClosed(0, 1), "[Paper001] sec. 3.1",
          "Points with |DoN| above are removed (0.1 was best)."),
      Row("cluster_tolerance_m", &P::cluster_tolerance_m, "m", OpenClosed(0, 0.025), "ours",
          "Euclidean clustering distance ([Paper001] gives none; ours: r_s); at most 3 cm as "
          "conditional_euclidean's radius."),
      Row("min_cluster_size", &P::min_cluster_size, "points", AtLeast(1), "PCL",
          "Smaller clusters are dropped (PCL's DoN tutorial: 50)."),
      Row("max_cluster_size", &P::max_cluster_size, "points", AtLeast(1), "ours",
          "Larger clusters are dropped (PCL's tutorial 1e5; walls are larger); >= "
          "min_cluster_size."),
      segmenters::ThreadsRow<P>(),
  };
  return table;
}

Status DifferenceOfNormalsParams::Validate() const {
  if (Status s = CheckParams(DifferenceOfNormalsParamTable(), *this, "difference_of_normals.");
      !s.ok())
    return s;
  if (!(small_radius_m < large_radius_m))
    return OutOfRange(
        "difference_of_normals.small_radius_m = " + FormatParamDouble(small_radius_m) +
        ", must be < large_radius_m (" + FormatParamDouble(large_radius_m) + ")");
  if (max_cluster_size < min_cluster_size)
    return OutOfRange(
        "difference_of_normals.max_cluster_size = " + std::to_string(max_cluster_size) +
        ", must be >= min_cluster_size (" + std::to_string(min_cluster_size) + ")");
  return {};
}

PlaneSegmentation SegmentDifferenceOfNormals(const Scan& scan,
                                             const DifferenceOfNormalsParams& params) {
  PlaneSegmentation r;
  segmenters::StageClock clock;
  if (!segmenters::Open(scan, params, "difference_of_normals", false, r, clock)) return r;
  auto small = NormalsAt(scan, params.small_radius_m, params);
  if (!small.status.ok()) {
    r.status = small.status;
    return r;
  }
  clock.Mark(r, "normals_small");
  auto large = NormalsAt(scan, params.large_radius_m, params);
  if (!large.status.ok()) {
    r.status = large.status;
    return r;
  }
  clock.Mark(r, "normals_large");
  // 001 eq. (4) and the conditional removal: keep |n_s - n_l| / 2 <= threshold.
  std::vector<uint8_t> keep = segmenters::ValidMask(scan);
  const float thr = static_cast<float>(params.threshold);
  for (size_t i = 0; i < scan.size(); ++i) {
    if (!keep[i]) continue;
    const float don = 0.5f * (small.normal[i] - large.normal[i]).norm();
    if (!(don <= thr)) keep[i] = 0;  // NaN (no normal) is removed too
  }
  clock.Mark(r, "don_filter");
  segmenters::UnionFind uf(scan.size());
  if (scan.IsOrganised()) {
    // The same radius graph as below, its pairs found in each point's grid window instead of
    // a k-d tree (RadiusWindow holds every point within the tolerance), forward half only.
    const std::vector<uint8_t> valid = segmenters::ValidMask(scan);
    const auto& pts = scan.points->points;
    const int rows = scan.rows(), cols = scan.cols();
    const float tol2 = static_cast<float>(params.cluster_tolerance_m * params.cluster_tolerance_m);
    for (size_t i = 0; i < scan.size(); ++i) {
      if (!keep[i]) continue;
      const GridWindow w = RadiusWindow(scan, valid, i, params.cluster_tolerance_m, 256);
      const int row = static_cast<int>(i / static_cast<size_t>(cols));
      const int col = static_cast<int>(i % static_cast<size_t>(cols));
      const Eigen::Vector3f p = pts[i].getVector3fMap();
      for (int rr = row; rr <= std::min(rows - 1, row + w.rows); ++rr)
        for (int cc = rr == row ? col + 1 : std::max(0, col - w.cols);
             cc <= std::min(cols - 1, col + w.cols); ++cc) {
          const size_t j = static_cast<size_t>(rr) * cols + cc;
          if (keep[j] && (pts[j].getVector3fMap() - p).squaredNorm() <= tol2)
            uf.Union(static_cast<uint32_t>(i), static_cast<uint32_t>(j));
        }
    }
  } else {
    const segmenters::Neighbours nb =
        segmenters::WithinRadius(scan, keep, params.cluster_tolerance_m, 0, params.threads);
    for (size_t i = 0; i < scan.size(); ++i)
      for (const uint32_t* j = nb.begin(i); j != nb.end(i); ++j)
        if (*j > i) uf.Union(static_cast<uint32_t>(i), *j);
  }
  for (size_t i = 0; i < scan.size(); ++i) {
    if (!keep[i]) continue;
    const uint32_t root = uf.Find(static_cast<uint32_t>(i));
    if (uf.Size(root) <= static_cast<uint32_t>(params.max_cluster_size)) r.labels[i] = root + 1;
  }
  clock.Mark(r, "euclidean_clusters");
  segmenters::Finish(scan, static_cast<size_t>(params.min_cluster_size), r);
  clock.Mark(r, "segment_stats");
  clock.Total(r);
  return r;
}

namespace segmenters {

Entry DifferenceOfNormalsEntry() {
  SegmenterInfo info;
  info.name = "difference_of_normals";
  info.number = 4;
  info.summary = "remove points whose small- and large-scale normals differ, cluster the rest";
  info.source =
      "001 sec. 2.4, eq. (4) (Ioannou et al. 2012); reference "
      "pcl::DifferenceOfNormalsEstimation + ConditionalRemoval + EuclideanClusterExtraction";
  info.input_note = "any scan; radius normals through the grid on organised scans";
  return MakeEntry(info, DifferenceOfNormalsParamTable(),
                   [](const Scan& s, const DifferenceOfNormalsParams& p) {
                     return SegmentDifferenceOfNormals(s, p);
                   });
}

}  // namespace segmenters
}  // namespace stevedore
