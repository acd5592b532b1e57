#include "vision/segmenters/grg.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <queue>

#include "core/parallel.hpp"
#include "vision/normals/normals.hpp"
#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr size_t kMaxMaskPoints = 320;

/// One frame of the search mask (Fig. 2): cell offsets at Chebyshev distance `d`, every
/// `step`-th along the frame, in angular order.
struct Frame {
  int d = 0;
  std::vector<std::pair<int, int>> cells;  ///< (dr, dc)
};

std::vector<Frame> BuildMask(const GrgParams& p) {
  std::vector<Frame> mask;
  for (int d = p.mask_frame_step; d <= p.mask_radius; d += p.mask_frame_step) {
    std::vector<std::pair<int, int>> ring;
    for (int dr = -d; dr <= d; ++dr)
      for (int dc = -d; dc <= d; ++dc)
        if (std::max(std::abs(dr), std::abs(dc)) == d) ring.emplace_back(dr, dc);
    std::sort(ring.begin(), ring.end(), [](const auto& a, const auto& b) {
      return std::atan2(a.first, a.second) < std::atan2(b.first, b.second);
    });
    Frame f;
    f.d = d;
    for (size_t k = 0; k < ring.size(); k += static_cast<size_t>(p.mask_point_step))
      f.cells.push_back(ring[k]);
    mask.push_back(std::move(f));
  }
  return mask;
}

class Grid {
 public:
  Grid(const Scan& scan, const std::vector<uint8_t>& valid, double c)
      : scan_(scan), valid_(valid), rows_(scan.rows()), cols_(scan.cols()), c_(c) {}
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  Eigen::Vector3f P(size_t i) const { return scan_.points->points[i].getVector3fMap(); }
  /// 003 eq. (2): d_th = c |p|^2, |p| the range from the viewpoint.
  float DepthThreshold(size_t i) const {
    const float range = (P(i) - ViewpointOf(scan_, i)).norm();
    return static_cast<float>(c_) * range * range;
  }
  /// eq. (1) over the mask, mask points accepted by `accept`. NaN if fewer than 3 are usable.
  template <typename Accept>
  Eigen::Vector3f MaskNormal(size_t i, const std::vector<Frame>& mask, Accept accept) const {
    const int r = static_cast<int>(i / static_cast<size_t>(cols_));
    const int c = static_cast<int>(i % static_cast<size_t>(cols_));
    const Eigen::Vector3f p = P(i);
    const float dth = DepthThreshold(i);
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    int used = 0;
    for (const Frame& f : mask) {
      bool have_prev = false, first_ok = false;
      Eigen::Vector3f prev = Eigen::Vector3f::Zero(), first = Eigen::Vector3f::Zero();
      const float max_d = dth * static_cast<float>(f.d);
      for (size_t k = 0; k < f.cells.size(); ++k) {
        const int rr = r + f.cells[k].first, cc = c + f.cells[k].second;
        bool ok = rr >= 0 && rr < rows_ && cc >= 0 && cc < cols_;
        size_t j = 0;
        Eigen::Vector3f v = Eigen::Vector3f::Zero();
        if (ok) {
          j = static_cast<size_t>(rr) * cols_ + cc;
          ok = valid_[j] && accept(j);
          if (ok) {
            v = P(j) - p;
            ok = v.norm() < max_d;
          }
        }
        if (!ok) {
          have_prev = false;
          continue;
        }
        if (k == 0) first_ok = true, first = v;
        if (have_prev) sum += prev.cross(v);
        prev = v;
        have_prev = true;
        ++used;
      }
      if (have_prev && first_ok && f.cells.size() > 2) sum += prev.cross(first);  // close ring
    }
    const float len = sum.norm();
    if (used < 3 || !(len > 0)) return Eigen::Vector3f::Constant(kNaN);
    Eigen::Vector3f n = sum / len;
    if (n.dot(ViewpointOf(scan_, i) - p) < 0) n = -n;
    return n;
  }
  /// Principal curvatures (pc1 >= pc2) at i from the normals of its accepted mask points.
  template <typename Accept>
  bool Curvatures(size_t i,
                  const std::vector<Frame>& mask,
                  const std::vector<Eigen::Vector3f>& normals,
                  Accept accept,
                  float& pc1,
                  float& pc2) const {
    const int r = static_cast<int>(i / static_cast<size_t>(cols_));
    const int c = static_cast<int>(i % static_cast<size_t>(cols_));
    const Eigen::Vector3f n = normals[i];
    const Eigen::Matrix3f proj = Eigen::Matrix3f::Identity() - n * n.transpose();
    std::vector<Eigen::Vector3f> m;
    const float dth = DepthThreshold(i);
    for (const Frame& f : mask)
      for (const auto& [dr, dc] : f.cells) {
        const int rr = r + dr, cc = c + dc;
        if (rr < 0 || rr >= rows_ || cc < 0 || cc >= cols_) continue;
        const size_t j = static_cast<size_t>(rr) * cols_ + cc;
        if (!valid_[j] || !accept(j) || !std::isfinite(normals[j].x())) continue;
        if ((P(j) - P(i)).norm() >= dth * static_cast<float>(f.d)) continue;
        m.push_back(proj * normals[j]);
      }
    if (m.size() < 5) return false;
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (const auto& v : m) mean += v;
    mean /= static_cast<float>(m.size());
    Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
    for (const auto& v : m) cov += (v - mean) * (v - mean).transpose();
    cov /= static_cast<float>(m.size());
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es;
    es.computeDirect(cov, Eigen::EigenvaluesOnly);
    pc1 = es.eigenvalues()(2);
    pc2 = es.eigenvalues()(1);
    return true;
  }

