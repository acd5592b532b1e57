#include "vision/detect/range_walk.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/normals/normals.hpp"

namespace stevedore {

Status RangeWalkParams::Validate() const {
  return CheckParams(RangeWalkParamTable(), *this, "range_walk.");
}

double RangeWalkResult::BiasAt(double x) const {
  const std::vector<double>& k = knot_log_amplitude;
  if (k.empty() || knot_bias_m.size() != k.size()) return 0.0;
  if (x <= k.front()) return knot_bias_m.front();
  if (x >= k.back()) return knot_bias_m.back();
  const size_t j = static_cast<size_t>(std::upper_bound(k.begin(), k.end(), x) - k.begin());
  const double t = (x - k[j - 1]) / (k[j] - k[j - 1]);
  return (1 - t) * knot_bias_m[j - 1] + t * knot_bias_m[j];
}

namespace {

constexpr float kNone = -1e30f;  // no amplitude: invalid, no intensity, or no echo strength

/// A point's place on the curve: knot `k` with weight 1 - t and knot k + 1 with weight t.
struct Weights {
  int k = 0;
  double t = 0;
};

Weights WeightsAt(const std::vector<double>& knots, double x) {
  if (x <= knots.front()) return {0, 0.0};
  if (x >= knots.back()) return {static_cast<int>(knots.size()) - 2, 1.0};
  const int j = static_cast<int>(std::upper_bound(knots.begin(), knots.end(), x) - knots.begin());
  return {j - 1, (x - knots[static_cast<size_t>(j - 1)]) /
                     (knots[static_cast<size_t>(j)] - knots[static_cast<size_t>(j - 1)])};
}

struct Pair {
  uint32_t i, j;
  float delta;  // range of i minus range of j [m]
};

/// Knots evenly spaced in log amplitude between the 1 % and 99 % quantiles of `sample` (every
/// 8th valid point): the edges that inform the curve lie between few, far apart amplitudes (board,
/// label, print, tape), not where most points are.
std::vector<double> Knots(std::vector<float> sample, int count) {
  std::vector<double> knots;
  if (sample.size() < 16) return knots;
  auto quantile = [&](size_t k) {
    std::nth_element(sample.begin(), sample.begin() + static_cast<std::ptrdiff_t>(k), sample.end());
    return static_cast<double>(sample[k]);
  };
  const double lo = quantile(sample.size() / 100), hi = quantile(sample.size() * 99 / 100);
  if (!(hi > lo + 1e-3)) return knots;
  for (int k = 0; k < count; ++k) knots.push_back(lo + (hi - lo) * k / (count - 1));
  return knots;
}

/// A straight run of `count` cells from `start` in steps of `step`: valid, of one amplitude
/// (within max_side_ratio) and lying on a line in range (RMS about it within
/// max_plateau_rms_m). Its range at each end and its slope per step.
struct Plateau {
  bool ok = false;
  float first = 0, last = 0, slope = 0, x = 0;
};

Plateau FitPlateau(const std::vector<float>& x,
                   const std::vector<float>& range,
                   long start,
                   long step,
                   int count,
                   const RangeWalkParams& p) {
  Plateau out;
  float xmin = 1e30f, xmax = -1e30f, sr = 0, sk = 0;
  for (int k = 0; k < count; ++k) {
    const size_t i = static_cast<size_t>(start + k * step);
    if (x[i] == kNone) return out;
    xmin = std::min(xmin, x[i]), xmax = std::max(xmax, x[i]);
    sr += range[i], sk += static_cast<float>(k);
  }
  if (xmax - xmin > static_cast<float>(std::log(p.max_side_ratio))) return out;
  const float mr = sr / static_cast<float>(count), mk = sk / static_cast<float>(count);
  float skk = 0, skr = 0;
  for (int k = 0; k < count; ++k) {
    const float dk = static_cast<float>(k) - mk;
    skk += dk * dk, skr += dk * (range[static_cast<size_t>(start + k * step)] - mr);
  }
  out.slope = skr / skk;
  float ss = 0;
  for (int k = 0; k < count; ++k) {
    const float e = range[static_cast<size_t>(start + k * step)] - mr -
                    out.slope * (static_cast<float>(k) - mk);
    ss += e * e;
  }
  if (ss / static_cast<float>(count) >
      static_cast<float>(p.max_plateau_rms_m * p.max_plateau_rms_m))
    return out;
  out.first = mr - out.slope * mk;
  out.last = mr + out.slope * (static_cast<float>(count - 1) - mk);
  out.x = 0.5f * (xmin + xmax);
  out.ok = true;
  return out;
}

/// Amplitude edges between two plateaus (FitPlateau) that continue one another: along the beams
/// of a profile and across profiles, the last cell of one plateau next to the first of the other,
/// their slopes within max_slope_change_m per cell, their amplitudes at least
/// min_amplitude_ratio apart. Delta is the range step at the edge with the slope taken out. This
/// is the signature of a reflectivity change on one flat surface; the rounded edge of a carton
/// changes the amplitude gradually over a curved profile and fails it.
std::vector<Pair> InformativePairs(const Scan& scan,
                                   const std::vector<float>& x,
                                   const std::vector<float>& range,
                                   const RangeWalkParams& p) {
  std::vector<Pair> pairs;
  const long rows = scan.rows(), cols = scan.cols();
  const int m = p.plateau_cells;
  const float min_dx = static_cast<float>(std::log(p.min_amplitude_ratio));
  const float max_step = static_cast<float>(p.max_pair_step_m);
  const float max_slope = static_cast<float>(p.max_slope_change_m);
  // a: the last cell of one run, b: the first of the other.
  auto try_edge = [&](long a, long b, long step, std::vector<Pair>& out) {
    if (x[static_cast<size_t>(a)] == kNone || x[static_cast<size_t>(b)] == kNone ||
        std::abs(x[static_cast<size_t>(a)] - x[static_cast<size_t>(b)]) < min_dx)
      return;
    const Plateau left = FitPlateau(x, range, a - (m - 1) * step, step, m, p);
    if (!left.ok) return;
    const Plateau right = FitPlateau(x, range, b, step, m, p);
    if (!right.ok || std::abs(left.slope - right.slope) > max_slope) return;
    const float slope = 0.5f * (left.slope + right.slope);
    const float delta = left.last - (right.first - slope);
    if (std::abs(delta) > max_step || std::abs(left.x - right.x) < min_dx) return;
    out.push_back({static_cast<uint32_t>(a), static_cast<uint32_t>(b), delta});
  };
  // Rows in blocks on all cores, each block's pairs in its own list, joined in block order:
  // the same pairs in the same order whatever the thread count.
  const size_t blocks = static_cast<size_t>(std::min<long>(rows, 64));
  std::vector<std::vector<Pair>> found(blocks);
  ParallelTasks(blocks, 0, [&](size_t b) {
    const long r0 = rows * static_cast<long>(b) / static_cast<long>(blocks);
    const long r1 = rows * static_cast<long>(b + 1) / static_cast<long>(blocks);
    for (long r = r0; r < r1; ++r) {
      for (long c = m - 1; c + m < cols; ++c) try_edge(r * cols + c, r * cols + c + 1, 1, found[b]);
      if (r >= m - 1 && r + m < rows)
        for (long c = 0; c < cols; ++c) try_edge(r * cols + c, (r + 1) * cols + c, cols, found[b]);
    }
  });
  for (const auto& f : found) pairs.insert(pairs.end(), f.begin(), f.end());
  return pairs;
}

/// Robust least squares (Huber, scale from the MAD) of delta = f(x_i) - f(x_j) over the
/// knots, with a small ridge for the constant f cannot see and a penalty on the curve's second
/// differences (weight 1e-3 per pair), so that knots no edge informs follow their
/// neighbours instead of swinging; then f(median amplitude) = 0.
std::vector<double> FitCurve(const std::vector<Pair>& pairs,
                             const std::vector<float>& x,
                             const std::vector<double>& knots,
                             double median_x) {
  const int K = static_cast<int>(knots.size());
  std::vector<Weights> wi(pairs.size()), wj(pairs.size());
  for (size_t k = 0; k < pairs.size(); ++k) {
    wi[k] = WeightsAt(knots, x[pairs[k].i]);
    wj[k] = WeightsAt(knots, x[pairs[k].j]);
  }
  Eigen::VectorXd f = Eigen::VectorXd::Zero(K);
  std::vector<double> residual(pairs.size());
  double scale = 0;  // robust sigma of the residuals, from the previous iteration
  for (int iteration = 0; iteration < 5; ++iteration) {
    Eigen::MatrixXd A = 1e-9 * Eigen::MatrixXd::Identity(K, K);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(K);
    for (size_t k = 0; k < pairs.size(); ++k) {
      // phi = weights(x_i) - weights(x_j): four entries at most.
      const int idx[4] = {wi[k].k, wi[k].k + 1, wj[k].k, wj[k].k + 1};
      const double val[4] = {1 - wi[k].t, wi[k].t, -(1 - wj[k].t), -wj[k].t};
      double model = 0;
      for (int a = 0; a < 4; ++a) model += val[a] * f[idx[a]];
      const double r = pairs[k].delta - model;
      const double w =
          iteration == 0 || std::abs(r) <= 1.5 * scale ? 1.0 : 1.5 * scale / std::abs(r);
      for (int a = 0; a < 4; ++a) {
        b[idx[a]] += w * pairs[k].delta * val[a];
        for (int c = 0; c < 4; ++c) A(idx[a], idx[c]) += w * val[a] * val[c];
      }
    }
    const double smooth = 1e-3 * static_cast<double>(pairs.size());
    for (int k = 1; k + 1 < K; ++k) {
      const int idx[3] = {k - 1, k, k + 1};
      const double val[3] = {1, -2, 1};
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) A(idx[a], idx[c]) += smooth * val[a] * val[c];
    }
    f = A.ldlt().solve(b);
    for (size_t k = 0; k < pairs.size(); ++k) {
      const double fi = (1 - wi[k].t) * f[wi[k].k] + wi[k].t * f[wi[k].k + 1];
      const double fj = (1 - wj[k].t) * f[wj[k].k] + wj[k].t * f[wj[k].k + 1];
      residual[k] = std::abs(pairs[k].delta - (fi - fj));
    }
    auto mid = residual.begin() + static_cast<std::ptrdiff_t>(residual.size() / 2);
    std::nth_element(residual.begin(), mid, residual.end());
    scale = std::max(1e-5, 1.4826 * *mid);
  }
  const Weights m = WeightsAt(knots, median_x);
  const double ref = (1 - m.t) * f[m.k] + m.t * f[m.k + 1];
  std::vector<double> out(static_cast<size_t>(K));
  for (int k = 0; k < K; ++k) out[static_cast<size_t>(k)] = f[k] - ref;
  return out;
}

}  // namespace

