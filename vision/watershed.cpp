#include "vision/watershed.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace stevedore {

Status WatershedParams::Validate() const {
  if (gaussian_px < 1 || gaussian_px % 2 == 0)
    return OutOfRange("watershed.gaussian_px = " + std::to_string(gaussian_px) +
                      ", must be odd and >= 1");
  if (!(threshold >= 0 && threshold < 1))
    return OutOfRange("watershed.threshold = " + std::to_string(threshold) +
                      ", must be 0 (Otsu) or in (0, 1)");
  if (!(min_threshold >= 0 && min_threshold < 1))
    return OutOfRange("watershed.min_threshold must be in [0, 1)");
  if (close_iterations < 0 || open_iterations < 0)
    return OutOfRange("watershed.close_iterations and open_iterations must be >= 0");
  if (!(marker_distance_m > 0))
    return OutOfRange("watershed.marker_distance_m = " + std::to_string(marker_distance_m) +
                      ", must be > 0");
  return {};
}

cv::Mat1i FloodFromMarkers(const cv::Mat1i& markers,
                           const cv::Mat1b& mask,
                           const cv::Mat1f& priority) {
  // Hierarchical queue (Meyer's flooding): priorities quantised to 1/8 px levels, highest
  // first, FIFO within a level. O(pixels), deterministic.
  cv::Mat1i labels = markers.clone();
  const int rows = labels.rows, cols = labels.cols;
  double max_p = 0;
  cv::minMaxLoc(priority, nullptr, &max_p);
  constexpr double kLevelsPerUnit = 8.0;
  const int levels = static_cast<int>(std::ceil(std::max(0.0, max_p) * kLevelsPerUnit)) + 2;
  std::vector<std::vector<int>> queue(static_cast<size_t>(levels));
  auto level_of = [&](int r, int c) {
    const double p = std::max(0.0, static_cast<double>(priority(r, c)));
    return levels - 1 - std::min(levels - 1, static_cast<int>(p * kLevelsPerUnit));
  };
  cv::Mat1b queued(rows, cols, uint8_t{0});
  static const int dr[] = {-1, 1, 0, 0}, dc[] = {0, 0, -1, 1};
  auto push_neighbours = [&](int r, int c) {
    for (int k = 0; k < 4; ++k) {
      const int rr = r + dr[k], cc = c + dc[k];
      if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
      if (labels(rr, cc) != 0 || !mask(rr, cc) || queued(rr, cc)) continue;
      queued(rr, cc) = 1;
      queue[static_cast<size_t>(level_of(rr, cc))].push_back(rr * cols + cc);
    }
  };
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (labels(r, c) > 0) push_neighbours(r, c);
  for (int level = 0; level < levels; ++level) {
    auto& q = queue[static_cast<size_t>(level)];
    for (size_t k = 0; k < q.size(); ++k) {  // q grows while we walk it (same-level pixels)
      const int r = q[k] / cols, c = q[k] % cols;
      int best = 0;
      float best_p = -1e30f;
      for (int j = 0; j < 4; ++j) {
        const int rr = r + dr[j], cc = c + dc[j];
        if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
        if (labels(rr, cc) > 0 && priority(rr, cc) > best_p)
          best = labels(rr, cc), best_p = priority(rr, cc);
      }
      if (best == 0) continue;
      labels(r, c) = best;
      for (int j = 0; j < 4; ++j) {
        const int rr = r + dr[j], cc = c + dc[j];
        if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
        if (labels(rr, cc) != 0 || !mask(rr, cc) || queued(rr, cc)) continue;
        queued(rr, cc) = 1;
        // A neighbour never floods before the pixel that reached it.
        queue[static_cast<size_t>(std::max(level, level_of(rr, cc)))].push_back(rr * cols + cc);
      }
    }
    q.clear();
    q.shrink_to_fit();
  }
  return labels;
}

cv::Mat1i GrowRegions(const cv::Mat1i& labels, const cv::Mat1b& mask, int max_steps) {
  cv::Mat1i out = labels.clone();
  std::vector<cv::Point> frontier, next;
  static const int dr[] = {-1, 1, 0, 0}, dc[] = {0, 0, -1, 1};
  // The first frontier: labelled pixels with a free mask pixel beside them (not the interior,
  // which is most of the image).
  for (int r = 0; r < out.rows; ++r)
    for (int c = 0; c < out.cols; ++c) {
      if (out(r, c) <= 0) continue;
      for (int k = 0; k < 4; ++k) {
        const int rr = r + dr[k], cc = c + dc[k];
        if (rr < 0 || rr >= out.rows || cc < 0 || cc >= out.cols) continue;
        if (out(rr, cc) == 0 && mask(rr, cc)) {
          frontier.push_back({c, r});
          break;
        }
      }
    }
  for (int step = 0; step < max_steps && !frontier.empty(); ++step) {
    next.clear();
    for (const cv::Point& p : frontier) {
      for (int k = 0; k < 4; ++k) {
        const int rr = p.y + dr[k], cc = p.x + dc[k];
        if (rr < 0 || rr >= out.rows || cc < 0 || cc >= out.cols) continue;
        if (out(rr, cc) != 0 || !mask(rr, cc)) continue;
        out(rr, cc) = out(p.y, p.x);
        next.push_back({cc, rr});
      }
    }
    frontier.swap(next);
  }
  return out;
}

