#include "vision/segmenters/segment_growing.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <deque>

#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

/// Largest eigenvector of sum n n^T: the direction most normals are parallel to (sign-free).
Eigen::Vector3f DominantDirection(const std::vector<Eigen::Vector3f>& normals) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (const auto& n : normals)
    if (std::isfinite(n.x())) s += (n.cast<double>() * n.cast<double>().transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s);
  return es.eigenvectors().col(2).cast<float>().normalized();
}

}  // namespace

const ParamTable<SegmentGrowingParams>& SegmentGrowingParamTable() {
  using P = SegmentGrowingParams;
  static const ParamTable<P> table = {
      Row("neighbours", &P::neighbours, "points", Closed(1, 100), "[Thesis] 4.1.4",
          "k nearest neighbours; at most 100 as region_growing's."),
      Row("znormal_threshold", &P::znormal_threshold, "", Open(0, 1), "[Thesis] 4.1.4",
          "z-normal below = edge, at or above = surface."),
      Row("similarity", &P::similarity, "", OpenClosed(0, 1), "ours",
          "A candidate joins when |z-normal - segment mean| is at most this ([Thesis]: \"close "
          "to the average\", no value)."),
      Row("axis", &P::axis, "", Closed(-1, 2), "ours",
          "z-normal axis: -1 = the dominant normal direction (the pile face), 0/1/2 = sensor "
          "x/y/z."),
      Row("min_segment_size", &P::min_segment_size, "points", AtLeast(1), "ours",
          "Smaller segments are dissolved before the majority filter ([Thesis]: none given)."),
      BoolRow("majority_filter", &P::majority_filter, "[Thesis] 4.1.4",
              "Label leftover points by the majority around them."),
      Row("majority_radius_m", &P::majority_radius_m, "m", OpenClosed(0, 0.2), "[Thesis] 4.1.4",
          "Majority filter radius (1 m in the thesis' 10x scaled coordinates); at most 0.2 m, "
          "the smallest carton face: every point within it is read."),
      segmenters::NormalRadiusRow<P>(),
      segmenters::ThreadsRow<P>(),
  };
  return table;
}

Status SegmentGrowingParams::Validate() const {
  return CheckParams(SegmentGrowingParamTable(), *this, "segment_growing.");
}

PlaneSegmentation SegmentSegmentGrowing(const Scan& scan, const SegmentGrowingParams& params) {
  PlaneSegmentation r;
  segmenters::StageClock clock;
  if (!segmenters::Open(scan, params, "segment_growing", false, r, clock)) return r;
  auto normals = segmenters::SegmenterNormals(scan, params.normal_radius_m, params.threads);
  if (!normals.status.ok()) {
    r.status = normals.status;
    return r;
  }
  clock.Mark(r, "normals");
  const Eigen::Vector3f axis =
      params.axis < 0 ? DominantDirection(normals.normal) : Eigen::Vector3f::Unit(params.axis);
  // z-normal: |n . axis| (the thesis orients normals to the positive axis); NaN where no normal.
  std::vector<float> z(scan.size(), std::numeric_limits<float>::quiet_NaN());
  for (size_t i = 0; i < scan.size(); ++i)
    if (std::isfinite(normals.normal[i].x())) z[i] = std::abs(normals.normal[i].dot(axis));
  const std::vector<uint8_t> valid = segmenters::ValidMask(scan);
  const segmenters::Neighbours nb =
      segmenters::KNearest(scan, valid, params.neighbours, 0, params.threads);
  clock.Mark(r, "neighbours");

  const float thr = static_cast<float>(params.znormal_threshold);
  const float tol = static_cast<float>(params.similarity);
  std::vector<std::pair<float, uint32_t>> seeds;
  for (size_t i = 0; i < scan.size(); ++i)
    if (z[i] >= thr) seeds.emplace_back(-z[i], static_cast<uint32_t>(i));
  std::sort(seeds.begin(), seeds.end());  // most surface-like first
  uint32_t label = 0;
  std::deque<uint32_t> front;
  for (const auto& [neg_z, start] : seeds) {
    if (r.labels[start] != 0) continue;
    ++label;
    r.labels[start] = label;
    double sum = z[start];
    size_t count = 1;
    front.assign(1, start);
    while (!front.empty()) {
      const uint32_t cur = front.front();
      front.pop_front();
      for (const uint32_t* it = nb.begin(cur); it != nb.end(cur); ++it) {
        const uint32_t q = *it;
        if (r.labels[q] != 0 || !(z[q] >= thr)) continue;
        if (std::abs(z[q] - static_cast<float>(sum / static_cast<double>(count))) > tol) continue;
        r.labels[q] = label;
        sum += z[q];
        ++count;
        front.push_back(q);
      }
    }
  }
  clock.Mark(r, "grow");
  // Dissolve small segments, then the majority filter (thesis 4.1.4).
  std::vector<uint32_t> sizes(static_cast<size_t>(label) + 1, 0);
  for (uint32_t l : r.labels) ++sizes[l];
  for (uint32_t& l : r.labels)
    if (l > 0 && sizes[l] < static_cast<uint32_t>(params.min_segment_size)) l = 0;
  if (params.majority_filter) {
    segmenters::MajorityFill(scan, valid, params.majority_radius_m, r.labels);
    clock.Mark(r, "majority_filter");
  }
  segmenters::Finish(scan, 1, r);
  clock.Mark(r, "segment_stats");
  clock.Total(r);
  return r;
}

namespace segmenters {

Entry SegmentGrowingEntry() {
  SegmenterInfo info;
  info.name = "segment_growing";
  info.number = 9;
  info.summary = "the thesis's z-normal segment growing over k-NN, then a majority filter";
  info.source = "002 (thesis) sec. 4.1.4";
  info.input_note =
      "any scan; segments only surfaces facing along the axis (carton fronts), others stay "
      "unlabelled or join a neighbour through the majority filter";
  return MakeEntry(
      info, SegmentGrowingParamTable(),
      [](const Scan& s, const SegmentGrowingParams& p) { return SegmentSegmentGrowing(s, p); });
}

}  // namespace segmenters
}  // namespace stevedore