RangeWalkResult EstimateRangeWalk(const Scan& scan, const RangeWalkParams& params) {
  RangeWalkResult out;
  const auto t0 = std::chrono::steady_clock::now();
  auto done = [&]() {
    out.elapsed_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return out;
  };
  if (out.status = params.Validate(); !out.status.ok()) return done();
  if (!params.enabled || !scan.HasIntensity() || !scan.IsOrganised()) return done();
  // Per point: range from its viewpoint and log(RSSI x r^2).
  const size_t n = scan.size();
  std::vector<float> x(n, kNone), range(n, 0.0f);
  const size_t cols = static_cast<size_t>(scan.cols());
  ParallelBlocks(static_cast<size_t>(scan.rows()), 0, [&](size_t lo, size_t hi) {
    for (size_t row = lo; row < hi; ++row) {
      const Eigen::Vector3f viewpoint = ViewpointOf(scan, row * cols);  // one per profile
      for (size_t i = row * cols; i < (row + 1) * cols; ++i) {
        if (!scan.IsValid(i) || !(scan.intensity[i] > 0)) continue;
        const float r = ((*scan.points)[i].getVector3fMap() - viewpoint).norm();
        if (!(r > 0)) continue;
        range[i] = r;
        x[i] = std::log(scan.intensity[i] * r * r);
      }
    }
  });
  std::vector<float> sample;
  for (size_t i = 0; i < n; i += 8)
    if (x[i] != kNone) sample.push_back(x[i]);
  out.knot_log_amplitude = Knots(sample, params.knots);
  if (out.knot_log_amplitude.size() < 2) return done();
  const std::vector<Pair> pairs = InformativePairs(scan, x, range, params);
  out.pairs = pairs.size();
  if (pairs.size() < static_cast<size_t>(params.min_pairs)) {
    out.knot_log_amplitude.clear();  // no estimate
    return done();
  }
  auto mid = sample.begin() + static_cast<std::ptrdiff_t>(sample.size() / 2);
  std::nth_element(sample.begin(), mid, sample.end());
  out.knot_bias_m = FitCurve(pairs, x, out.knot_log_amplitude, *mid);
  double largest = 0;
  for (double& b : out.knot_bias_m) {
    b = std::clamp(b, -params.max_bias_m, params.max_bias_m);
    largest = std::max(largest, std::abs(b));
  }
  out.applied = largest >= params.min_bias_m;
  return done();
}

