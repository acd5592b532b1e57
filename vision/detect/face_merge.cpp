#include "vision/detect/face_merge.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "vision/detect/detect_params.hpp"
#include "vision/detect/watershed.hpp"

namespace stevedore {

Status FaceMergeParams::Validate() const {
  return CheckParams(FaceMergeParamTable(), *this, "face_merge.");
}

namespace {

/// A region's extent in pixels, [0] = columns, [1] = rows: the 2 % and 98 % quantiles of its
/// pixels' coordinates (a stray pixel of the edge band does not move a side).
struct Extent {
  int label = 0;
  double lo[2] = {0, 0}, hi[2] = {0, 0};
};

std::vector<Extent> Extents(const cv::Mat1i& labels, int max_label) {
  std::vector<std::vector<int>> hist_c(static_cast<size_t>(max_label) + 1),
      hist_r(static_cast<size_t>(max_label) + 1);
  std::vector<int> area(static_cast<size_t>(max_label) + 1, 0);
  for (int r = 0; r < labels.rows; ++r) {
    const int* row = labels[r];
    for (int c = 0; c < labels.cols; ++c) {
      const int l = row[c];
      if (l <= 0 || l > max_label) continue;
      auto& hc = hist_c[static_cast<size_t>(l)];
      auto& hr = hist_r[static_cast<size_t>(l)];
      if (hc.empty()) hc.assign(static_cast<size_t>(labels.cols), 0);
      if (hr.empty()) hr.assign(static_cast<size_t>(labels.rows), 0);
      ++hc[static_cast<size_t>(c)], ++hr[static_cast<size_t>(r)];
      ++area[static_cast<size_t>(l)];
    }
  }
  auto quantile = [](const std::vector<int>& h, int total, double q) {
    const int want = static_cast<int>(q * total);
    int acc = 0;
    for (size_t k = 0; k < h.size(); ++k)
      if ((acc += h[k]) > want) return static_cast<double>(k);
    return static_cast<double>(h.size() - 1);
  };
  std::vector<Extent> out;
  for (int l = 1; l <= max_label; ++l) {
    const int a = area[static_cast<size_t>(l)];
    if (a < 16) continue;
    Extent e;
    e.label = l;
    for (int axis = 0; axis < 2; ++axis) {
      const auto& h = axis == 0 ? hist_c[static_cast<size_t>(l)] : hist_r[static_cast<size_t>(l)];
      e.lo[axis] = quantile(h, a, 0.02);
      e.hi[axis] = quantile(h, a, 0.98);
    }
    out.push_back(e);
  }
  return out;
}

/// Height of a part's face plane beside the seam, h = a + b t + c s (t along the seam, s across
/// it, both from the seam's middle [m]), fitted to the part's front points in a band, then again
/// without the points more than 3 sigma (at least 1.5 mm) off: a dent or a label edge in the
/// band does not tilt it.
struct BandPlane {
  bool ok = false;
  double a = 0, b = 0;
};

BandPlane FitBand(const std::vector<Eigen::Vector2d>& ts, const std::vector<double>& h) {
  BandPlane out;
  if (ts.size() < 30) return out;
  std::vector<char> use(ts.size(), 1);
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d y = Eigen::Vector3d::Zero();
    size_t n = 0;
    for (size_t k = 0; k < ts.size(); ++k) {
      if (!use[k]) continue;
      const Eigen::Vector3d row(1.0, ts[k].x(), ts[k].y());
      A += row * row.transpose(), y += row * h[k], ++n;
    }
    if (n < 30) return out;
    x = A.ldlt().solve(y);
    double ss = 0;
    for (size_t k = 0; k < ts.size(); ++k) {
      const double e = h[k] - (x[0] + x[1] * ts[k].x() + x[2] * ts[k].y());
      if (use[k]) ss += e * e;
    }
    const double limit = std::max(0.0015, 3 * std::sqrt(ss / static_cast<double>(n)));
    for (size_t k = 0; k < ts.size(); ++k)
      use[k] = std::abs(h[k] - (x[0] + x[1] * ts[k].x() + x[2] * ts[k].y())) <= limit;
  }
  out.ok = std::isfinite(x[0]) && std::isfinite(x[1]);
  out.a = x[0], out.b = x[1];
  return out;
}

}  // namespace

