#include "vision/detect/projection.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"

namespace stevedore {

Status ProjectionParams::Validate() const {
  if (Status s = CheckParams(ProjectionParamTable(), *this, "projection."); !s.ok()) return s;
  if (footprint_px % 2 == 0)
    return OutOfRange("projection.footprint_px = " + std::to_string(footprint_px) +
                      ", must be odd");
  if (edge_window_px % 2 == 0)
    return OutOfRange("projection.edge_window_px = " + std::to_string(edge_window_px) +
                      ", must be odd");
  return {};
}

namespace {

constexpr float kEmpty = -1e9f;

/// Counts of points in 2 cm cells of the face plane.
struct DensityGrid {
  static constexpr double kCell = 0.02;
  double u0 = 0, v0 = 0;
  int nu = 0, nv = 0;
  std::vector<int> count;
  DensityGrid(double umin, double umax, double vmin, double vmax) : u0(umin), v0(vmin) {
    nu = static_cast<int>((umax - umin) / kCell) + 1;
    nv = static_cast<int>((vmax - vmin) / kCell) + 1;
    count.assign(static_cast<size_t>(nu) * static_cast<size_t>(nv), 0);
  }
  size_t Cell(float u, float v) const {
    const int a = std::clamp(static_cast<int>((u - u0) / kCell), 0, nu - 1);
    const int b = std::clamp(static_cast<int>((v - v0) / kCell), 0, nv - 1);
    return static_cast<size_t>(b) * static_cast<size_t>(nu) + static_cast<size_t>(a);
  }
  /// Mean spacing of the points in a cell [m].
  double Spacing(size_t cell) const { return kCell / std::sqrt(std::max(1, count[cell])); }
};

/// Median spacing of face points: area per point in each well-filled 2 cm cell. Independent
/// of point order and of organisation.
double MeasureSpacing(const DensityGrid& face) {
  std::vector<double> s;
  for (size_t k = 0; k < face.count.size(); ++k)
    if (face.count[k] >= 4) s.push_back(face.Spacing(k));
  if (s.empty()) return 0.0;
  auto mid = s.begin() + static_cast<std::ptrdiff_t>(s.size() / 2);
  std::nth_element(s.begin(), mid, s.end());
  return *mid;
}

/// Gives a dead buffer's memory back to the heap now, not at the end of the function: in a fresh
/// process every page of the stage's peak is a first-touch page fault (the peak is what the
/// next stages reuse), so the peak is kept low.
template <typename T>
void Release(std::vector<T>& v) {
  std::vector<T>().swap(v);
}

/// The points that the projection keeps (valid, with a normal, between front_m in front of
/// the face plane and behind_m behind it), in the pile frame, in scan order: their scan
/// index, face coordinates u, v, height h above the face, z-normal and whether they vote as
/// edge points; and the bounds of u and v.
struct PilePoints {
  std::vector<uint32_t> kept;
  std::vector<float> u, v, h, zn;
  std::vector<uint8_t> edge_point;
  struct Bounds {
    float umin = std::numeric_limits<float>::infinity(), umax = -umin;
    float vmin = umin, vmax = -umin;
  } bounds;
};

PilePoints ToPileFrame(const Scan& scan,
                       const Normals& normals,
                       const PileFrame& frame,
                       const ProjectionParams& params) {
  const Eigen::Matrix3f R = frame.T_sensor_pile.linear().transpose().cast<float>();
  const Eigen::Vector3f t = frame.T_sensor_pile.translation().cast<float>();
  const Eigen::Vector3f f = frame.T_sensor_pile.linear().col(2).cast<float>();

  // Points in the pile frame, in blocks on all cores. Every block writes its kept points
  // into its own slice of arrays allocated here (no allocation on the worker threads), then
  // the slices are moved down in block order, so the result is in scan order and does not
  // depend on the number of threads.
  const size_t n = scan.size();
  constexpr size_t kBlock = size_t{1} << 16;
  const size_t blocks = (n + kBlock - 1) / kBlock;
  PilePoints out;
  std::vector<uint32_t>& kept = out.kept;
  std::vector<float>&u = out.u, &v = out.v, &h = out.h, &zn = out.zn;
  std::vector<uint8_t>& edge_point = out.edge_point;
  // assign, not resize: resize trips a GCC 12 -Wnull-dereference false positive.
  kept.assign(n, 0), u.assign(n, 0.0f), v.assign(n, 0.0f), h.assign(n, 0.0f), zn.assign(n, 0.0f);
  edge_point.assign(n, 0);
  struct BlockStats : PilePoints::Bounds {
    size_t count = 0;
  };
  std::vector<BlockStats> stats(blocks);
  const float edge_curvature = static_cast<float>(params.edge_curvature);
  const float edge_znormal = static_cast<float>(params.edge_znormal);
  const float front = static_cast<float>(params.front_m),
              behind = static_cast<float>(params.behind_m);
  ParallelTasks(blocks, 0, [&](size_t b) {
    const size_t i0 = b * kBlock, i1 = std::min(n, i0 + kBlock);
    BlockStats st;
    size_t o = i0;
    for (size_t i = i0; i < i1; ++i) {
      if (!scan.IsValid(i) || !std::isfinite(normals.normal[i].x())) continue;
      const Eigen::Vector3f q = R * ((*scan.points)[i].getVector3fMap() - t);
      if (q.z() > front || q.z() < -behind) continue;
      const float z = std::clamp(normals.normal[i].dot(f), 0.0f, 1.0f);
      kept[o] = static_cast<uint32_t>(i);
      u[o] = q.x(), v[o] = q.y(), h[o] = q.z(), zn[o] = z;
      edge_point[o] = normals.curvature[i] > edge_curvature || z < edge_znormal;
      st.umin = std::min(st.umin, q.x()), st.umax = std::max(st.umax, q.x());
      st.vmin = std::min(st.vmin, q.y()), st.vmax = std::max(st.vmax, q.y());
      ++o;
    }
    st.count = o - i0;
    stats[b] = st;
  });
  PilePoints::Bounds& all_stats = out.bounds;
  {
    size_t total = 0;
    for (size_t b = 0; b < blocks; ++b) {
      const BlockStats& st = stats[b];
      const size_t src = b * kBlock;
      if (src != total && st.count > 0) {  // down, in block order: never over unread slices
        std::memmove(&kept[total], &kept[src], st.count * sizeof(uint32_t));
        std::memmove(&u[total], &u[src], st.count * sizeof(float));
        std::memmove(&v[total], &v[src], st.count * sizeof(float));
        std::memmove(&h[total], &h[src], st.count * sizeof(float));
        std::memmove(&zn[total], &zn[src], st.count * sizeof(float));
        std::memmove(&edge_point[total], &edge_point[src], st.count);
      }
      total += st.count;
      all_stats.umin = std::min(all_stats.umin, st.umin),
      all_stats.umax = std::max(all_stats.umax, st.umax);
      all_stats.vmin = std::min(all_stats.vmin, st.vmin),
      all_stats.vmax = std::max(all_stats.vmax, st.vmax);
    }
    kept.resize(total), u.resize(total), v.resize(total), h.resize(total), zn.resize(total);
    edge_point.resize(total);
  }
  return out;
}

/// The edge vote over a window: a pixel is an edge where, in the edge_window_px window around
/// it, at least 2 and at least edge_share of the painting points are edge points; then, with
/// edge_min_length_m, only pixels of horizontal or vertical runs that long stay.
cv::Mat1b VoteEdges(const cv::Mat1f& edge_count,
                    const cv::Mat1f& all_count,
                    const ProjectionParams& params,
                    double px) {
  const int rows = edge_count.rows, cols = edge_count.cols;
  const cv::Size win(params.edge_window_px, params.edge_window_px);
  // Window sums in row bands on all cores (OpenCV's box filter runs on one): a band's
  // filter reads the rows beyond it from the whole image (ROI, not BORDER_ISOLATED), and
  // sums of small integer counts are exact in float, so the bands change nothing.
  cv::Mat1f e(rows, cols), a(rows, cols);
  cv::Mat1b edges(rows, cols, uint8_t{0});
  const float share = static_cast<float>(params.edge_share);
  ParallelBlocks(static_cast<size_t>(rows), 0, [&](size_t r0, size_t r1) {
    const cv::Range band(static_cast<int>(r0), static_cast<int>(r1));
    cv::Mat eb = e.rowRange(band), ab = a.rowRange(band);
    cv::boxFilter(edge_count.rowRange(band), eb, CV_32F, win, cv::Point(-1, -1), false,
                  cv::BORDER_CONSTANT);
    cv::boxFilter(all_count.rowRange(band), ab, CV_32F, win, cv::Point(-1, -1), false,
                  cv::BORDER_CONSTANT);
    for (int r = static_cast<int>(r0); r < static_cast<int>(r1); ++r) {
      const float *er = e.ptr<float>(r), *ar = a.ptr<float>(r);
      uint8_t* out = edges.ptr<uint8_t>(r);
      for (int c = 0; c < cols; ++c)
        if (er[c] >= 2.0f && er[c] >= share * ar[c]) out[c] = 255;
    }
  });
  if (params.edge_min_length_m > 0) {
    // Grooves and edges are lines; noise gives blobs. Keep edge pixels that belong to a
    // horizontal or vertical run at least edge_min_length_m long.
    const int len = std::max(3, static_cast<int>(std::lround(params.edge_min_length_m / px)) | 1);
    cv::Mat1b horizontal, vertical;
    cv::morphologyEx(edges, horizontal, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_RECT, cv::Size(len, 1)));
    cv::morphologyEx(edges, vertical, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_RECT, cv::Size(1, len)));
    edges = horizontal | vertical;
  }
  return edges;
}

