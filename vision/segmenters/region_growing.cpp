#include "vision/segmenters/region_growing.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {}  // namespace

const ParamTable<RegionGrowingParams>& RegionGrowingParamTable() {
  using P = RegionGrowingParams;
  static const ParamTable<P> table = {
      Row("neighbours", &P::neighbours, "points", Closed(2, 100), "[Paper001] sec. 3.1",
          "k nearest, counting the point itself as PCL does (PCL's tutorial: 30); at most 100, "
          "the points of a 2 cm normal support at the LMS4000's 3 mm spacing (the k-NN graph "
          "costs k searches and 4 k bytes per point)."),
      Row("smoothness_deg", &P::smoothness_deg, "deg", OpenClosed(0, 90), "[Paper001] sec. 3.1",
          "Max angle between neighbouring normals."),
      Row("curvature_threshold", &P::curvature_threshold, "", Positive(), "[Paper001] sec. 3.1",
          "Points below this curvature grow further; 1 = every point (curvature <= 1/3)."),
      Row("min_segment_size", &P::min_segment_size, "points", AtLeast(1), "PCL",
          "Smaller regions are dropped (PCL's tutorial: 50)."),
      Row("max_segment_size", &P::max_segment_size, "points", AtLeast(1), "PCL",
          "Larger regions are dropped (PCL's tutorial: 1e6); >= min_segment_size."),
      segmenters::NormalRadiusRow<P>(),
      Row("max_neighbour_distance_m", &P::max_neighbour_distance_m, "m", AtLeast(0), "PCL",
          "k-NN beyond this are ignored; 0 = no limit."),
      segmenters::ThreadsRow<P>(),
  };
  return table;
}

Status RegionGrowingParams::Validate() const {
  if (Status s = CheckParams(RegionGrowingParamTable(), *this, "region_growing."); !s.ok())
    return s;
  if (max_segment_size < min_segment_size)
    return OutOfRange("region_growing.max_segment_size = " + std::to_string(max_segment_size) +
                      ", must be >= min_segment_size (" + std::to_string(min_segment_size) + ")");
  return {};
}

PlaneSegmentation SegmentRegionGrowing(const Scan& scan, const RegionGrowingParams& params) {
  PlaneSegmentation r;
  segmenters::StageClock clock;
  if (!segmenters::Open(scan, params, "region_growing", false, r, clock)) return r;
  auto normals = segmenters::SegmenterNormals(scan, params.normal_radius_m, params.threads);
  if (!normals.status.ok()) {
    r.status = normals.status;
    return r;
  }
  clock.Mark(r, "normals");
  std::vector<uint8_t> usable = segmenters::ValidMask(scan);
  for (size_t i = 0; i < usable.size(); ++i)
    if (usable[i] && !std::isfinite(normals.normal[i].x())) usable[i] = 0;
  const segmenters::Neighbours nb = segmenters::KNearest(
      scan, usable, params.neighbours - 1, params.max_neighbour_distance_m, params.threads);
  clock.Mark(r, "neighbours");

  // Seeds by increasing curvature, ties by index (pcl::RegionGrowing sorts the same way).
  std::vector<std::pair<float, uint32_t>> order;
  order.reserve(scan.size());
  for (size_t i = 0; i < usable.size(); ++i)
    if (usable[i]) order.emplace_back(normals.curvature[i], static_cast<uint32_t>(i));
  std::sort(order.begin(), order.end());
  const float cos_thr = static_cast<float>(std::cos(params.smoothness_deg * M_PI / 180.0));
  const float curv_thr = static_cast<float>(params.curvature_threshold);
  const auto& n = normals.normal;
  const std::vector<uint32_t> sizes = segmenters::GrowRegions(
      nb, order, [&](uint32_t p, uint32_t q) { return !(std::abs(n[q].dot(n[p])) < cos_thr); },
      [&](uint32_t q) { return normals.curvature[q] <= curv_thr; }, r.labels);
  for (uint32_t& l : r.labels)
    if (l > 0 && sizes[l] > static_cast<uint32_t>(params.max_segment_size)) l = 0;
  clock.Mark(r, "grow");
  segmenters::Finish(scan, static_cast<size_t>(params.min_segment_size), r);
  clock.Mark(r, "segment_stats");
  clock.Total(r);
  return r;
}

namespace segmenters {

Entry RegionGrowingEntry() {
  SegmenterInfo info;
  info.name = "region_growing";
  info.number = 2;
  info.summary = "smoothness-constrained region growing over k nearest neighbours";
  info.source = "001 sec. 2.2 (Rabbani et al. 2006); reference pcl::RegionGrowing";
  info.input_note = "any scan; normals on the grid for organised scans";
  return MakeEntry(
      info, RegionGrowingParamTable(),
      [](const Scan& s, const RegionGrowingParams& p) { return SegmentRegionGrowing(s, p); });
}

}  // namespace segmenters
}  // namespace stevedore
