// The evidence method of PostProcess (PostProcessParams::Method::kEvidence): merge touching
// regions without an edge between them, split regions along slits, drop what cannot be a face.

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "core/parallel.hpp"
#include "vision/detect/postprocess_methods.hpp"
#include "vision/detect/regions.hpp"

namespace stevedore {

namespace {

/// What the merge test needs of a region: its pixel count, centroid and convex hull (the
/// extremes of any projection of a region lie on its hull, so the hull stands in for the
/// pixels exactly).
struct Region {
  int area = 0;
  cv::Point2f mean{0, 0};
  std::vector<cv::Point2f> hull;
};

/// The Region of the union of labels `members`.
Region MergedRegion(const LabelStats& st, const std::vector<int>& members) {
  Region out;
  double sx = 0, sy = 0;
  for (int l : members) {
    out.area += st.area[static_cast<size_t>(l)];
    sx += st.sx[static_cast<size_t>(l)], sy += st.sy[static_cast<size_t>(l)];
  }
  if (out.area == 0) return out;
  out.mean = {static_cast<float>(sx / out.area), static_cast<float>(sy / out.area)};
  std::vector<cv::Point2f> extremes;
  for (const cv::Point& q : UnionExtremes(st, members))
    extremes.emplace_back(static_cast<float>(q.x), static_cast<float>(q.y));
  cv::convexHull(extremes, out.hull);
  return out;
}

/// Share of foreground pixels on the cut between regions a and b: the line perpendicular to
/// the direction between their centroids, through the middle of the gap between their extents
/// along that direction, over the stretch where both regions face each other.
double CutLineForeground(const Region& a, const Region& b, const cv::Mat1b& binary) {
  if (a.hull.empty() || b.hull.empty()) return 0;
  const cv::Point2f ca = a.mean;
  cv::Point2f d = b.mean - ca;
  const float len = std::hypot(d.x, d.y);
  if (len < 1e-3f) return 0;
  d *= 1.0f / len;
  // Snap to the image axes when close: cartons are mostly axis aligned in the pile frame.
  if (std::abs(d.x) > 0.95f)
    d = {d.x > 0 ? 1.0f : -1.0f, 0};
  else if (std::abs(d.y) > 0.95f)
    d = {0, d.y > 0 ? 1.0f : -1.0f};
  const cv::Point2f perp(-d.y, d.x);
  float a_max = -1e9f, b_min = 1e9f, a_lo = 1e9f, a_hi = -1e9f, b_lo = 1e9f, b_hi = -1e9f;
  for (const auto& q : a.hull) {
    a_max = std::max(a_max, (q - ca).dot(d));
    a_lo = std::min(a_lo, (q - ca).dot(perp)), a_hi = std::max(a_hi, (q - ca).dot(perp));
  }
  for (const auto& q : b.hull) {
    b_min = std::min(b_min, (q - ca).dot(d));
    b_lo = std::min(b_lo, (q - ca).dot(perp)), b_hi = std::max(b_hi, (q - ca).dot(perp));
  }
  // Only the overlap of the two regions across the cut counts.
  const float lo = std::max(a_lo, b_lo), hi = std::min(a_hi, b_hi);
  if (hi - lo < 2) return 0;
  const float mid = 0.5f * (a_max + b_min);
  // A position along the cut counts as foreground only if the whole band +-kBand px across
  // the cut is foreground: a faint edge shows as scattered background pixels near the line.
  constexpr int kBand = 3;
  int total = 0, fg = 0;
  for (float s = lo; s <= hi; s += 1.0f) {
    bool inside = false, clear = true;
    for (int t = -kBand; t <= kBand; ++t) {
      const cv::Point2f q = ca + d * (mid + static_cast<float>(t)) + perp * s;
      const int c = static_cast<int>(std::lround(q.x)), r = static_cast<int>(std::lround(q.y));
      if (r < 0 || r >= binary.rows || c < 0 || c >= binary.cols) continue;
      inside = true;
      if (!binary(r, c)) clear = false;
    }
    if (!inside) continue;
    ++total;
    fg += clear ? 1 : 0;
  }
  return total ? static_cast<double>(fg) / total : 0.0;
}

/// Pixels of the union / area of the union's minimum rectangle (the hull of two hulls).
double UnionFill(const Region& a, const Region& b) {
  std::vector<cv::Point2f> px(a.hull);
  px.insert(px.end(), b.hull.begin(), b.hull.end());
  if (px.size() < 3) return 0;
  std::vector<cv::Point2f> hull;
  cv::convexHull(px, hull);
  const cv::RotatedRect rr = cv::minAreaRect(hull);
  const double area = (rr.size.width + 1.0) * (rr.size.height + 1.0);
  return area > 0 ? std::min(1.0, (a.area + b.area) / area) : 0.0;
}

/// Gap count of every row of mask m (0/1) as a horizontal cut: positions where m does not span
/// +-band rows, and (slits_only) has m within `reach` rows on both sides. `prefix` receives the
/// column prefix counts, padded by reach + 1 rows of zeros above and below (row r + pad holds
/// the count of m rows < r). Contiguous row loops, no bounds checks.
std::vector<int> RowGaps(
    const cv::Mat1b& m, int band, int reach, bool slits_only, cv::Mat1i& prefix) {
  const int h = m.rows, w = m.cols, pad = reach + 1;
  prefix = cv::Mat1i(h + 2 * pad + 1, w, 0);
  for (int r = 1; r < prefix.rows; ++r) {
    const int src = r - 1 - pad;
    const int* prev = prefix[r - 1];
    int* cur = prefix[r];
    if (src >= 0 && src < h) {
      const uint8_t* mr = m[src];
      for (int x = 0; x < w; ++x) cur[x] = prev[x] + mr[x];
    } else {
      for (int x = 0; x < w; ++x) cur[x] = prev[x];
    }
  }
  std::vector<int> gaps(static_cast<size_t>(h), 0);
  const int full = 2 * band + 1;
  for (int y = 0; y < h; ++y) {
    const int Y = y + pad;
    const int* lo_reach = prefix[Y - reach];
    const int* lo_band = prefix[Y - band];
    const int* hi_band = prefix[Y + band + 1];
    const int* hi_reach = prefix[Y + reach + 1];
    int count = 0;
    for (int x = 0; x < w; ++x) {
      const bool gap = hi_band[x] - lo_band[x] != full;
      const bool slit = lo_band[x] - lo_reach[x] > 0 && hi_reach[x] - hi_band[x] > 0;
      count += gap && (!slits_only || slit);
    }
    gaps[static_cast<size_t>(y)] = count;
  }
  return gaps;
}

/// The best straight cut through a region: in the frame of its minimum rectangle, the row or
/// column (at least min_part px from either end) with the largest share of positions that are
/// not region across +-band px. Returns false when no cut reaches min_gap or a part would be
/// too thin or not rectangular; else fills the two parts.
bool SplitRegion(const std::vector<cv::Point>& pts,
                 double min_gap,
                 int band,
                 double min_part,
                 double min_fill,
                 double any_gap_below_fill,
                 std::vector<cv::Point>& a,
                 std::vector<cv::Point>& b) {
  if (pts.size() < 16) return false;
  // The region's own mask over its bounding box: what the frames below sample.
  const cv::Rect box = cv::boundingRect(pts);
  cv::Mat1b own(box.size(), uint8_t{0});
  for (const cv::Point& q : pts) own(q.y - box.y, q.x - box.x) = 1;
  // Compact holes the region encloses count as region: a dent or a label inside a face leaves
  // a round or square hole, while the groove between two cartons is a long thin one (closed
  // at its ends where the footprints bridge it) or reaches the region's outline.
  {
    cv::Mat1b padded(box.height + 2, box.width + 2, uint8_t{0});
    own.copyTo(padded(cv::Rect(1, 1, box.width, box.height)));
    cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(2), nullptr, cv::Scalar(0), cv::Scalar(0), 4);
    cv::Mat1b holes = padded == 0;
    cv::Mat1i hole_labels, stats;
    cv::Mat1d centroids;
    const int n = cv::connectedComponentsWithStats(holes, hole_labels, stats, centroids, 4);
    std::vector<uint8_t> compact(static_cast<size_t>(n), 0);
    for (int k = 1; k < n; ++k) {
      const int w = stats(k, cv::CC_STAT_WIDTH), h = stats(k, cv::CC_STAT_HEIGHT);
      compact[static_cast<size_t>(k)] = std::max(w, h) <= 3 * std::min(w, h);
    }
    for (int r = 0; r < box.height; ++r)
      for (int c = 0; c < box.width; ++c)
        if (compact[static_cast<size_t>(hole_labels(r + 1, c + 1))]) own(r, c) = 1;
  }
  const cv::RotatedRect rr = PixelsMinRect(pts);
  const double whole_fill = RectFill(pts.size(), rr);
  // A cut position is a gap when the region does not span +-band across it. A kept region
  // (rectangular enough) counts only slits: gaps with region on both sides within `reach`
  // (a groove, not a notch left by occlusion); a region less rectangular than that counts
  // every gap (the missing quarter of an L of three cartons).
  const bool slits_only = whole_fill >= any_gap_below_fill;
  const int reach = band + static_cast<int>(std::ceil(0.5 * min_part));
  // The cut is searched in the frame of the minimum rectangle and in the image frame (the pile
  // frame: cartons stand on the floor; an L's minimum rectangle can be tilted).
  const cv::Point2f center = rr.center;
  struct Cut {
    double gap = 0;
    int pos = -1, x0 = 0, y0 = 0;
    bool horizontal = true;
    std::vector<cv::Point> local;
    /// Prefix counts of the region along the columns of the frame (down) and along its rows
    /// (right, transposed), padded by reach + 1 rows of zeros (RowGaps).
    cv::Mat1i down, right;
  };
  auto search = [&](double angle_deg) {
    Cut cut;
    const double ang = angle_deg * M_PI / 180;
    const double ca = std::cos(ang), sa = std::sin(ang);
    // Rectangle frame: (x, y) rotated by -angle about the rectangle centre, on a pixel grid.
    std::vector<cv::Point> local(pts.size());
    int x0 = INT32_MAX, x1 = INT32_MIN, y0 = INT32_MAX, y1 = INT32_MIN;
    for (size_t k = 0; k < pts.size(); ++k) {
      const double dx = pts[k].x - center.x, dy = pts[k].y - center.y;
      // Round to nearest (|v| < 2^15 px) without a libm call per pixel.
      const int lx = static_cast<int>(ca * dx + sa * dy + 32768.5) - 32768;
      const int ly = static_cast<int>(-sa * dx + ca * dy + 32768.5) - 32768;
      local[k] = {lx, ly};
      x0 = std::min(x0, lx), x1 = std::max(x1, lx), y0 = std::min(y0, ly), y1 = std::max(y1, ly);
    }
    const int w = x1 - x0 + 1, h = y1 - y0 + 1;
    if (std::max(w, h) < 2 * min_part) return cut;
    // The region in that frame, sampled from its own mask at each frame pixel (no holes, as a
    // forward mapping would leave), then prefix counts along columns and rows. No OpenCV
    // filters here: a call per region costs a thread-pool round trip (docs/detection.md).
    cv::Mat1b m(h, w, uint8_t{0});
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double lx = x + x0, ly = y + y0;
        const int c = static_cast<int>(ca * lx - sa * ly + center.x + 32768.5) - 32768;
        const int r = static_cast<int>(sa * lx + ca * ly + center.y + 32768.5) - 32768;
        if (r >= box.y && r < box.y + box.height && c >= box.x && c < box.x + box.width &&
            own(r - box.y, c - box.x))
          m(y, x) = 1;
      }
    cv::Mat1b mt(w, h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) mt(x, y) = m(y, x);
    const std::vector<int> row_gaps = RowGaps(m, band, reach, slits_only, cut.down);
    const std::vector<int> col_gaps = RowGaps(mt, band, reach, slits_only, cut.right);
    double best_gap = 0;
    int best_pos = -1, best_end = -1;
    bool best_horizontal = true;
    const int part = static_cast<int>(std::ceil(min_part));
    for (int y = part; y < h - part; ++y) {
      const double gap = row_gaps[static_cast<size_t>(y)] / static_cast<double>(w);
      if (gap > best_gap)
        best_gap = gap, best_pos = y, best_horizontal = true, best_end = y;
      else if (gap == best_gap && best_horizontal && best_end == y - 1)
        best_end = y;
    }
    for (int x = part; x < w - part; ++x) {
      const double gap = col_gaps[static_cast<size_t>(x)] / static_cast<double>(h);
      if (gap > best_gap)
        best_gap = gap, best_pos = x, best_horizontal = false, best_end = x;
      else if (gap == best_gap && !best_horizontal && best_end == x - 1)
        best_end = x;
    }
    best_pos = (best_pos + best_end) / 2;  // the middle of the widest gap, not its first edge
    cut.gap = best_gap, cut.pos = best_pos, cut.horizontal = best_horizontal;
    cut.x0 = x0, cut.y0 = y0;
    cut.local = std::move(local);
    return cut;
  };
  // Both frames' best cuts, the larger gap first; the first whose parts pass is taken.
  std::vector<Cut> cuts;
  cuts.push_back(search(rr.angle));
  if (std::abs(std::remainder(rr.angle, 90.0)) > 3.0) cuts.push_back(search(0.0));
  std::sort(cuts.begin(), cuts.end(), [](const Cut& p, const Cut& q) { return p.gap > q.gap; });
  for (const Cut& cut : cuts) {
    if (cut.pos < 0 || cut.gap < min_gap) continue;
    // Each pixel goes to its side of the cut, except a pixel of the thin band beside the cut
    // whose line across the cut has no more region on its side: that is the edge of the
    // other part (a cut one pixel off the groove would leave the neighbour a sliver).
    auto region_between = [&](int u, int va, int vb) {  // region pixels at v in [va, vb) on line u
      const cv::Mat1i& pre = cut.horizontal ? cut.down : cut.right;  // row v + pad, column u
      const int pad = reach + 1;
      va = std::clamp(va + pad, 0, pre.rows - 1), vb = std::clamp(vb + pad, 0, pre.rows - 1);
      return vb > va ? pre(vb, u) - pre(va, u) : 0;
    };
    a.clear(), b.clear();
    for (size_t k = 0; k < pts.size(); ++k) {
      const int x = cut.local[k].x - cut.x0, y = cut.local[k].y - cut.y0;
      const int v = cut.horizontal ? y : x, u = cut.horizontal ? x : y;
      bool first = v < cut.pos;
      if (first && v >= cut.pos - band && region_between(u, cut.pos - reach, cut.pos - band) == 0)
        first = false;
      else if (!first && v <= cut.pos + band &&
               region_between(u, cut.pos + band + 1, cut.pos + reach + 1) == 0)
        first = true;
      (first ? a : b).push_back(pts[k]);
    }
    if (CutPartIsFace(a, min_part, min_fill) && CutPartIsFace(b, min_part, min_fill)) return true;
  }
  return false;
}