/// Depth edges: marks `boundary` where a pixel's front surface differs from a 4-neighbour's by
/// more than depth_edge_m (both non-empty), sets z-normal 0 on those and on the `edges`
/// pixels, and turns the empty depth pixels into NaN.
cv::Mat1b MarkDepthEdges(cv::Mat1f& depth,
                         const cv::Mat1b& edges,
                         double depth_edge_m,
                         cv::Mat1f& z) {
  const int rows = depth.rows, cols = depth.cols;
  // Each pixel decides for itself, so the rows go to both cores.
  cv::Mat1b boundary(rows, cols, uint8_t{0});
  const float edge = static_cast<float>(depth_edge_m);
  ParallelBlocks(static_cast<size_t>(rows), 0, [&](size_t r0, size_t r1) {
    for (int r = static_cast<int>(r0); r < static_cast<int>(r1); ++r) {
      const float* d = depth.ptr<float>(r);
      const float* above = r > 0 ? depth.ptr<float>(r - 1) : nullptr;
      const float* below = r + 1 < rows ? depth.ptr<float>(r + 1) : nullptr;
      uint8_t* b = boundary.ptr<uint8_t>(r);
      const uint8_t* edge_row = edges.ptr<uint8_t>(r);
      float* zr = z.ptr<float>(r);
      auto steps = [&](float nb, float here) { return nb != kEmpty && std::abs(here - nb) > edge; };
      for (int c = 0; c < cols; ++c) {
        const bool step =
            d[c] != kEmpty &&
            ((c + 1 < cols && steps(d[c + 1], d[c])) || (c > 0 && steps(d[c - 1], d[c])) ||
             (below && steps(below[c], d[c])) || (above && steps(above[c], d[c])));
        if (step) b[c] = 255;
        if (step || edge_row[c]) zr[c] = 0.0f;
      }
    }
  });
  ParallelBlocks(static_cast<size_t>(rows), 0, [&](size_t r0, size_t r1) {
    for (int r = static_cast<int>(r0); r < static_cast<int>(r1); ++r) {
      float* d = depth.ptr<float>(r);
      for (int c = 0; c < cols; ++c)
        if (d[c] == kEmpty) d[c] = std::numeric_limits<float>::quiet_NaN();
    }
  });
  return boundary;
}

}  // namespace

