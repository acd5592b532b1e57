#include "vision/detect/regions.hpp"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "core/parallel.hpp"

namespace stevedore {

namespace {

/// A region's entry from the leftmost and rightmost pixel of each of its rows (one point for
/// a row of one pixel), in row order: the convex hull of these is the hull of all its pixels.
ImageSegment Describe(int label, int area, const std::vector<cv::Point>& extremes) {
  ImageSegment s;
  s.label = label;
  s.area_px = area;
  s.bbox = cv::boundingRect(extremes);
  std::vector<cv::Point> hull;
  cv::convexHull(extremes, hull);
  s.rotated = cv::minAreaRect(hull);
  // +1: a rectangle over pixel centres is one pixel short of the pixels' extent.
  const double rect_area = (s.rotated.size.width + 1.0) * (s.rotated.size.height + 1.0);
  s.fill = rect_area > 0 ? std::min(1.0, s.area_px / rect_area) : 0.0;
  return s;
}

}  // namespace

ImageSegment DescribeRegion(int label, const std::vector<cv::Point>& pts) {
  std::vector<cv::Point> extremes;
  for (size_t k = 0; k < pts.size();) {
    size_t e = k;
    while (e + 1 < pts.size() && pts[e + 1].y == pts[k].y) ++e;
    extremes.push_back(pts[k]);
    if (e != k) extremes.push_back(pts[e]);
    k = e + 1;
  }
  return Describe(label, static_cast<int>(pts.size()), extremes);
}

std::vector<ImageSegment> DescribeSegments(const cv::Mat1i& labels) {
  // Row bands on all cores, each with its own areas and row extremes per label; a label's
  // extremes are its bands' in band order, the sequence one raster scan gives.
  const int nbands = std::clamp(labels.rows / 32, 1, 8);
  struct Band {
    std::vector<int> area;
    std::vector<std::vector<cv::Point>> extremes;
  };
  std::vector<Band> bands(static_cast<size_t>(nbands));
  ParallelTasks(bands.size(), 0, [&](size_t b) {
    const int r0 = static_cast<int>(labels.rows * b / bands.size());
    const int r1 = static_cast<int>(labels.rows * (b + 1) / bands.size());
    Band& band = bands[b];
    for (int r = r0; r < r1; ++r) {
      const int* row = labels[r];
      for (int c = 0; c < labels.cols;) {
        const int v = row[c];
        if (v <= 0) {
          ++c;
          continue;
        }
        int e = c + 1;  // the run of v in this row
        while (e < labels.cols && row[e] == v) ++e;
        const size_t l = static_cast<size_t>(v);
        if (l >= band.area.size()) band.area.resize(l + 1, 0), band.extremes.resize(l + 1);
        std::vector<cv::Point>& ex = band.extremes[l];
        AddRunToRowExtremes(ex, band.area[l] > 0, c, e, r);
        band.area[l] += e - c;
        c = e;
      }
    }
  });
  size_t n = 0;
  for (const Band& band : bands) n = std::max(n, band.area.size());
  std::vector<int> present;
  for (size_t l = 1; l < n; ++l)
    for (const Band& band : bands)
      if (l < band.area.size() && band.area[l] > 0) {
        present.push_back(static_cast<int>(l));
        break;
      }
  std::vector<ImageSegment> out(present.size());
  ParallelTasks(present.size(), 0, [&](size_t k) {
    const size_t l = static_cast<size_t>(present[k]);
    int area = 0;
    std::vector<cv::Point> extremes;
    for (const Band& band : bands) {
      if (l >= band.area.size()) continue;
      area += band.area[l];
      extremes.insert(extremes.end(), band.extremes[l].begin(), band.extremes[l].end());
    }
    out[k] = Describe(present[k], area, extremes);
  });
  return out;
}

int FindRoot(std::vector<int>& parent, int x) {
  while (parent[static_cast<size_t>(x)] != x)
    x = parent[static_cast<size_t>(x)] =
        parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
  return x;
}

LabelStats ScanLabels(const cv::Mat1i& labels, int max_label) {
  LabelStats st;
  const size_t n = static_cast<size_t>(max_label) + 1;
  st.n = n;
  const int rows = labels.rows, cols = labels.cols;
  // Dense pair counts per band (a few hundred labels at most); above 1024 labels one band
  // only, so that the memory stays one n x n table.
  const int nbands = n > 1024 ? 1 : std::clamp(rows / 32, 1, 8);
  struct Band {
    std::vector<int> area, pairs;
    std::vector<double> sx, sy;
    std::vector<std::vector<cv::Point>> extremes;
  };
  std::vector<Band> bands(static_cast<size_t>(nbands));
  auto valid = [max_label](int v) { return v > 0 && v <= max_label; };
  ParallelTasks(bands.size(), 0, [&](size_t b) {
    Band& band = bands[b];
    band.area.assign(n, 0), band.pairs.assign(n * n, 0);
    band.sx.assign(n, 0.0), band.sy.assign(n, 0.0);
    band.extremes.resize(n);
    auto touch = [&](int p, int q) {
      band.pairs[static_cast<size_t>(std::min(p, q)) * n + static_cast<size_t>(std::max(p, q))]++;
    };
    const int r0 = static_cast<int>(rows * b / bands.size());
    const int r1 = static_cast<int>(rows * (b + 1) / bands.size());
    for (int r = r0; r < r1; ++r) {
      const int* row = labels[r];
      const int* below = r + 1 < rows ? labels[r + 1] : nullptr;
      for (int c = 0; c < cols;) {
        const int v = row[c];
        if (!valid(v)) {
          ++c;
          continue;
        }
        int e = c + 1;  // the run of v in this row: [c, e)
        while (e < cols && row[e] == v) ++e;
        if (e < cols && valid(row[e])) touch(v, row[e]);
        if (below)
          for (int x = c; x < e; ++x)
            if (valid(below[x]) && below[x] != v) touch(v, below[x]);
        const size_t l = static_cast<size_t>(v);
        std::vector<cv::Point>& ex = band.extremes[l];
        AddRunToRowExtremes(ex, band.area[l] > 0, c, e, r);
        const int len = e - c;
        band.area[l] += len;
        band.sx[l] += 0.5 * static_cast<double>(len) * (c + e - 1);  // c + ... + e - 1, exact
        band.sy[l] += static_cast<double>(len) * r;
        c = e;
      }
    }
  });
  st.area.assign(n, 0), st.sx.assign(n, 0.0), st.sy.assign(n, 0.0);
  st.extremes.resize(n);
  for (const Band& band : bands)
    for (size_t l = 1; l < n; ++l) {
      st.area[l] += band.area[l], st.sx[l] += band.sx[l], st.sy[l] += band.sy[l];
      st.extremes[l].insert(st.extremes[l].end(), band.extremes[l].begin(), band.extremes[l].end());
    }
  for (size_t a = 1; a < n; ++a)
    for (size_t b = a + 1; b < n; ++b) {
      int count = 0;
      for (const Band& band : bands) count += band.pairs[a * n + b];
      if (count) st.touches.push_back({static_cast<int>(a), static_cast<int>(b), count});
    }
  return st;
}

std::vector<cv::Point> UnionExtremes(const LabelStats& st, const std::vector<int>& members) {
  if (members.size() == 1) return st.extremes[static_cast<size_t>(members[0])];
  int y0 = INT32_MAX, y1 = INT32_MIN;
  for (int l : members) {
    const auto& ex = st.extremes[static_cast<size_t>(l)];
    if (ex.empty()) continue;
    y0 = std::min(y0, ex.front().y), y1 = std::max(y1, ex.back().y);
  }
  std::vector<cv::Point> out;
  if (y0 > y1) return out;
  std::vector<int> lo(static_cast<size_t>(y1 - y0 + 1), INT32_MAX),
      hi(static_cast<size_t>(y1 - y0 + 1), INT32_MIN);
  for (int l : members)
    for (const cv::Point& q : st.extremes[static_cast<size_t>(l)]) {
      const size_t y = static_cast<size_t>(q.y - y0);
      lo[y] = std::min(lo[y], q.x), hi[y] = std::max(hi[y], q.x);
    }
  for (int y = y0; y <= y1; ++y) {
    const size_t k = static_cast<size_t>(y - y0);
    if (lo[k] > hi[k]) continue;
    out.push_back({lo[k], y});
    if (hi[k] != lo[k]) out.push_back({hi[k], y});
  }
  return out;
}

namespace {

/// The leftmost and rightmost pixel of every row of `pts` (pixels in row-major order, as the
/// label scans collect them): the convex hull of these is the hull of all pixels, at a
/// fraction of the cost (a carton face is ~40 k pixels, ~400 rows).
std::vector<cv::Point> RowExtremes(const std::vector<cv::Point>& pts) {
  std::vector<cv::Point> out;
  for (size_t k = 0; k < pts.size();) {
    size_t e = k;
    while (e + 1 < pts.size() && pts[e + 1].y == pts[k].y) ++e;
    out.push_back(pts[k]);
    if (e != k) out.push_back(pts[e]);
    k = e + 1;
  }
  return out;
}

}  // namespace

cv::RotatedRect PixelsMinRect(const std::vector<cv::Point>& pts) {
  std::vector<cv::Point> hull;
  cv::convexHull(RowExtremes(pts), hull);
  return cv::minAreaRect(hull);
}

double RectFill(size_t count, const cv::RotatedRect& rr) {
  const double area = (rr.size.width + 1.0) * (rr.size.height + 1.0);
  return area > 0 ? std::min(1.0, static_cast<double>(count) / area) : 0.0;
}

bool CutPartIsFace(const std::vector<cv::Point>& pts, double min_part, double min_fill) {
  if (pts.size() < 16) return false;
  const cv::RotatedRect rr = PixelsMinRect(pts);
  return std::min(rr.size.width, rr.size.height) + 1.0 >= min_part &&
         RectFill(pts.size(), rr) >= min_fill;
}

int LabelCutParts(const std::vector<std::vector<std::vector<cv::Point>>>& parts,
                  int max_label,
                  cv::Mat1i& labels) {
  int cuts = 0;
  for (const auto& region : parts)
    for (size_t j = 1; j < region.size(); ++j) {
      const int fresh = ++max_label;
      for (const cv::Point& q : region[j]) labels(q.y, q.x) = fresh;
      ++cuts;
    }
  return cuts;
}

}  // namespace stevedore
