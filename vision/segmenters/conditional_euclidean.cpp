#include "vision/segmenters/conditional_euclidean.hpp"

#include <cmath>

#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

/// 001 eq. (3): the axis of the largest |component|; -1 without a normal.
int DominantAxis(const Eigen::Vector3f& n) {
  if (!std::isfinite(n.x())) return -1;
  const Eigen::Vector3f a = n.cwiseAbs();
  return a.x() >= a.y() ? (a.x() >= a.z() ? 0 : 2) : (a.y() >= a.z() ? 1 : 2);
}

}  // namespace

const ParamTable<ConditionalEuclideanParams>& ConditionalEuclideanParamTable() {
  using P = ConditionalEuclideanParams;
  static const ParamTable<P> table = {
      Row("radius_m", &P::radius_m, "m", OpenClosed(0, 0.025), "[Paper001] sec. 3.1",
          "Cluster tolerance (about 30 neighbours on the paper's data); at most 2.5 cm, 8 point "
          "spacings at 2 m: the radius graph holds every point within it (2.4 x the memory of "
          "the default)."),
      Row("min_cluster_size", &P::min_cluster_size, "points", AtLeast(1), "[Paper001] sec. 3.1",
          "Smaller clusters are dropped."),
      Row("max_cluster_size", &P::max_cluster_size, "points", AtLeast(1), "[Paper001] sec. 3.1",
          "Larger clusters are dropped; >= min_cluster_size."),
      segmenters::NormalRadiusRow<P>(),
      segmenters::ThreadsRow<P>(),
  };
  return table;
}

Status ConditionalEuclideanParams::Validate() const {
  if (Status s = CheckParams(ConditionalEuclideanParamTable(), *this, "conditional_euclidean.");
      !s.ok())
    return s;
  if (max_cluster_size < min_cluster_size)
    return OutOfRange(
        "conditional_euclidean.max_cluster_size = " + std::to_string(max_cluster_size) +
        ", must be >= min_cluster_size (" + std::to_string(min_cluster_size) + ")");
  return {};
}

PlaneSegmentation SegmentConditionalEuclidean(const Scan& scan,
                                              const ConditionalEuclideanParams& params) {
  PlaneSegmentation r;
  segmenters::StageClock clock;
  if (!segmenters::Open(scan, params, "conditional_euclidean", false, r, clock)) return r;
  auto normals = segmenters::SegmenterNormals(scan, params.normal_radius_m, params.threads);
  if (!normals.status.ok()) {
    r.status = normals.status;
    return r;
  }
  clock.Mark(r, "normals");
  std::vector<int8_t> axis(scan.size(), -1);
  std::vector<uint8_t> usable = segmenters::ValidMask(scan);
  for (size_t i = 0; i < scan.size(); ++i) {
    if (usable[i]) axis[i] = static_cast<int8_t>(DominantAxis(normals.normal[i]));
    if (axis[i] < 0) usable[i] = 0;
  }
  const segmenters::Neighbours nb =
      segmenters::WithinRadius(scan, usable, params.radius_m, 0, params.threads);
  clock.Mark(r, "neighbours");
  segmenters::UnionFind uf(scan.size());
  for (size_t i = 0; i < scan.size(); ++i)
    for (const uint32_t* j = nb.begin(i); j != nb.end(i); ++j)
      if (*j > i && axis[*j] == axis[i]) uf.Union(static_cast<uint32_t>(i), *j);
  for (size_t i = 0; i < scan.size(); ++i) {
    if (!usable[i]) continue;
    const uint32_t root = uf.Find(static_cast<uint32_t>(i));
    if (uf.Size(root) <= static_cast<uint32_t>(params.max_cluster_size)) r.labels[i] = root + 1;
  }
  clock.Mark(r, "cluster");
  segmenters::Finish(scan, static_cast<size_t>(params.min_cluster_size), r);
  clock.Mark(r, "segment_stats");
  clock.Total(r);
  return r;
}

namespace segmenters {

Entry ConditionalEuclideanEntry() {
  SegmenterInfo info;
  info.name = "conditional_euclidean";
  info.number = 3;
  info.summary = "conditional Euclidean clustering with 001's dominant-normal-axis condition";
  info.source = "001 sec. 2.3, eq. (3); reference pcl::ConditionalEuclideanClustering";
  info.input_note = "any scan; planes not parallel to a sensor axis split where the axis flips";
  return MakeEntry(info, ConditionalEuclideanParamTable(),
                   [](const Scan& s, const ConditionalEuclideanParams& p) {
                     return SegmentConditionalEuclidean(s, p);
                   });
}

}  // namespace segmenters
}  // namespace stevedore