ZNormalImage ProjectZNormals(const Scan& scan,
                             const Normals& normals,
                             const PileFrame& frame,
                             const ProjectionParams& params) {
  if (Status s = params.Validate(); !s.ok()) return Failed<ZNormalImage>(s);
  if (!frame.status.ok())
    return Failed<ZNormalImage>(
        FailedPrecondition("projection needs a pile frame: " + frame.status.message()));
  if (normals.normal.size() != scan.size())
    return Failed<ZNormalImage>(InvalidArgument("projection: normals do not belong to this scan"));
  const auto t0 = std::chrono::steady_clock::now();
  ZNormalImage img;
  img.T_sensor_pile = frame.T_sensor_pile;
  const size_t n = scan.size();
  PilePoints points = ToPileFrame(scan, normals, frame, params);
  std::vector<uint32_t>& kept = points.kept;
  std::vector<float>&u = points.u, &v = points.v, &h = points.h, &zn = points.zn;
  std::vector<uint8_t>& edge_point = points.edge_point;
  const PilePoints::Bounds& all_stats = points.bounds;
  img.point_pixel.assign(n, -1);
  img.point_front.assign(n, 0);
  if (kept.empty())
    return Failed<ZNormalImage>(FailedPrecondition("projection: no point lies near the pile face"));

  const float umin = all_stats.umin, umax = all_stats.umax;
  const float vmin = all_stats.vmin, vmax = all_stats.vmax;
  // Cell counts on both cores: a grid per block of points, summed (integers: exact).
  DensityGrid face(umin, umax, vmin, vmax), all = face;
  {
    const int threads = ResolveThreads(0);
    std::vector<DensityGrid> face_t(static_cast<size_t>(threads), face), all_t = face_t;
    const size_t chunk = (kept.size() + face_t.size() - 1) / face_t.size();
    ParallelTasks(face_t.size(), threads, [&](size_t tb) {
      const size_t k0 = std::min(kept.size(), tb * chunk), k1 = std::min(kept.size(), k0 + chunk);
      DensityGrid &fg = face_t[tb], &ag = all_t[tb];
      for (size_t k = k0; k < k1; ++k) {
        const size_t cell = ag.Cell(u[k], v[k]);
        ag.count[cell]++;
        if (std::abs(h[k]) <= 0.05f && zn[k] >= 0.9f) fg.count[cell]++;
      }
    });
    for (size_t tb = 0; tb < face_t.size(); ++tb)
      for (size_t c = 0; c < face.count.size(); ++c)
        face.count[c] += face_t[tb].count[c], all.count[c] += all_t[tb].count[c];
  }
  img.spacing_m = MeasureSpacing(face);
  double px = params.pixel_size_m;
  if (px == 0) {
    if (img.spacing_m <= 0)
      return Failed<ZNormalImage>(
          FailedPrecondition("projection: cannot measure the point spacing"));
    px = std::clamp(params.pixel_per_spacing * img.spacing_m, 0.0015, 0.010);
  }
  img.pixel_size_m = px;
  img.u_min = umin;
  img.v_max = vmax;
  const int cols = static_cast<int>(std::floor((umax - umin) / px)) + 1;
  const int rows = static_cast<int>(std::floor((vmax - vmin) / px)) + 1;
  if (cols > params.max_image_side || rows > params.max_image_side)
    return Failed<ZNormalImage>(ResourceExhausted(
        "projection: image would be " + std::to_string(cols) + " x " + std::to_string(rows) +
        " px (max " + std::to_string(params.max_image_side) +
        "); the cloud is too wide or the pixel too small"));

  std::vector<int32_t> pix(kept.size());
  ParallelBlocks(kept.size(), 0, [&](size_t k0, size_t k1) {
    for (size_t k = k0; k < k1; ++k) {
      const int c = std::min(cols - 1, static_cast<int>((u[k] - img.u_min) / px));
      const int r = std::min(rows - 1, static_cast<int>((img.v_max - v[k]) / px));
      pix[k] = r * cols + c;
    }
  });
  // The scatters from points into pixels, on all cores: each thread owns a range of pixels
  // and visits, in scan order, the points that land in it. Every pixel sees its points in
  // the same order as in one pass, so the images and the index are the same.
  const size_t num_pixels = static_cast<size_t>(rows) * static_cast<size_t>(cols);
  auto scatter = [&](auto&& fn) {
    ParallelBlocks(num_pixels, 0, [&](size_t lo, size_t hi) {
      for (size_t k = 0; k < pix.size(); ++k) {
        const size_t p = static_cast<size_t>(pix[k]);
        if (p >= lo && p < hi) fn(k, p);
      }
    });
  };

  // Footprint per point: k, or (adaptive) the local spacing in pixels, odd, >= k.
  const int k0 = params.footprint_px;
  // Per-point loops index the images by the flat pixel index (no division per point): every
  // image here is freshly allocated, hence continuous (checked below).
  cv::Mat1f depth0(rows, cols, kEmpty), depth;
  {
    // The same pass counts the points of each pixel for the pixel -> points index.
    float* d0 = depth0.ptr<float>();
    img.pixel_offsets.assign(num_pixels + 1, 0);
    uint32_t* counts = img.pixel_offsets.data() + 1;
    scatter([&](size_t k, size_t p) {
      d0[p] = std::max(d0[p], h[k]);
      counts[p]++;
    });
  }
  for (size_t p = 1; p < img.pixel_offsets.size(); ++p)
    img.pixel_offsets[p] += img.pixel_offsets[p - 1];
  // Pixel -> points index (CSR, points in scan order within a pixel), filled by the paint
  // pass below, which visits every pixel's points in scan order.
  img.pixel_points.resize(kept.size());
  std::vector<uint32_t> fill(img.pixel_offsets.begin(), img.pixel_offsets.end() - 1);
  std::vector<int> footprint;
  if (params.adaptive_footprint) {
    // Local spacing from the density in the 2 cm cell of each point.
    footprint.assign(kept.size(),
                     1);  // (resize() trips a GCC 12 -Wnull-dereference false positive)
    for (size_t k = 0; k < kept.size(); ++k) {
      const double s = all.Spacing(all.Cell(u[k], v[k]));
      int side = static_cast<int>(std::ceil(1.5 * s / px));
      side = std::clamp(side | 1, 1, 31);
      footprint[k] = std::max(1, std::min(side, 2 * k0 + 1));
    }
    depth = cv::Mat1f(rows, cols, kEmpty);
    for (size_t k = 0; k < kept.size(); ++k) {
      const int r = pix[k] / cols, c = pix[k] % cols, half = footprint[k] / 2;
      for (int rr = std::max(0, r - half); rr <= std::min(rows - 1, r + half); ++rr)
        for (int cc = std::max(0, c - half); cc <= std::min(cols - 1, c + half); ++cc)
          depth(rr, cc) = std::max(depth(rr, cc), h[k]);
    }
  } else {
    // Max over k x k footprints == dilation of the centre image by a k x k box.
    cv::dilate(depth0, depth, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k0, k0)));
  }
  depth0.release();

  // Density equalisation (thesis 4.1.1): where the local spacing is below the target, only a
  // share (spacing / target)^2 of the points paints the image. The choice hashes the point's
  // position, so it does not depend on the point order.
  std::vector<uint8_t> paint;
  if (params.equalise_spacing_m > 0) {
    paint.assign(kept.size(), 1);
    for (size_t k = 0; k < kept.size(); ++k) {
      const double s = all.Spacing(all.Cell(u[k], v[k]));
      if (s >= params.equalise_spacing_m) continue;
      const double keep = (s / params.equalise_spacing_m) * (s / params.equalise_spacing_m);
      uint32_t bits[3];
      std::memcpy(&bits[0], &u[k], 4), std::memcpy(&bits[1], &v[k], 4),
          std::memcpy(&bits[2], &h[k], 4);
      uint64_t x = (static_cast<uint64_t>(bits[0]) << 32 | bits[1]) ^
                   (static_cast<uint64_t>(bits[2]) * 0x9E3779B97F4A7C15ull);
      x = (x ^ (x >> 31)) * 0xBF58476D1CE4E5B9ull;
      x ^= x >> 29;
      paint[k] = (static_cast<double>(x >> 11) / 9007199254740992.0) < keep;
    }
  }

  Release(u), Release(v);

  // Occlusion: a point far behind the front-most surface at its pixel paints nothing.
  cv::Mat1f z0(rows, cols, 0.0f), z;
  cv::Mat1f edge_count(rows, cols, 0.0f), all_count(rows, cols, 0.0f);
  CV_Assert(depth.isContinuous() && z0.isContinuous() && edge_count.isContinuous() &&
            all_count.isContinuous());
  {
    const float* dp = depth.ptr<float>();
    float *z0p = z0.ptr<float>(), *ep = edge_count.ptr<float>(), *ap = all_count.ptr<float>();
    const float occlusion = static_cast<float>(params.occlusion_m);
    // Writes pixel p (and, with the adaptive footprint, its neighbours: then one pass).
    auto paint_point = [&](size_t k, size_t p) {
      const size_t i = kept[k];
      img.pixel_points[fill[p]++] = static_cast<uint32_t>(i);
      img.point_pixel[i] = static_cast<int32_t>(p);
      if (h[k] < dp[p] - occlusion) return;
      img.point_front[i] = 1;
      if (!paint.empty() && !paint[k]) return;  // density equalisation: labelled, not painted
      ap[p] += 1;
      if (edge_point[k]) {
        ep[p] += 1;
        return;
      }
      if (params.adaptive_footprint) {
        const int r = static_cast<int>(p) / cols, c = static_cast<int>(p) % cols;
        const int half = footprint[k] / 2;
        for (int rr = std::max(0, r - half); rr <= std::min(rows - 1, r + half); ++rr)
          for (int cc = std::max(0, c - half); cc <= std::min(cols - 1, c + half); ++cc)
            z0(rr, cc) = std::max(z0(rr, cc), zn[k]);
      } else {
        z0p[p] = std::max(z0p[p], zn[k]);
      }
    };
    if (params.adaptive_footprint) {
      for (size_t k = 0; k < kept.size(); ++k) paint_point(k, static_cast<size_t>(pix[k]));
    } else {
      scatter(paint_point);
    }
  }
  img.projected = kept.size();
  Release(kept), Release(h), Release(zn), Release(pix), Release(edge_point), Release(fill);
  Release(footprint), Release(paint);
  if (params.adaptive_footprint)
    z = z0;
  else
    cv::dilate(z0, z, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k0, k0)));
  z0.release();
  img.edges = VoteEdges(edge_count, all_count, params, px);
  edge_count.release(), all_count.release();

  img.boundary = MarkDepthEdges(depth, img.edges, params.depth_edge_m, z);
  img.znormal = z;
  img.depth = depth;

  img.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  img.status = {};
  return img;
}

}  // namespace stevedore