 private:
  const Scan& scan_;
  const std::vector<uint8_t>& valid_;
  int rows_, cols_;
  double c_;
};

struct BorderPair {
  uint64_t key;  ///< (smaller label << 32) | larger label
  uint32_t a, b;
};

}  // namespace

const ParamTable<GrgParams>& GrgParamTable() {
  using P = GrgParams;
  static const ParamTable<P> table = {
      Row("mask_frame_step", &P::mask_frame_step, "cells", Closed(1, 16), "[Paper003] Table I",
          "s_f, the distance between mask frames; <= mask_radius."),
      Row("mask_point_step", &P::mask_point_step, "cells", Closed(1, 16), "[Paper003] Table I",
          "s_p, the mask point spacing along a frame."),
      Row("mask_radius", &P::mask_radius, "cells", Closed(1, 32), "[Paper003] Table I",
          "s_r, the outermost mask frame; the mask may hold at most 320 points (4 x Table I's "
          "80), each read for every cell: see Validate()."),
      Row("c", &P::c, "1/m", OpenClosed(0, 1), "[Paper003] Table I",
          "Depth threshold factor, d_th = c |p|^2, times the frame distance of a mask point."),
      Row("alpha_th_rad", &P::alpha_th_rad, "rad", OpenClosed(0, M_PI / 2), "[Paper003] Table I",
          "Growth: max angle to the average normal."),
      Row("beta_th_rad", &P::beta_th_rad, "rad", OpenClosed(0, M_PI / 2), "[Paper003] Table I",
          "Refinement: max angle of a smooth border pair."),
      Row("p_th", &P::p_th, "", ClosedOpen(0, 1), "[Paper003] Table I",
          "Refinement: merge when the smooth share P_s exceeds this."),
      Row("min_segment_size", &P::min_segment_size, "points", AtLeast(1), "ours",
          "Smaller final segments are dropped."),
      Row("plane_ratio", &P::plane_ratio, "", OpenClosed(0, 1), "ours",
          "PCA: planar when lambda_min < this x lambda_mid."),
      Row("flat_curvature", &P::flat_curvature, "", OpenClosed(0, 1), "ours",
          "Per point: principal curvature pc1 below this = plane (PCL's pc1)."),
      Row("cylinder_ratio", &P::cylinder_ratio, "", OpenClosed(0, 1), "ours",
          "Per point: pc2 < this x pc1 = cylinder, else complex."),
      Row("hull_spacing_m", &P::hull_spacing_m, "m", OpenClosed(0, 1), "ours",
          "Hull resampling step along the border."),
      segmenters::ThreadsRow<P>(),
  };
  return table;
}

