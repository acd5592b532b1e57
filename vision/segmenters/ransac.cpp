#include "vision/segmenters/ransac.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/parallel.hpp"
#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

struct Soa {
  std::vector<float> x, y, z;
  void Reserve(size_t n) { x.reserve(n), y.reserve(n), z.reserve(n); }
  void Push(const pcl::PointXYZ& p) { x.push_back(p.x), y.push_back(p.y), z.push_back(p.z); }
  size_t size() const { return x.size(); }
};

size_t CountInliers(const Soa& s, const Eigen::Vector4f& m, float thr) {
  size_t n = 0;
  const float a = m[0], b = m[1], c = m[2], d = m[3];
  for (size_t i = 0; i < s.size(); ++i)
    n += std::abs(a * s.x[i] + b * s.y[i] + c * s.z[i] + d) < thr;
  return n;
}

bool PlaneThrough(const Eigen::Vector3f& p0,
                  const Eigen::Vector3f& p1,
                  const Eigen::Vector3f& p2,
                  Eigen::Vector4f& m) {
  const Eigen::Vector3f n = (p1 - p0).cross(p2 - p0);
  const float len = n.norm();
  // Degenerate (collinear or repeated) samples, as PCL's isSampleGood rejects them.
  if (!(len > 1e-12f * std::max(1.0f, (p1 - p0).squaredNorm() + (p2 - p0).squaredNorm())))
    return false;
  m.head<3>() = n / len;
  m[3] = -m.head<3>().dot(p0);
  return true;
}

}  // namespace

const ParamTable<RansacParams>& RansacParamTable() {
  using P = RansacParams;
  static const ParamTable<P> table = {
      Row("distance_threshold", &P::distance_threshold, "m", Positive(), "[Paper001] sec. 3.1",
          "Inlier distance to the plane; 0.03 m for noisy laser data."),
      Row("max_iterations", &P::max_iterations, "", Closed(1, 10000), "ours",
          "Hypotheses per plane at most; 10000 covers the adaptive count (probability 0.99) of a "
          "plane holding 8 % of the points. Cost: see Validate()."),
      Row("probability", &P::probability, "", Open(0, 1), "PCL",
          "Adaptive stop: chance that one hypothesis was drawn from inliers only."),
      Row("min_inliers", &P::min_inliers, "points", AtLeast(3), "ours",
          "A best plane with fewer inliers ends the search and is not kept."),
      Row("min_remaining_fraction", &P::min_remaining_fraction, "", ClosedOpen(0, 1), "ours",
          "Stop when fewer than this share of the valid points is left (PCL's tutorial: 0.3, "
          "which stops before the carton faces)."),
      Row("max_planes", &P::max_planes, "", Closed(1, 200), "ours",
          "At most this many planes; a container face shows fewer than 100 carton faces and "
          "walls, and each plane costs a pass over the remaining points."),
      Row("score_sample", &P::score_sample, "points", Closed(100, 1000000), "ours",
          "Hypotheses are scored on this many random remaining points (all of them if fewer); "
          "PCL scores on all."),
      BoolRow("refit", &P::refit, "PCL",
              "Least-squares refit on the inliers, then select the inliers again."),
      Row("seed", &P::seed, "", AtLeast(0), "ours",
          "Random seed; results are deterministic per seed."),
  };
  return table;
}

// The cost of a run is at most max_planes searches of max_iterations hypotheses, each scored
// on score_sample points. Their product is bounded by the defaults' (100 x 1000 x 20000), about
// a second on a full LMS4000 sweep (docs/segmenters.md, "Cost bounds").
constexpr double kMaxScoredPoints = 2e9;

Status RansacParams::Validate() const {
  if (Status s = CheckParams(RansacParamTable(), *this, "ransac."); !s.ok()) return s;
  const double scored = static_cast<double>(max_planes) * max_iterations * score_sample;
  if (scored > kMaxScoredPoints)
    return OutOfRange("ransac.max_iterations = " + std::to_string(max_iterations) +
                      " with max_planes = " + std::to_string(max_planes) + " and score_sample = " +
                      std::to_string(score_sample) + " scores " + FormatParamBound(scored) +
                      " points, must be <= " + FormatParamBound(kMaxScoredPoints));
  return {};
}