/// Cuts pts along slits (SplitRegion), recursively (an L of three cartons takes two cuts):
/// the parts, the first of them where the region's label stays.
std::vector<std::vector<cv::Point>> SplitAlongSlits(std::vector<cv::Point> pts,
                                                    double pixel_m,
                                                    const PostProcessParams& params) {
  std::vector<std::vector<cv::Point>> parts;
  if (params.split_min_gap >= 1) {
    parts.push_back(std::move(pts));
    return parts;
  }
  const int band = std::max(1, static_cast<int>(std::lround(params.split_band_m / pixel_m)));
  const double min_part = params.min_side_m / pixel_m;
  struct Work {
    std::vector<cv::Point> pts;
    int depth;
  };
  std::vector<Work> work;
  work.push_back({std::move(pts), 0});
  while (!work.empty()) {
    Work w = std::move(work.back());
    work.pop_back();
    std::vector<cv::Point> a, b;
    if (w.depth > 3 || !SplitRegion(w.pts, params.split_min_gap, band, min_part, params.min_fill,
                                    params.split_any_gap_below_fill, a, b)) {
      parts.push_back(std::move(w.pts));
      continue;
    }
    work.push_back({std::move(b), w.depth + 1});
    work.push_back({std::move(a), w.depth + 1});
  }
  return parts;
}

}  // namespace

