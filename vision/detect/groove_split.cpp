#include "vision/detect/groove_split.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/detect/regions.hpp"

namespace stevedore {

namespace {

/// Profile grid of one region: for axis a (0: cuts are lines of constant local x, 1: of
/// constant local y), bins across the cut and strips along it, in the frame of the region's
/// rectangle (local x along (cos, sin) of its angle, in pixels).
struct Grid {
  float ca = 1, sa = 0;  ///< the rectangle's rotation
  cv::Point2f centre;    ///< its centre [px]
  float lo[2] = {0, 0};  ///< local extents [px]
  int nbins[2] = {0, 0}, nstrips[2] = {1, 1};
  float inv_bin = 1, inv_strip = 1;  ///< [1/px]
  size_t offset[2] = {0, 0};         ///< of each axis's cells in the flat sum/count arrays
  size_t cells = 0;
  /// Sensor point -> (local x, local y) [px] and pile-frame z [m].
  Eigen::Matrix<float, 3, 4> M = Eigen::Matrix<float, 3, 4>::Zero();

  void Add(const Eigen::Vector3f& p, float* sum, int* count) const {
    const Eigen::Vector3f l = M * p.homogeneous();
    for (int a = 0; a < 2; ++a) {
      if (!nbins[a]) continue;
      const int b = std::clamp(static_cast<int>((l[a] - lo[a]) * inv_bin), 0, nbins[a] - 1);
      const int t =
          std::clamp(static_cast<int>((l[1 - a] - lo[1 - a]) * inv_strip), 0, nstrips[a] - 1);
      const size_t c = offset[a] + static_cast<size_t>(t) * nbins[a] + b;
      sum[c] += l.z(), ++count[c];
    }
  }
};

Grid MakeGrid(const cv::RotatedRect& rr,
              const ZNormalImage& image,
              const Eigen::Isometry3f& T_pile_sensor,
              const GrooveSplitParams& p,
              double min_side_m) {
  Grid g;
  const double px = image.pixel_size_m;
  const double ang = rr.angle * M_PI / 180;
  g.ca = static_cast<float>(std::cos(ang)), g.sa = static_cast<float>(std::sin(ang));
  g.centre = rr.center;
  // Local extents from the rectangle's corners, plus half a pixel (pixel centres span it).
  cv::Point2f corners[4];
  rr.points(corners);
  float hi[2] = {-1e9f, -1e9f};
  g.lo[0] = g.lo[1] = 1e9f;
  for (const cv::Point2f& q : corners) {
    const float dx = q.x - g.centre.x, dy = q.y - g.centre.y;
    const float l[2] = {g.ca * dx + g.sa * dy, -g.sa * dx + g.ca * dy};
    for (int a = 0; a < 2; ++a) g.lo[a] = std::min(g.lo[a], l[a]), hi[a] = std::max(hi[a], l[a]);
  }
  const double bin_px = p.bin_m / px, strip_px = p.strip_m / px;
  const double min_side_px = min_side_m / px;
  g.inv_bin = static_cast<float>(1 / bin_px), g.inv_strip = static_cast<float>(1 / strip_px);
  for (int a = 0; a < 2; ++a) {
    g.lo[a] -= 0.5f, hi[a] += 0.5f;
    const double across = hi[a] - g.lo[a], along = hi[1 - a] - g.lo[1 - a];
    // Only an axis along which two parts of min_side_m fit.
    g.nbins[a] = across >= 2 * min_side_px ? static_cast<int>(std::ceil(across / bin_px)) : 0;
    g.nstrips[a] = std::max(1, static_cast<int>(std::lround(along / strip_px)));
    g.offset[a] = g.cells;
    g.cells += static_cast<size_t>(g.nbins[a]) * g.nstrips[a];
  }
  // The pile frame, the image grid and the rotation folded into one affine map: image
  // (col, row) = ((u - u_min) / px - 0.5, (v_max - v) / px - 0.5), relative to the centre.
  const float inv_px = static_cast<float>(1 / px);
  const Eigen::Matrix3f R = T_pile_sensor.linear();
  const Eigen::Vector3f t = T_pile_sensor.translation();
  Eigen::Matrix<float, 2, 4> img;
  img.row(0) << inv_px * R.row(0),
      inv_px * (t.x() - static_cast<float>(image.u_min)) - 0.5f - g.centre.x;
  img.row(1) << -inv_px * R.row(1),
      inv_px * (static_cast<float>(image.v_max) - t.y()) - 0.5f - g.centre.y;
  g.M.row(0) = g.ca * img.row(0) + g.sa * img.row(1);
  g.M.row(1) = -g.sa * img.row(0) + g.ca * img.row(1);
  g.M.row(2) << R.row(2), t.z();
  return g;
}

/// The best groove line of a region.
struct Line {
  double share = 0;  ///< strips voting / strips
  double depth = 0;  ///< mean V depth over the strips with points [m]
  int axis = -1;     ///< as in Grid
  float pos = 0;     ///< its local coordinate [px]
};

Line FindLine(const Grid& g,
              const float* sum,
              const int* count,
              const GrooveSplitParams& p,
              double min_side_m) {
  Line best;
  const int wi = std::max(1, static_cast<int>(std::lround(p.inner_m / p.bin_m)));
  const int wo = std::max(wi, static_cast<int>(std::lround(p.window_m / p.bin_m)));
  const int wc = static_cast<int>(std::lround(p.centre_m / p.bin_m));
  const int need = (wo - wi + 2) / 2;  // a flank needs half its bins with points
  const int part = static_cast<int>(std::ceil(min_side_m / p.bin_m));
  std::vector<double> pm, depth_sum;
  std::vector<int> pn, votes, with_data;
  for (int a = 0; a < 2; ++a) {
    const int n = g.nbins[a];
    if (!n) continue;
    // Positions that leave both parts min_side_m and both flanks inside the region.
    const int b_lo = std::max(wo, part), b_hi = std::min(n - 1 - wo, n - 1 - part);
    if (b_hi < b_lo) continue;
    depth_sum.assign(static_cast<size_t>(n), 0.0);
    votes.assign(static_cast<size_t>(n), 0), with_data.assign(static_cast<size_t>(n), 0);
    pm.assign(static_cast<size_t>(n) + 1, 0.0), pn.assign(static_cast<size_t>(n) + 1, 0);
    for (int t = 0; t < g.nstrips[a]; ++t) {
      // Prefix sums of the bin means (each bin weighs the same, whatever its density) and of
      // the bins with points.
      const size_t row = g.offset[a] + static_cast<size_t>(t) * n;
      for (int b = 0; b < n; ++b) {
        const int c = count[row + b];
        pm[b + 1] = pm[b] + (c ? sum[row + b] / c : 0.0);
        pn[b + 1] = pn[b] + (c > 0);
      }
      auto mean = [&](int b0, int b1, int min_bins, double& out) {  // bins [b0, b1]
        const int k = pn[b1 + 1] - pn[b0];
        if (k < min_bins) return false;
        out = (pm[b1 + 1] - pm[b0]) / k;
        return true;
      };
      for (int b = b_lo; b <= b_hi; ++b) {
        double left, right, centre;
        if (!mean(b - wo, b - wi, need, left) || !mean(b + wi, b + wo, need, right) ||
            !mean(b - wc, b + wc, 1, centre))
          continue;
        // A plane of any tilt gives 0 here, a convex bulge < 0, a groove > 0.
        const double d = 0.5 * (left + right) - centre;
        depth_sum[static_cast<size_t>(b)] += d;
        ++with_data[static_cast<size_t>(b)];
        votes[static_cast<size_t>(b)] += d >= p.min_depth_m;
      }
    }
    for (int b = b_lo; b <= b_hi; ++b) {
      const size_t k = static_cast<size_t>(b);
      if (!with_data[k]) continue;
      // Strips without points count against the line: it must run nearly the whole length.
      const double share = static_cast<double>(votes[k]) / g.nstrips[a];
      const double depth = depth_sum[k] / with_data[k];
      if (share > best.share || (share == best.share && depth > best.depth))
        best = {share, depth, a, g.lo[a] + (static_cast<float>(b) + 0.5f) / g.inv_bin};
    }
  }
  return best;
}

/// Cuts pts at the line when both parts are faces.
bool Cut(const std::vector<cv::Point>& pts,
         const Grid& g,
         const Line& line,
         double min_side_px,
         double min_fill,
         std::vector<cv::Point>& a,
         std::vector<cv::Point>& b) {
  a.clear(), b.clear();
  for (const cv::Point& q : pts) {
    const float dx = static_cast<float>(q.x) - g.centre.x,
                dy = static_cast<float>(q.y) - g.centre.y;
    const float l = line.axis == 0 ? g.ca * dx + g.sa * dy : -g.sa * dx + g.ca * dy;
    (l < line.pos ? a : b).push_back(q);
  }
  return CutPartIsFace(a, min_side_px, min_fill) && CutPartIsFace(b, min_side_px, min_fill);
}

}  // namespace

Status GrooveSplitParams::Validate() const {
  if (Status s = CheckParams(GrooveSplitParamTable(), *this, "groove."); !s.ok()) return s;
  if (!(inner_m >= bin_m && window_m >= inner_m))
    return OutOfRange("groove.window_m >= groove.inner_m >= groove.bin_m must hold");
  if (!(centre_m < inner_m)) return OutOfRange("groove.centre_m must be < groove.inner_m");
  return {};
}

GrooveSplitResult SplitAlongGrooves(const Scan& scan,
                                    const ZNormalImage& image,
                                    const GrooveSplitParams& params,
                                    const PostProcessParams& post_params,
                                    PostProcessResult& post) {
  GrooveSplitResult out;
  if (Status s = params.Validate(); !s.ok()) {
    out.status = s;
    return out;
  }
  out.status = Status::Ok();
  if (!params.enabled || post_params.method != PostProcessParams::Method::kEvidence ||
      post.segments.empty())
    return out;
  const auto t0 = std::chrono::steady_clock::now();
  cv::Mat1i& labels = post.labels;
  if (!image.IndexesScan(scan.size(), labels.rows, labels.cols)) {
    out.status = InvalidArgument(
        "groove split: the image needs its pixel -> points index, from this scan and of the "
        "labels' size");
    return out;
  }
  const Eigen::Isometry3f T_pile_sensor = image.T_sensor_pile.inverse().cast<float>();
  const double min_side_px = post_params.min_side_m / image.pixel_size_m;
  const std::vector<ImageSegment>& segs = post.segments;
  int max_label = 0;
  for (const ImageSegment& s : segs) max_label = std::max(max_label, s.label);
  std::vector<int> region(static_cast<size_t>(max_label) + 1, -1);
  std::vector<Grid> grids(segs.size());
  size_t cells = 0;
  std::vector<size_t> base(segs.size());
  for (size_t k = 0; k < segs.size(); ++k) {
    grids[k] = MakeGrid(segs[k].rotated, image, T_pile_sensor, params, post_params.min_side_m);
    base[k] = cells;
    cells += grids[k].cells;
    if (grids[k].cells) region[static_cast<size_t>(segs[k].label)] = static_cast<int>(k);
  }
  // One pass over the scan in its own order (streaming, not a gather through the pixel index:
  // the gather was memory bound), in chunks on all cores, each with its own sums.
  const int chunks = std::max(1, std::min(ResolveThreads(0), 4));
  std::vector<std::vector<float>> sum(static_cast<size_t>(chunks));
  std::vector<std::vector<int>> count(static_cast<size_t>(chunks));
  const int* lab = labels[0];
  ParallelTasks(static_cast<size_t>(chunks), chunks, [&](size_t c) {
    sum[c].assign(cells, 0.0f), count[c].assign(cells, 0);
    const size_t n = scan.size(), i0 = n * c / chunks, i1 = n * (c + 1) / chunks;
    float* s = sum[c].data();
    int* m = count[c].data();
    for (size_t i = i0; i < i1; ++i) {
      const int32_t pix = image.point_pixel[i];
      if (pix < 0 || !image.point_front[i]) continue;
      const int l = lab[pix];
      if (l <= 0 || l > max_label) continue;
      const int k = region[static_cast<size_t>(l)];
      if (k < 0) continue;
      grids[static_cast<size_t>(k)].Add((*scan.points)[i].getVector3fMap(), s + base[k],
                                        m + base[k]);
    }
  });
  for (int c = 1; c < chunks; ++c)
    for (size_t j = 0; j < cells; ++j) sum[0][j] += sum[c][j], count[0][j] += count[c][j];
  // Per region: the best line; a cut region's parts are searched again (a row of three
  // touching cartons takes two cuts), their points gathered through the pixel index (rare).
  std::vector<std::vector<std::vector<cv::Point>>> parts(segs.size());
  ParallelTasks(segs.size(), 0, [&](size_t k) {
    if (!grids[k].cells) return;
    const Line line = FindLine(grids[k], sum[0].data() + base[k], count[0].data() + base[k], params,
                               post_params.min_side_m);
    if (line.share < params.min_share) return;
    const ImageSegment& seg = segs[k];
    std::vector<cv::Point> pts;
    for (int r = seg.bbox.y; r < seg.bbox.y + seg.bbox.height; ++r)
      for (int c = seg.bbox.x; c < seg.bbox.x + seg.bbox.width; ++c)
        if (labels(r, c) == seg.label) pts.push_back({c, r});
    struct Work {
      std::vector<cv::Point> pts;
      Grid grid;
      Line line;
      int depth;
    };
    std::vector<Work> work;
    work.push_back({std::move(pts), grids[k], line, 0});
    while (!work.empty()) {
      Work w = std::move(work.back());
      work.pop_back();
      std::vector<cv::Point> a, b;
      if (w.depth >= 3 || w.line.share < params.min_share ||
          !Cut(w.pts, w.grid, w.line, min_side_px, post_params.min_fill, a, b)) {
        parts[k].push_back(std::move(w.pts));
        continue;
      }
      for (std::vector<cv::Point>* part : {&b, &a}) {
        Grid g =
            MakeGrid(PixelsMinRect(*part), image, T_pile_sensor, params, post_params.min_side_m);
        std::vector<float> s(g.cells, 0.0f);
        std::vector<int> m(g.cells, 0);
        for (const cv::Point& q : *part) {
          const size_t pix = static_cast<size_t>(q.y) * labels.cols + q.x;
          for (uint32_t j = image.pixel_offsets[pix]; j < image.pixel_offsets[pix + 1]; ++j) {
            const uint32_t i = image.pixel_points[j];
            if (image.point_front[i]) g.Add((*scan.points)[i].getVector3fMap(), s.data(), m.data());
          }
        }
        const Line l =
            g.cells ? FindLine(g, s.data(), m.data(), params, post_params.min_side_m) : Line{};
        work.push_back({std::move(*part), g, l, w.depth + 1});
      }
    }
  });
  const int cuts = LabelCutParts(parts, max_label, labels);
  // The cut regions' entries from their parts' pixels (the rest of the image is as it was):
  // the first part in its region's place, the further ones in label order after the rest.
  std::vector<ImageSegment> added;
  int fresh = max_label;
  for (size_t k = 0; k < parts.size(); ++k)
    for (size_t j = 1; j < parts[k].size(); ++j) {
      if (j == 1) post.segments[k] = DescribeRegion(post.segments[k].label, parts[k][0]);
      added.push_back(DescribeRegion(++fresh, parts[k][j]));
    }
  post.segments.insert(post.segments.end(), added.begin(), added.end());
  out.cuts = cuts;
  out.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace stevedore