std::vector<ImageSegment> DescribeSegments(const cv::Mat1i& labels) {
  int max_label = 0;
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c) max_label = std::max(max_label, labels(r, c));
  // The convex hull of a region is the hull of its leftmost and rightmost pixel in every row:
  // collect only those (at most two a row) instead of every pixel.
  const size_t n = static_cast<size_t>(max_label) + 1;
  std::vector<int> area(n, 0), row_min(n), row_max(n), last_row(n, -1);
  std::vector<std::vector<cv::Point>> extremes(n);
  auto flush = [&](size_t l) {
    if (last_row[l] < 0) return;
    extremes[l].push_back({row_min[l], last_row[l]});
    if (row_max[l] != row_min[l]) extremes[l].push_back({row_max[l], last_row[l]});
  };
  for (int r = 0; r < labels.rows; ++r) {
    const int* row = labels[r];
    for (int c = 0; c < labels.cols; ++c) {
      const int v = row[c];
      if (v <= 0) continue;
      const size_t l = static_cast<size_t>(v);
      ++area[l];
      if (last_row[l] != r) {
        flush(l);
        last_row[l] = r;
        row_min[l] = row_max[l] = c;
      } else {
        row_max[l] = c;  // columns are visited in increasing order
      }
    }
  }
  for (size_t l = 1; l < n; ++l) flush(l);
  std::vector<ImageSegment> out;
  for (size_t l = 1; l < n; ++l) {
    if (area[l] == 0) continue;
    ImageSegment s;
    s.label = static_cast<int>(l);
    s.area_px = area[l];
    s.bbox = cv::boundingRect(extremes[l]);
    std::vector<cv::Point> hull;
    cv::convexHull(extremes[l], hull);
    s.rotated = cv::minAreaRect(hull);
    // +1: a rectangle over pixel centres is one pixel short of the pixels' extent.
    const double rect_area = (s.rotated.size.width + 1.0) * (s.rotated.size.height + 1.0);
    s.fill = rect_area > 0 ? std::min(1.0, s.area_px / rect_area) : 0.0;
    out.push_back(s);
  }
  return out;
}

WatershedResult SegmentWatershed(const ZNormalImage& image, const WatershedParams& params) {
  WatershedResult out;
  if (Status s = params.Validate(); !s.ok()) {
    out.status = s;
    return out;
  }
  if (image.znormal.empty()) {
    out.status = FailedPrecondition("watershed: empty z-normal image");
    return out;
  }
  const auto t0 = std::chrono::steady_clock::now();
  cv::Mat1b z8;
  image.znormal.convertTo(z8, CV_8U, 255.0);
  if (params.gaussian_px > 1)
    cv::GaussianBlur(z8, out.smoothed, cv::Size(params.gaussian_px, params.gaussian_px), 0);
  else
    out.smoothed = z8;

  double thr = params.threshold;
  if (thr == 0) {
    // Otsu over the non-empty pixels only (empty space would dominate the histogram).
    cv::Mat1b nonempty = z8 > 0;
    std::vector<uint8_t> values;
    values.reserve(static_cast<size_t>(cv::countNonZero(nonempty)));
    for (int r = 0; r < z8.rows; ++r)
      for (int c = 0; c < z8.cols; ++c)
        if (nonempty(r, c)) values.push_back(out.smoothed(r, c));
    if (values.empty()) {
      out.status = FailedPrecondition("watershed: the z-normal image has no data");
      return out;
    }
    cv::Mat1b column(static_cast<int>(values.size()), 1, values.data());
    cv::Mat1b dummy;
    thr = cv::threshold(column, dummy, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU) / 255.0;
    thr = std::max(thr, params.min_threshold);
  }
  out.threshold_used = thr;
  out.binary = out.smoothed > static_cast<uint8_t>(std::clamp(std::lround(thr * 255), 0L, 254L));
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  if (params.close_iterations > 0)
    cv::morphologyEx(out.binary, out.binary, cv::MORPH_CLOSE, kernel, cv::Point(-1, -1),
                     params.close_iterations);
  if (params.open_iterations > 0)
    cv::morphologyEx(out.binary, out.binary, cv::MORPH_OPEN, kernel, cv::Point(-1, -1),
                     params.open_iterations);
  // Depth edges stay background whatever the morphology did.
  out.binary.setTo(0, image.boundary);

  cv::distanceTransform(out.binary, out.distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  const float marker_px = static_cast<float>(params.marker_distance_m / image.pixel_size_m);
  cv::Mat1b peaks = out.distance > marker_px;
  cv::Mat1i markers;
  cv::connectedComponents(peaks, markers, 4, CV_32S);
  out.markers = markers;
  out.labels = FloodFromMarkers(markers, out.binary, out.distance);
  out.segments = DescribeSegments(out.labels);
  out.status = {};
  out.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace stevedore