PlaneSegmentation SegmentRansac(const Scan& scan, const RansacParams& params) {
  PlaneSegmentation r;
  r.method = "ransac";
  if (Status s = params.Validate(); !s.ok()) {
    r.status = s;
    return r;
  }
  segmenters::StageClock clock;
  if (Status s = segmenters::Begin(scan, "ransac", false, r); !s.ok()) return r;
  clock.Mark(r, "prepare");
  const auto& pts = scan.points->points;
  std::vector<uint32_t> remaining;
  remaining.reserve(scan.size());
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) remaining.push_back(static_cast<uint32_t>(i));
  const size_t stop_below = std::max<size_t>(
      3, static_cast<size_t>(std::ceil(params.min_remaining_fraction * remaining.size())));
  std::mt19937 rng(static_cast<uint32_t>(params.seed));
  const float thr = static_cast<float>(params.distance_threshold);
  uint32_t label = 0;
  double hypothesis_ms = 0, select_ms = 0;
  while (remaining.size() >= stop_below && static_cast<int>(label) < params.max_planes &&
         remaining.size() >= static_cast<size_t>(params.min_inliers)) {
    const auto t0 = std::chrono::steady_clock::now();
    // Scoring subset: a uniform sample without replacement (partial Fisher-Yates).
    std::vector<uint32_t> pool = remaining;
    const size_t m = params.score_sample > 0
                         ? std::min(pool.size(), static_cast<size_t>(params.score_sample))
                         : pool.size();
    if (m < pool.size())
      for (size_t k = 0; k < m; ++k) {
        std::uniform_int_distribution<size_t> pick(k, pool.size() - 1);
        std::swap(pool[k], pool[pick(rng)]);
      }
    Soa sample;
    sample.Reserve(m);
    for (size_t k = 0; k < m; ++k) sample.Push(pts[pool[k]]);
    std::uniform_int_distribution<size_t> pick(0, m - 1);
    Eigen::Vector4f best = Eigen::Vector4f::Zero();
    size_t best_count = 0;
    double needed = params.max_iterations;
    const double log_fail = std::log(1.0 - params.probability);
    for (int it = 0; it < params.max_iterations && it < needed; ++it) {
      const size_t a = pick(rng), b = pick(rng), c = pick(rng);
      if (a == b || a == c || b == c) continue;
      Eigen::Vector4f model;
      if (!PlaneThrough({sample.x[a], sample.y[a], sample.z[a]},
                        {sample.x[b], sample.y[b], sample.z[b]},
                        {sample.x[c], sample.y[c], sample.z[c]}, model))
        continue;
      const size_t count = CountInliers(sample, model, thr);
      if (count > best_count) {
        best_count = count;
        best = model;
        const double w = static_cast<double>(count) / static_cast<double>(m);
        const double p_good = w * w * w;
        needed = p_good >= 1.0 ? 0
                 : p_good <= 0 ? params.max_iterations
                               : log_fail / std::log1p(-p_good);
      }
    }
    const auto t1 = std::chrono::steady_clock::now();
    hypothesis_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    if (best_count < 3) break;
    // Inliers among all remaining points, optionally after a least-squares refit.
    auto select = [&](const Eigen::Vector4f& model) {
      std::vector<uint32_t> in;
      for (uint32_t i : remaining) {
        const auto& p = pts[i];
        if (std::abs(model[0] * p.x + model[1] * p.y + model[2] * p.z + model[3]) < thr)
          in.push_back(i);
      }
      return in;
    };
    std::vector<uint32_t> inliers = select(best);
    if (params.refit && inliers.size() >= 3) {
      Plane plane;
      double rmse = 0;
      Eigen::Vector3d centroid;
      if (segmenters::FitSegmentPlane(scan, inliers, plane, rmse, centroid)) {
        Eigen::Vector4f refined;
        refined << plane.normal.cast<float>(), static_cast<float>(plane.d);
        inliers = select(refined);
      }
    }
    select_ms +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
    if (inliers.size() < static_cast<size_t>(params.min_inliers)) break;
    ++label;
    for (uint32_t i : inliers) r.labels[i] = label;
    std::vector<uint32_t> rest;
    rest.reserve(remaining.size() - inliers.size());
    for (uint32_t i : remaining)
      if (r.labels[i] == 0) rest.push_back(i);
    remaining.swap(rest);
  }
  r.timing_ms.push_back({"hypotheses", hypothesis_ms});
  r.timing_ms.push_back({"inliers", select_ms});
  clock.Skip();
  segmenters::Finish(scan, 1, r);
  clock.Mark(r, "segment_stats");
  clock.Total(r);
  return r;
}

namespace segmenters {

Entry RansacEntry() {
  SegmenterInfo info;
  info.name = "ransac";
  info.number = 1;
  info.summary = "iterative multi-plane RANSAC: best plane, remove its inliers, repeat";
  info.source = "001 sec. 2.1 (Fischler & Bolles 1981); reference pcl::SACSegmentation";
  info.input_note = "any scan; no normals; coplanar surfaces far apart share a segment";
  return MakeEntry(info, RansacParamTable(),
                   [](const Scan& s, const RansacParams& p) { return SegmentRansac(s, p); });
}

}  // namespace segmenters
}  // namespace stevedore
