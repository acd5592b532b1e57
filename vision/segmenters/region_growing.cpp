#include "vision/segmenters/region_growing.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

using segmenters::AtLeast;
using segmenters::Closed;
using segmenters::OpenClosed;
using segmenters::Positive;

const segmenters::FieldTable<RegionGrowingParams>& Fields() {
  static const segmenters::FieldTable<RegionGrowingParams> table = {
      {"neighbours", &RegionGrowingParams::neighbours, Closed(2, 1000),
       "k nearest incl. the point (001 / PCL tutorial: 30)"},
      {"smoothness_deg", &RegionGrowingParams::smoothness_deg, OpenClosed(0, 90),
       "max angle between neighbouring normals [deg] (001: 3)"},
      {"curvature_threshold", &RegionGrowingParams::curvature_threshold, Positive(),
       "points below this curvature grow further (001: 1)"},
      {"min_segment_size", &RegionGrowingParams::min_segment_size, AtLeast(1),
       "smaller regions dropped [points] (PCL tutorial: 50)"},
      {"max_segment_size", &RegionGrowingParams::max_segment_size, AtLeast(1),
       "larger regions dropped [points] (PCL tutorial: 1e6)"},
      {"normal_radius_m", &RegionGrowingParams::normal_radius_m, OpenClosed(0, 0.5),
       "normal support radius [m] (thesis 4.1.3: 0.02)"},
      {"max_neighbour_distance_m", &RegionGrowingParams::max_neighbour_distance_m, AtLeast(0),
       "ignore k-NN farther than this [m]; 0 = no limit (PCL)"},
      {"threads", &RegionGrowingParams::threads, AtLeast(0), "0 = all cores"},
  };
  return table;
}

}  // namespace

Status RegionGrowingParams::Validate() const {
  if (Status s = segmenters::ValidateFields(Fields(), *this, "region_growing"); !s.ok()) return s;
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
  uint32_t label = 0;
  std::vector<uint32_t> sizes(1, 0);
  std::deque<uint32_t> seeds;
  for (const auto& [curv, start] : order) {
    if (r.labels[start] != 0) continue;
    ++label;
    r.labels[start] = label;
    uint32_t count = 1;
    seeds.assign(1, start);
    while (!seeds.empty()) {
      const uint32_t cur = seeds.front();
      seeds.pop_front();
      for (const uint32_t* it = nb.begin(cur); it != nb.end(cur); ++it) {
        const uint32_t q = *it;
        if (r.labels[q] != 0) continue;
        if (std::abs(n[q].dot(n[cur])) < cos_thr) continue;
        r.labels[q] = label;
        ++count;
        if (normals.curvature[q] <= curv_thr) seeds.push_back(q);
      }
    }
    sizes.push_back(count);
  }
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
  return MakeEntry(info, Fields(), [](const Scan& s, const RegionGrowingParams& p) {
    return SegmentRegionGrowing(s, p);
  });
}

}  // namespace segmenters
}  // namespace stevedore