namespace post_internal {

PostProcessResult Evidence(const WatershedResult& ws,
                           const ZNormalImage& image,
                           const PostProcessParams& params) {
  PostProcessResult out;
  const cv::Mat1i& labels = ws.labels;
  int max_label = 0;
  for (const auto& s : ws.segments) max_label = std::max(max_label, s.label);
  const LabelStats st = ScanLabels(labels, max_label);
  const size_t n = st.n;
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  // Merge touching pairs without an edge between them, longest contact first, re-evaluating
  // on the merged labels so chains of pieces collapse. A merged region's contacts, pixel
  // count, centroid and hull follow from its labels' (the image as merged is never built).
  for (int round = 0; round < 4; ++round) {
    std::vector<int> root(n);
    for (size_t l = 0; l < n; ++l) root[l] = FindRoot(parent, static_cast<int>(l));
    std::vector<std::vector<int>> members(n);
    for (size_t l = 1; l < n; ++l)
      if (st.area[l] > 0) members[static_cast<size_t>(root[l])].push_back(static_cast<int>(l));
    std::vector<std::pair<std::pair<int, int>, int>> contacts;
    for (const LabelStats::Touch& t : st.touches) {
      const int ra = root[static_cast<size_t>(t.a)], rb = root[static_cast<size_t>(t.b)];
      if (ra != rb) contacts.push_back({{std::min(ra, rb), std::max(ra, rb)}, t.count});
    }
    std::sort(contacts.begin(), contacts.end());
    std::vector<std::pair<int, std::pair<int, int>>> pairs;
    for (const auto& [p, count] : contacts)
      if (!pairs.empty() && pairs.back().second == p)
        pairs.back().first += count;
      else
        pairs.push_back({count, p});
    std::sort(pairs.rbegin(), pairs.rend());
    std::vector<Region> regions(n);
    std::vector<uint8_t> described(n, 0), touched(n, 0);
    auto region = [&](int l) -> const Region& {
      if (!described[static_cast<size_t>(l)])
        regions[static_cast<size_t>(l)] = MergedRegion(st, members[static_cast<size_t>(l)]),
        described[static_cast<size_t>(l)] = 1;
      return regions[static_cast<size_t>(l)];
    };
    bool any = false;
    for (const auto& [count, p] : pairs) {
      if (count < 3 || touched[static_cast<size_t>(p.first)] ||
          touched[static_cast<size_t>(p.second)])
        continue;
      const Region& pa = region(p.first);
      const Region& pb = region(p.second);
      const double fg = CutLineForeground(pa, pb, ws.binary);
      if (fg < params.merge_line_foreground) continue;
      if (UnionFill(pa, pb) < params.merge_min_fill) continue;
      parent[static_cast<size_t>(p.second)] = p.first;
      touched[static_cast<size_t>(p.first)] = touched[static_cast<size_t>(p.second)] = 1;
      ++out.merged;
      any = true;
    }
    if (!any) break;
  }
  // Merged labels: roots in label order (as the thesis method's Relabel numbers them).
  std::vector<int> root_id(n, -1), merged_of(n, 0);
  int next = 1;
  for (size_t l = 1; l < n; ++l) {
    int& id = root_id[static_cast<size_t>(FindRoot(parent, static_cast<int>(l)))];
    if (id < 0) id = next++;
    merged_of[l] = id;
  }
  std::vector<std::vector<int>> members(static_cast<size_t>(next));
  int max_merged = 0;  // the largest merged label with pixels
  for (size_t l = 1; l < n; ++l)
    if (st.area[l] > 0) {
      members[static_cast<size_t>(merged_of[l])].push_back(static_cast<int>(l));
      max_merged = std::max(max_merged, merged_of[l]);
    }
  std::vector<int> regions;  // merged labels with pixels, in order
  for (int m = 1; m < next; ++m)
    if (!members[static_cast<size_t>(m)].empty()) regions.push_back(m);
  // Per merged region (all cores): its pixels in raster order, from its rows' extent in the
  // watershed labels; the slit split; each part's rectangle and fill.
  std::vector<std::vector<std::vector<cv::Point>>> parts(regions.size());
  std::vector<std::vector<ImageSegment>> part_segs(regions.size());
  ParallelTasks(regions.size(), 0, [&](size_t k) {
    const int m = regions[k];
    const std::vector<cv::Point> rows = UnionExtremes(st, members[static_cast<size_t>(m)]);
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < rows.size(); ++i) {
      const int y = rows[i].y, c0 = rows[i].x;
      const int c1 = i + 1 < rows.size() && rows[i + 1].y == y ? rows[++i].x : c0;
      const int* row = labels[y];
      for (int c = c0; c <= c1; ++c)
        if (row[c] > 0 && row[c] <= max_label && merged_of[static_cast<size_t>(row[c])] == m)
          pts.push_back({c, y});
    }
    parts[k] = SplitAlongSlits(std::move(pts), image.pixel_size_m, params);
    for (const auto& part : parts[k]) part_segs[k].push_back(DescribeRegion(0, part));
  });
  // Labels as LabelCutParts gives them: a region's first part keeps its label, the further
  // parts get the next labels above the largest, region by region. Segments in label order.
  std::vector<ImageSegment*> by_label;
  for (size_t k = 0; k < regions.size(); ++k) {
    part_segs[k][0].label = regions[k];
    by_label.push_back(&part_segs[k][0]);
  }
  int max_part = max_merged;
  for (size_t k = 0; k < regions.size(); ++k)
    for (size_t j = 1; j < part_segs[k].size(); ++j) {
      part_segs[k][j].label = ++max_part;
      by_label.push_back(&part_segs[k][j]);
      ++out.split;
    }
  // Drop what cannot be a carton face; the rest numbered 1.. in label order, every label up
  // to the largest counted (as the thesis method's Relabel does).
  const double min_side_px = params.min_side_m / image.pixel_size_m;
  const int max_seg = by_label.empty() ? 0 : by_label.back()->label;
  std::vector<int> final_of(static_cast<size_t>(max_seg) + 1, -1);
  for (const ImageSegment* s : by_label) {
    const double side = std::min(s->rotated.size.width, s->rotated.size.height) + 1.0;
    if (side < min_side_px || s->fill < params.min_fill) {
      final_of[static_cast<size_t>(s->label)] = 0;
      ++out.dropped;
    }
  }
  next = 1;
  for (size_t l = 1; l < final_of.size(); ++l) final_of[l] = final_of[l] == 0 ? 0 : next++;
  for (const ImageSegment* s : by_label) {
    const int f = final_of[static_cast<size_t>(s->label)];
    if (f == 0) continue;
    out.segments.push_back(*s);
    out.segments.back().label = f;
  }
  out.labels = cv::Mat1i(labels.size(), 0);
  ParallelTasks(regions.size(), 0, [&](size_t k) {
    for (size_t j = 0; j < parts[k].size(); ++j) {
      const int f = final_of[static_cast<size_t>(part_segs[k][j].label)];
      if (f > 0)
        for (const cv::Point& q : parts[k][j]) out.labels(q.y, q.x) = f;
    }
  });
  return out;
}

}  // namespace post_internal

}  // namespace stevedore
