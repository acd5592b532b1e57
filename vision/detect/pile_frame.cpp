#include "vision/detect/pile_frame.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"

namespace stevedore {

Status PileFrameParams::Validate() const {
  return CheckParams(PileFrameParamTable(), *this, "pile.");
}

namespace {

Eigen::Isometry3d FrameFrom(const Eigen::Vector3d& origin,
                            const Eigen::Vector3d& x,
                            const Eigen::Vector3d& z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d zz = z.normalized();
  const Eigen::Vector3d xx = (x - x.dot(zz) * zz).normalized();
  T.linear().col(0) = xx;
  T.linear().col(1) = zz.cross(xx);
  T.linear().col(2) = zz;
  T.translation() = origin;
  return T;
}

}  // namespace

PileFrame FindPileFrame(const Scan& scan, const Normals& normals, const PileFrameParams& params) {
  if (Status s = params.Validate(); !s.ok()) return Failed<PileFrame>(s);
  if (normals.normal.size() != scan.size())
    return Failed<PileFrame>(InvalidArgument("pile frame: normals do not belong to this scan"));
  const auto t0 = std::chrono::steady_clock::now();
  PileFrame out;

  if (params.method == PileFrameParams::Method::kThreePoints) {
    const auto& P = params.three_points;
    const Eigen::Vector3d a = P[1] - P[0], b = P[2] - P[0];
    Eigen::Vector3d z = a.cross(b);
    if (!(z.norm() > 1e-9 * a.norm() * b.norm()) || !(a.norm() > 0))
      return Failed<PileFrame>(
          InvalidArgument("pile_frame.three_points are collinear or coincide"));
    z.normalize();
    const Eigen::Vector3d c = (P[0] + P[1] + P[2]) / 3;
    if (z.dot(-c) < 0) z = -z;  // towards the sensor at the origin
    out.T_sensor_pile = FrameFrom(c, a, z);
    out.face.normal = z;
    out.face.d = -z.dot(c);
    out.status = {};
    return out;
  }

  // Candidates: points whose normal faces the sensor, from an even subsample of at most
  // 32 x max_samples points (~130 k by default): eval --scene all --seeds 3 gave the same
  // F1 table with it as with all facing points; the stage took 36 ms on a 1 M-point scan with all
  // of them, 15 ms on 1.1 M points with the subsample (bench_detect).
  std::vector<uint32_t> candidates;
  const size_t candidate_stride =
      std::max<size_t>(1, scan.size() / (32 * static_cast<size_t>(params.max_samples)));
  for (size_t i = 0; i < scan.size(); i += candidate_stride) {
    const Eigen::Vector3f& n = normals.normal[i];
    if (!std::isfinite(n.x())) continue;
    const Eigen::Vector3f p = (*scan.points)[i].getVector3fMap();
    const Eigen::Vector3f to_sensor = (ViewpointOf(scan, i) - p).normalized();
    if (n.dot(to_sensor) >= params.min_facing) candidates.push_back(static_cast<uint32_t>(i));
  }
  if (candidates.size() < 100)
    return Failed<PileFrame>(FailedPrecondition("no pile face: only " +
                                                std::to_string(candidates.size()) +
                                                " points face the sensor (need >= 100)"));
  std::mt19937_64 rng(params.seed);
  std::vector<uint32_t> sample = candidates;
  if (sample.size() > static_cast<size_t>(params.max_samples)) {
    std::shuffle(sample.begin(), sample.end(), rng);
    sample.resize(static_cast<size_t>(params.max_samples));
    std::sort(sample.begin(), sample.end());
  }
  auto point = [&](uint32_t i) { return (*scan.points)[i].getVector3fMap().cast<double>(); };
  auto normal = [&](uint32_t i) { return normals.normal[i].cast<double>(); };

  // The trials' point triples are drawn first, in the order one loop would draw them, and
  // the trials then run on all cores over the sample copied out once; the earliest trial with
  // the most inliers wins, as in one loop.
  std::uniform_int_distribution<size_t> pick(0, sample.size() - 1);
  struct Trial {
    uint32_t a, b, c;
  };
  std::vector<Trial> trials(static_cast<size_t>(params.ransac_iterations));
  for (Trial& tr : trials) {
    tr.a = sample[pick(rng)];
    tr.b = sample[pick(rng)];
    tr.c = sample[pick(rng)];
  }
  std::vector<Eigen::Vector3d> sample_points, sample_normals;
  sample_points.reserve(sample.size()), sample_normals.reserve(sample.size());
  for (uint32_t i : sample) sample_points.push_back(point(i)), sample_normals.push_back(normal(i));
  std::vector<size_t> counts(trials.size(), 0);
  std::vector<Plane> planes(trials.size());
  ParallelBlocks(trials.size(), 0, [&](size_t lo, size_t hi) {
    for (size_t it = lo; it < hi; ++it) {
      const Eigen::Vector3d a = point(trials[it].a), b = point(trials[it].b),
                            c = point(trials[it].c);
      Eigen::Vector3d n = (b - a).cross(c - a);
      if (n.norm() < 1e-9) continue;
      n.normalize();
      if (n.dot(-a) < 0) n = -n;
      const double d = -n.dot(a);
      size_t count = 0;
      for (size_t k = 0; k < sample_points.size(); ++k)
        if (std::abs(n.dot(sample_points[k]) + d) < params.inlier_distance_m &&
            sample_normals[k].dot(n) > 0.9)
          ++count;
      counts[it] = count, planes[it] = {n, d};
    }
  });
  Plane best;
  size_t best_count = 0;
  for (size_t it = 0; it < trials.size(); ++it)
    if (counts[it] > best_count) best_count = counts[it], best = planes[it];
  if (best_count < 50)
    return Failed<PileFrame>(FailedPrecondition("no pile face: no plane holds 50 facing points"));

  // Refine on all candidates within the threshold, twice (the second pass with the better plane).
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<Eigen::Vector3d> inliers;
    for (uint32_t i : candidates) {
      const Eigen::Vector3d p = point(i);
      if (std::abs(best.Distance(p)) < params.inlier_distance_m && normal(i).dot(best.normal) > 0.9)
        inliers.push_back(p);
    }
    auto plane = FitPlane(inliers);
    if (!plane)
      return Failed<PileFrame>(FailedPrecondition("no pile face: the face inliers are degenerate"));
    if (plane->normal.dot(-inliers.front()) < 0)
      plane->normal = -plane->normal, plane->d = -plane->d;
    best = *plane;
    out.inliers = inliers.size();
    if (pass == 1) {
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (const auto& p : inliers) centroid += p;
      centroid /= static_cast<double>(inliers.size());
      out.T_sensor_pile.translation() = centroid - best.Distance(centroid) * best.normal;
    }
  }
  out.face = best;
  const Eigen::Vector3d f = best.normal;