FaceMergeResult MergeSplitFaces(const Scan& scan,
                                const ZNormalImage& image,
                                const FaceMergeParams& params,
                                PostProcessResult& post) {
  FaceMergeResult out;
  if (Status s = params.Validate(); !s.ok()) {
    out.status = s;
    return out;
  }
  out.status = Status::Ok();
  if (!params.enabled || post.segments.size() < 2) return out;
  const auto t0 = std::chrono::steady_clock::now();
  cv::Mat1i& labels = post.labels;
  if (!image.IndexesScan(scan.size(), labels.rows, labels.cols)) {
    out.status = InvalidArgument(
        "face merge: the image needs its pixel -> points index, from this scan and of the "
        "labels' size");
    return out;
  }
  const double px = image.pixel_size_m;
  const double tol = params.side_tolerance_m / px, sep = params.max_separation_m / px;
  const Eigen::Isometry3f T_pile_sensor = image.T_sensor_pile.inverse().cast<float>();
  int max_label = 0;
  for (const ImageSegment& s : post.segments) max_label = std::max(max_label, s.label);
  const std::vector<Extent> ext = Extents(labels, max_label);

  // The face plane beside the seam of the regions `side`, from their front points in pixel
  // rectangle [c0, c1] x [r0, r1] as (t, s) from the seam middle `mid` (pile frame, [m]);
  // `along` = 0: t is u, else t is v.
  auto band = [&](const std::vector<int>& side, int c0, int c1, int r0, int r1, int along,
                  const Eigen::Vector2d& mid) {
    std::vector<Eigen::Vector2d> ts;
    std::vector<double> h;
    c0 = std::max(c0, 0), r0 = std::max(r0, 0);
    c1 = std::min(c1, labels.cols - 1), r1 = std::min(r1, labels.rows - 1);
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        if (std::find(side.begin(), side.end(), labels(r, c)) == side.end()) continue;
        const size_t p = static_cast<size_t>(r) * labels.cols + c;
        for (uint32_t j = image.pixel_offsets[p]; j < image.pixel_offsets[p + 1]; ++j) {
          const uint32_t i = image.pixel_points[j];
          if (!image.point_front[i]) continue;
          const Eigen::Vector3f q = T_pile_sensor * (*scan.points)[i].getVector3fMap();
          const Eigen::Vector2d d(q.x() - mid.x(), q.y() - mid.y());
          ts.push_back(along == 0 ? d : Eigen::Vector2d(d.y(), d.x()));
          h.push_back(q.z());
        }
      }
    return FitBand(ts, h);
  };

  std::vector<int> parent(static_cast<size_t>(max_label) + 1);
  for (size_t l = 0; l < parent.size(); ++l) parent[l] = static_cast<int>(l);
  struct Seam {
    std::vector<int> labels;  // every region of the face: the whole side first
    int along;
    double score;  // |step| / max_step + |slope difference| / max_slope: lower is more alike
    double across0, across1, along0, along1;  // the seam strip between the sides [px]
  };
  std::vector<Seam> seams;
  const double skip = params.skip_m / px, width = params.band_m / px;
  const double max_slope = std::tan(params.max_slope_deg * M_PI / 180);
  // One side of a seam is a whole region A; the other is the regions just across from it that
  // lie within A's ends (a flap half that a dent or a label cut in two is still one half).
  for (const Extent& A : ext)
    for (int along = 0; along < 2; ++along)
      for (int after = 0; after < 2; ++after) {
        const int across = 1 - along;
        std::vector<int> other;
        double lo_along = 1e18, hi_along = -1e18, lo_across = 1e18, hi_across = -1e18, cover = 0;
        for (const Extent& B : ext) {
          if (B.label == A.label) continue;
          // Nothing but a seam between A and B across (B after A: below it or right of it).
          const double gap =
              after ? B.lo[across] - A.hi[across] - 1 : A.lo[across] - B.hi[across] - 1;
          if (gap < -tol || gap > sep) continue;
          if (B.lo[along] < A.lo[along] - tol || B.hi[along] > A.hi[along] + tol) continue;
          other.push_back(B.label);
          lo_along = std::min(lo_along, B.lo[along]), hi_along = std::max(hi_along, B.hi[along]);
          lo_across = std::min(lo_across, B.lo[across]);
          hi_across = std::max(hi_across, B.hi[across]);
          cover += B.hi[along] - B.lo[along];
        }
        if (other.empty() || (after == 0 && other.size() == 1)) continue;  // pairs: once
        if (std::abs(A.lo[along] - lo_along) > tol || std::abs(A.hi[along] - hi_along) > tol ||
            cover < 0.8 * (A.hi[along] - A.lo[along]))
          continue;
        // first = the side before the seam, second = after it, across.
        const double first_lo = after ? A.lo[across] : lo_across;
        const double first_hi = after ? A.hi[across] : hi_across;
        const double second_lo = after ? lo_across : A.lo[across];
        const double second_hi = after ? hi_across : A.hi[across];
        const double length = std::max(A.hi[along], hi_along) - std::min(A.lo[along], lo_along);
        const double height = second_hi - first_lo;
        if (length + tol < height) continue;  // the seam runs along the union's short side
        const double seam = 0.5 * (first_hi + second_lo);
        if (std::abs(seam - 0.5 * (first_lo + second_hi)) > params.max_seam_offset * height)
          continue;
        const double a0 = std::max(A.lo[along], lo_along) + tol;
        const double a1 = std::min(A.hi[along], hi_along) - tol;
        if (a1 <= a0) continue;
        // The seam's middle in the pile frame, and each side's plane beside it.
        const double mid_along = 0.5 * (a0 + a1);
        const Eigen::Vector2d mid =
            along == 0 ? image.PixelCentre(seam, mid_along) : image.PixelCentre(mid_along, seam);
        auto rect = [&](double s0, double s1, const std::vector<int>& side) {
          const int lo_a = static_cast<int>(std::ceil(a0)), hi_a = static_cast<int>(a1);
          const int lo_s = static_cast<int>(std::ceil(s0)), hi_s = static_cast<int>(s1);
          return along == 0 ? band(side, lo_a, hi_a, lo_s, hi_s, along, mid)
                            : band(side, lo_s, hi_s, lo_a, hi_a, along, mid);
        };
        const std::vector<int> mine = {A.label};
        const std::vector<int>& first = after ? mine : other;
        const std::vector<int>& second = after ? other : mine;
        const BandPlane pa = rect(first_hi - skip - width, first_hi - skip, first);
        const BandPlane pb = rect(second_lo + skip, second_lo + skip + width, second);
        if (!pa.ok || !pb.ok) continue;
        // Pixel rows grow downwards: the slope along a row (u) is the same in both frames.
        if (std::abs(pa.a - pb.a) > params.max_step_m || std::abs(pa.b - pb.b) > max_slope)
          continue;
        const double score = std::abs(pa.a - pb.a) / std::max(1e-6, params.max_step_m) +
                             std::abs(pa.b - pb.b) / std::max(1e-9, max_slope);
        Seam found{{A.label}, along, score, first_hi + 1, second_lo - 1, a0, a1};
        found.labels.insert(found.labels.end(), other.begin(), other.end());
        seams.push_back(std::move(found));
      }
  // A face has one flap seam: each region joins at most one seam (so that the halves of two
  // stacked flap faces cannot chain into a double-height box). Seams between regions with the
  // fewest other candidates go first, so that a row of four halves pairs as two faces rather
  // than leaving its ends alone; among those, the most alike first.
  std::vector<int> candidates(static_cast<size_t>(max_label) + 1, 0);
  for (const Seam& s : seams)
    for (int l : s.labels) ++candidates[static_cast<size_t>(l)];
  auto degree = [&](const Seam& x) {
    int d = 0;
    for (int l : x.labels) d += candidates[static_cast<size_t>(l)];
    return d;
  };
  std::stable_sort(seams.begin(), seams.end(), [&](const Seam& x, const Seam& y) {
    return degree(x) != degree(y) ? degree(x) < degree(y) : x.score < y.score;
  });
  std::vector<char> joined(static_cast<size_t>(max_label) + 1, 0);
  std::vector<const Seam*> taken;
  for (const Seam& s : seams) {
    if (std::any_of(s.labels.begin(), s.labels.end(),
                    [&](int l) { return joined[static_cast<size_t>(l)]; }))
      continue;
    const int root = *std::min_element(s.labels.begin(), s.labels.end());
    for (int l : s.labels)
      joined[static_cast<size_t>(l)] = 1, parent[static_cast<size_t>(l)] = root;
    taken.push_back(&s);
    ++out.merged;
  }
  if (out.merged > 0) {
    for (int r = 0; r < labels.rows; ++r)
      for (int c = 0; c < labels.cols; ++c)
        if (labels(r, c) > 0 && labels(r, c) <= max_label)
          labels(r, c) = parent[static_cast<size_t>(labels(r, c))];
    // The seam strip between merged parts joins the face.
    for (const Seam* s : taken) {
      const int root = parent[static_cast<size_t>(s->labels.front())];
      for (int k = static_cast<int>(std::ceil(s->across0)); k <= static_cast<int>(s->across1); ++k)
        for (int j = static_cast<int>(std::ceil(s->along0)); j <= static_cast<int>(s->along1);
             ++j) {
          const int r = s->along == 0 ? k : j, c = s->along == 0 ? j : k;
          if (r >= 0 && r < labels.rows && c >= 0 && c < labels.cols && labels(r, c) == 0)
            labels(r, c) = root;
        }
    }
    post.segments = DescribeSegments(labels);
  }
  out.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace stevedore