Status GrgParams::Validate() const {
  if (Status s = CheckParams(GrgParamTable(), *this, "grg."); !s.ok()) return s;
  if (mask_frame_step > mask_radius)
    return OutOfRange("grg.mask_frame_step = " + std::to_string(mask_frame_step) +
                      ", must be <= mask_radius (" + std::to_string(mask_radius) + ")");
  // Every cell reads every mask point (normal and depth test), so the mask size is the cost:
  // at most 4 x Table I's 80 points.
  size_t points = 0;
  for (const Frame& f : BuildMask(*this)) points += f.cells.size();
  if (points > kMaxMaskPoints)
    return OutOfRange("grg.mask_radius = " + std::to_string(mask_radius) +
                      " with mask_frame_step = " + std::to_string(mask_frame_step) +
                      " and mask_point_step = " + std::to_string(mask_point_step) +
                      " makes a mask of " + std::to_string(points) +
                      " points, must be <= " + std::to_string(kMaxMaskPoints));
  return {};
}

PlaneSegmentation SegmentGrg(const Scan& scan, const GrgParams& params) {
  PlaneSegmentation r;
  segmenters::StageClock clock;
  if (!segmenters::Open(scan, params, "grg", false, r, clock)) return r;
  if (!scan.IsOrganised()) {
    r.labels.clear();
    r.status = FailedPrecondition(
        "grg works on organised scans (range images: rows x cols) and this scan is unorganised; "
        "use region_growing, which builds a k-nearest-neighbour graph");
    return r;
  }
  const std::vector<uint8_t> valid = segmenters::ValidMask(scan);
  const Grid grid(scan, valid, params.c);
  const std::vector<Frame> mask = BuildMask(params);
  const size_t n = scan.size();
  const int rows = grid.rows(), cols = grid.cols();

  // III-A: mask normals.
  std::vector<Eigen::Vector3f> normal(n, Eigen::Vector3f::Constant(kNaN));
  ParallelBlocks(n, params.threads, [&](size_t b, size_t e) {
    for (size_t i = b; i < e; ++i)
      if (valid[i]) normal[i] = grid.MaskNormal(i, mask, [](size_t) { return true; });
  });
  clock.Mark(r, "normals");

  // III-B: region growing from the upper-left cell, 4-neighbourhood, priority on the angle.
  const float cos_alpha = static_cast<float>(std::cos(params.alpha_th_rad));
  std::vector<uint32_t>& label = r.labels;
  uint32_t next = 0;
  using Item = std::pair<float, uint32_t>;  // (angle, cell)
  std::priority_queue<Item, std::vector<Item>, std::greater<>> front;
  static constexpr int kDr[4] = {-1, 0, 0, 1}, kDc[4] = {0, -1, 1, 0};
  for (size_t s = 0; s < n; ++s) {
    if (!valid[s] || label[s] != 0 || !std::isfinite(normal[s].x())) continue;
    label[s] = ++next;
    Eigen::Vector3f sum = normal[s];
    front.push({0.0f, static_cast<uint32_t>(s)});
    while (!front.empty()) {
      const uint32_t p = front.top().second;
      front.pop();
      const int pr = static_cast<int>(p / static_cast<uint32_t>(cols));
      const int pc = static_cast<int>(p % static_cast<uint32_t>(cols));
      const float dth = grid.DepthThreshold(p);
      for (int k = 0; k < 4; ++k) {
        const int qr = pr + kDr[k], qc = pc + kDc[k];
        if (qr < 0 || qr >= rows || qc < 0 || qc >= cols) continue;
        const uint32_t q = static_cast<uint32_t>(qr * cols + qc);
        if (!valid[q] || label[q] != 0 || !std::isfinite(normal[q].x())) continue;
        if (!((grid.P(q) - grid.P(p)).norm() < dth)) continue;  // c1, eq. (2)
        const float cosang = sum.normalized().dot(normal[q]);   // eq. (3)-(4)
        if (!(cosang > cos_alpha)) continue;
        label[q] = next;
        sum += normal[q];
        front.push({std::acos(std::min(1.0f, cosang)), q});
      }
    }
  }
  clock.Mark(r, "grow");

  // The segment graph: border point pairs per adjacent segment pair (Fig. 3).
  std::vector<BorderPair> pairs;
  for (int pr = 0; pr < rows; ++pr)
    for (int pc = 0; pc < cols; ++pc) {
      const uint32_t p = static_cast<uint32_t>(pr * cols + pc);
      if (label[p] == 0) continue;
      for (const auto& [qr, qc] : {std::pair{pr, pc + 1}, std::pair{pr + 1, pc}}) {
        if (qr >= rows || qc >= cols) continue;
        const uint32_t q = static_cast<uint32_t>(qr * cols + qc);
        if (label[q] == 0 || label[q] == label[p]) continue;
        if (!((grid.P(q) - grid.P(p)).norm() < grid.DepthThreshold(p))) continue;
        const uint32_t lo = std::min(label[p], label[q]), hi = std::max(label[p], label[q]);
        pairs.push_back({(static_cast<uint64_t>(lo) << 32) | hi, p, q});
      }
    }
  std::sort(pairs.begin(), pairs.end(),
            [](const BorderPair& x, const BorderPair& y) { return x.key < y.key; });
  clock.Mark(r, "graph");

  // III-C: refinement by the smooth-border probability P_s (eq. 5).
  std::vector<Eigen::Vector3f> own(n, Eigen::Vector3f::Constant(kNaN));
  std::vector<uint8_t> own_done(n, 0);
  auto own_normal = [&](uint32_t i) -> const Eigen::Vector3f& {
    if (!own_done[i]) {
      const uint32_t l = label[i];
      own[i] = grid.MaskNormal(i, mask, [&](size_t j) { return label[j] == l; });
      own_done[i] = 1;
    }
    return own[i];
  };
  const float cos_beta = static_cast<float>(std::cos(params.beta_th_rad));
  segmenters::UnionFind uf(static_cast<size_t>(next) + 1);
  for (size_t k = 0; k < pairs.size();) {
    size_t e = k;
    while (e < pairs.size() && pairs[e].key == pairs[k].key) ++e;
    size_t smooth = 0;
    for (size_t j = k; j < e; ++j) {
      const Eigen::Vector3f& na = own_normal(pairs[j].a);
      const Eigen::Vector3f& nb = own_normal(pairs[j].b);
      if (na.dot(nb) >= cos_beta) ++smooth;  // beta <= beta_th; NaN is not smooth
    }
    if (static_cast<double>(smooth) / static_cast<double>(e - k) > params.p_th)
      uf.Union(static_cast<uint32_t>(pairs[k].key >> 32),
               static_cast<uint32_t>(pairs[k].key & 0xFFFFFFFF));
    k = e;
  }
  for (uint32_t& l : label)
    if (l > 0) l = uf.Find(l) + 1;
  clock.Mark(r, "refine");
  segmenters::Finish(scan, static_cast<size_t>(params.min_segment_size), r);
  clock.Mark(r, "segment_stats");

  // III-D: classification and hull.
  std::vector<std::vector<uint32_t>> members(r.segments.size());
  for (size_t i = 0; i < n; ++i)
    if (label[i] > 0) members[label[i] - 1].push_back(static_cast<uint32_t>(i));
  ParallelBlocks(r.segments.size(), params.threads, [&](size_t b, size_t e) {
    for (size_t k = b; k < e; ++k) {
      PlaneSegment& seg = r.segments[k];
      const auto& idx = members[k];
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (uint32_t i : idx) {
        const Eigen::Vector3d d = grid.P(i).cast<double>() - seg.centroid;
        cov += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov / static_cast<double>(idx.size()),
                                                        Eigen::EigenvaluesOnly);
      const Eigen::Vector3d ev = es.eigenvalues();
      if (ev(0) < params.plane_ratio * ev(1)) {
        seg.surface = SurfaceClass::kPlane;
      } else {
        int votes[3] = {0, 0, 0};  // plane, cylinder, complex
        const uint32_t l = seg.label;
        for (uint32_t i : idx) {
          float pc1 = 0, pc2 = 0;
          if (!std::isfinite(normal[i].x()) ||
              !grid.Curvatures(
                  i, mask, normal, [&](size_t j) { return label[j] == l; }, pc1, pc2))
            continue;
          if (pc1 < params.flat_curvature)
            ++votes[0];
          else if (pc2 < params.cylinder_ratio * pc1)
            ++votes[1];
          else
            ++votes[2];
        }
        const int best = static_cast<int>(std::max_element(votes, votes + 3) - votes);
        seg.surface = best == 0   ? SurfaceClass::kPlane
                      : best == 1 ? SurfaceClass::kCylinder
                                  : SurfaceClass::kComplex;
      }
      // Hull: trace the outer border on the grid, resample in 3-D, project on the plane.
      int r0 = rows, r1 = -1, c0 = cols, c1 = -1;
      for (uint32_t i : idx) {
        const int rr = static_cast<int>(i / static_cast<uint32_t>(cols));
        const int cc = static_cast<int>(i % static_cast<uint32_t>(cols));
        r0 = std::min(r0, rr), r1 = std::max(r1, rr), c0 = std::min(c0, cc), c1 = std::max(c1, cc);
      }
      cv::Mat1b roi(r1 - r0 + 1, c1 - c0 + 1, uint8_t{0});
      for (uint32_t i : idx)
        roi(static_cast<int>(i / static_cast<uint32_t>(cols)) - r0,
            static_cast<int>(i % static_cast<uint32_t>(cols)) - c0) = 255;
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(roi, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
      if (contours.empty()) continue;
      const auto& longest =
          *std::max_element(contours.begin(), contours.end(),
                            [](const auto& x, const auto& y) { return x.size() < y.size(); });
      std::vector<Eigen::Vector3d> hull;
      Eigen::Vector3d last = Eigen::Vector3d::Zero();
      double travelled = 0;
      for (size_t t = 0; t < longest.size(); ++t) {
        const size_t i = static_cast<size_t>(longest[t].y + r0) * cols + (longest[t].x + c0);
        const Eigen::Vector3d p = grid.P(i).cast<double>();
        if (!hull.empty()) travelled += (p - last).norm();
        if (hull.empty() || travelled >= params.hull_spacing_m) {
          hull.push_back(p - seg.plane.Distance(p) * seg.plane.normal);
          travelled = 0;
        }
        last = p;
      }
      if (hull.size() >= 3) seg.hull = std::move(hull);
    }
  });
  clock.Mark(r, "classify_hull");
  clock.Total(r);
  return r;
}

namespace segmenters {

Entry GrgEntry() {
  SegmenterInfo info;
  info.name = "grg";
  info.number = 8;
  info.summary =
      "range-image region growing with mask normals, border-graph refinement, classification";
  info.source = "003 (Arbeiter et al.), Table I defaults; written after the paper";
  info.uses_organised = true;
  info.needs_organised = true;
  info.input_note = "organised scans only: FAILED_PRECONDITION on unorganised input";
  return MakeEntry(info, GrgParamTable(),
                   [](const Scan& s, const GrgParams& p) { return SegmentGrg(s, p); });
}

}  // namespace segmenters
}  // namespace stevedore