  // Axes: normals of surfaces perpendicular to the face (floor, walls, roof, carton tops and
  // sides) projected on the face cluster at four directions 90 deg apart. Fold angles by 4.
  const Eigen::Vector3d sensor_up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d e1 = sensor_up.cross(f);
  if (e1.norm() < 1e-6) e1 = Eigen::Vector3d::UnitX().cross(f);
  e1.normalize();
  const Eigen::Vector3d e2 = f.cross(e1);
  constexpr int kBins = 180;  // 0.5 deg bins over the folded 90 deg
  std::vector<double> hist(kBins, 0.0);
  std::vector<double> angles;
  const size_t stride =
      std::max<size_t>(1, scan.size() / (4 * static_cast<size_t>(params.max_samples)));
  for (size_t i = 0; i < scan.size(); i += stride) {
    const Eigen::Vector3f& nf = normals.normal[i];
    if (!std::isfinite(nf.x())) continue;
    const Eigen::Vector3d n = nf.cast<double>();
    if (std::abs(n.dot(f)) > params.perpendicular_max_cos) continue;
    const Eigen::Vector3d m = n - n.dot(f) * f;
    double a = std::atan2(m.dot(e2), m.dot(e1));  // (-pi, pi]
    a = std::fmod(a + 4 * M_PI, M_PI / 2);        // folded [0, pi/2)
    angles.push_back(a);
    hist[static_cast<size_t>(std::min<int>(kBins - 1, static_cast<int>(a / (M_PI / 2) * kBins)))] +=
        1;
  }
  out.axis_votes = static_cast<int>(angles.size());
  Eigen::Vector3d up;
  if (out.axis_votes >= params.min_axis_votes) {
    // Smooth circularly, take the peak, refine by the circular mean of nearby votes.
    int peak = 0;
    double peak_val = -1;
    for (int b = 0; b < kBins; ++b) {
      double v = 0;
      for (int k = -3; k <= 3; ++k) v += hist[static_cast<size_t>((b + k + kBins) % kBins)];
      if (v > peak_val) peak_val = v, peak = b;
    }
    const double peak_angle = (peak + 0.5) * (M_PI / 2) / kBins;
    double sc = 0, ss = 0;
    for (double a : angles) {
      double diff = std::remainder(a - peak_angle, M_PI / 2);
      if (std::abs(diff) < 3.0 * M_PI / 180) sc += std::cos(4 * a), ss += std::sin(4 * a);
    }
    const double axis = std::atan2(ss, sc) / 4;
    const Eigen::Vector3d a1 = std::cos(axis) * e1 + std::sin(axis) * e2;
    const Eigen::Vector3d a2 = f.cross(a1);
    // The sensor is mounted upright (its z within 45 deg of up): "up" is the candidate
    // direction closest to it.
    up = std::abs(a1.dot(sensor_up)) > std::abs(a2.dot(sensor_up)) ? a1 : a2;
    if (up.dot(sensor_up) < 0) up = -up;
    out.axes_from_container = true;
  } else {
    up = sensor_up - sensor_up.dot(f) * f;
    if (up.norm() < 1e-6)
      return Failed<PileFrame>(FailedPrecondition("pile face is horizontal: no up direction"));
    up.normalize();
  }
  const Eigen::Vector3d x = up.cross(f);  // right as the sensor sees it (x cross up = f)
  out.T_sensor_pile = FrameFrom(out.T_sensor_pile.translation(), x, f);
  out.status = {};
  out.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace stevedore
