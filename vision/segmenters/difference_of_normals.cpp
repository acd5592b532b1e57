#include "vision/segmenters/difference_of_normals.hpp"

#include <cmath>

#include "vision/normals.hpp"
#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

using segmenters::AtLeast;
using segmenters::Closed;
using segmenters::OpenClosed;

const segmenters::FieldTable<DifferenceOfNormalsParams>& Fields() {
  static const segmenters::FieldTable<DifferenceOfNormalsParams> table = {
      {"small_radius_m", &DifferenceOfNormalsParams::small_radius_m, OpenClosed(0, 1),
       "r_s [m] (001 sec. 3.1: 0.015)"},
      {"large_radius_m", &DifferenceOfNormalsParams::large_radius_m, OpenClosed(0, 1),
       "r_l [m] (001: 0.075)"},
      {"threshold", &DifferenceOfNormalsParams::threshold, OpenClosed(0, 1),
       "remove points with |DoN| above (001: 0.1)"},
      {"cluster_tolerance_m", &DifferenceOfNormalsParams::cluster_tolerance_m, OpenClosed(0, 1),
       "Euclidean clustering distance [m] (ours: r_s)"},
      {"min_cluster_size", &DifferenceOfNormalsParams::min_cluster_size, AtLeast(1),
       "smaller clusters dropped [points] (PCL DoN tutorial: 50)"},
      {"max_cluster_size", &DifferenceOfNormalsParams::max_cluster_size, AtLeast(1),
       "larger clusters dropped [points] (ours: 1e6)"},
      {"samples_per_axis", &DifferenceOfNormalsParams::samples_per_axis, Closed(3, 15),
       "organised scans: stencil samples per axis (odd)"},
      {"threads", &DifferenceOfNormalsParams::threads, AtLeast(0), "0 = all cores"},
  };
  return table;
}

Expected<Normals> NormalsAt(const Scan& scan, double radius, const DifferenceOfNormalsParams& p) {
  NormalParams np;
  np.radius_m = radius;
  np.threads = p.threads;
  if (!scan.IsOrganised()) return EstimateNormalsUnorganised(scan, np);
  np.samples_per_axis = p.samples_per_axis;
  np.max_stencil_half = 256;  // the stencil must reach r_l on dense sweeps
  return EstimateNormalsOrganised(scan, np);
}

}  // namespace

Status DifferenceOfNormalsParams::Validate() const {
  if (Status s = segmenters::ValidateFields(Fields(), *this, "difference_of_normals"); !s.ok())
    return s;
  if (!(small_radius_m < large_radius_m))
    return OutOfRange(
        "difference_of_normals.small_radius_m = " + segmenters::FormatNumber(small_radius_m) +
        ", must be < large_radius_m (" + segmenters::FormatNumber(large_radius_m) + ")");
  if (samples_per_axis % 2 == 0)
    return OutOfRange("difference_of_normals.samples_per_axis = " +
                      std::to_string(samples_per_axis) + ", must be odd");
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
  if (!small) {
    r.status = small.status();
    return r;
  }
  clock.Mark(r, "normals_small");
  auto large = NormalsAt(scan, params.large_radius_m, params);
  if (!large) {
    r.status = large.status();
    return r;
  }
  clock.Mark(r, "normals_large");
  // 001 eq. (4) and the conditional removal: keep |n_s - n_l| / 2 <= threshold.
  std::vector<uint8_t> keep = segmenters::ValidMask(scan);
  const float thr = static_cast<float>(params.threshold);
  for (size_t i = 0; i < scan.size(); ++i) {
    if (!keep[i]) continue;
    const float don = 0.5f * (small->normal[i] - large->normal[i]).norm();
    if (!(don <= thr)) keep[i] = 0;  // NaN (no normal) is removed too
  }
  clock.Mark(r, "don_filter");
  const segmenters::Neighbours nb =
      segmenters::WithinRadius(scan, keep, params.cluster_tolerance_m, 0, params.threads);
  segmenters::UnionFind uf(scan.size());
  for (size_t i = 0; i < scan.size(); ++i)
    for (const uint32_t* j = nb.begin(i); j != nb.end(i); ++j)
      if (*j > i) uf.Union(static_cast<uint32_t>(i), *j);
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
  info.input_note = "any scan; large-scale normals are sampled on the grid for organised scans";
  return MakeEntry(info, Fields(), [](const Scan& s, const DifferenceOfNormalsParams& p) {
    return SegmentDifferenceOfNormals(s, p);
  });
}

}  // namespace segmenters
}  // namespace stevedore