Scan CompensateRangeWalk(const Scan& scan, const RangeWalkResult& walk) {
  Scan out = scan;  // shares the points until they are copied here
  if (!walk.applied) return out;
  out.points = std::make_shared<Scan::Cloud>(*scan.points);
  CompensateRangeWalkInPlace(out, walk);
  return out;
}

void CompensateRangeWalkInPlace(Scan& scan, const RangeWalkResult& walk) {
  if (!walk.applied) return;
  const size_t cols = static_cast<size_t>(scan.cols());
  ParallelBlocks(static_cast<size_t>(scan.rows()), 0, [&](size_t lo, size_t hi) {
    for (size_t row = lo; row < hi; ++row) {
      const Eigen::Vector3f vp = ViewpointOf(scan, row * cols);  // one per profile
      for (size_t i = row * cols; i < (row + 1) * cols; ++i) {
        if (!scan.IsValid(i) || !(scan.intensity[i] > 0)) continue;
        auto& q = (*scan.points)[i];
        const Eigen::Vector3f d = q.getVector3fMap() - vp;
        const float r = d.norm();
        if (!(r > 0)) continue;
        const double bias = walk.BiasAt(std::log(scan.intensity[i] * r * r));
        q.getVector3fMap() = vp + d * static_cast<float>(1.0 - bias / r);
      }
    }
  });
}

}  // namespace stevedore
