#include "vision/detect/box_geometry.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/detect/flooding.hpp"
#include "vision/detect/watershed.hpp"
#include "vision/pose/orientation.hpp"
#include "vision/pose/robust_extent.hpp"

namespace stevedore {

Status BoxGeometryParams::Validate() const {
  if (Status s = CheckParams(BoxGeometryParamTable(), *this, "geometry."); !s.ok()) return s;
  if (!(max_size_m > min_size_m))
    return OutOfRange("geometry.max_size_m must be > geometry.min_size_m");
  return {};
}

Eigen::Isometry3d DetectedBox::T_sensor_face() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << x_axis, y_axis, normal;
  T.translation() = center;
  return T;
}

cv::Mat1i GrowBoxRegions(const ZNormalImage& image,
                         const cv::Mat1i& labels,
                         const BoxGeometryParams& params) {
  cv::Mat1b mask = image.depth == image.depth;  // non-empty (NaN != NaN)
  mask.setTo(0, image.boundary);
  const int steps = static_cast<int>(std::lround(params.grow_m / image.pixel_size_m));
  return GrowRegions(labels, mask, steps);
}

namespace {

/// Per label in point order: contiguous chunks of the scan, one per thread, each collecting its
/// own lists, appended in chunk order (the same lists as one serial pass).
std::vector<std::vector<uint32_t>> MembersPerLabel(const Scan& scan,
                                                   const ZNormalImage& image,
                                                   const cv::Mat1i& labels,
                                                   int max_label,
                                                   int threads) {
  std::vector<std::vector<uint32_t>> members(static_cast<size_t>(max_label) + 1);
  const cv::Mat1i dense = labels.isContinuous() ? labels : labels.clone();
  const int* label_of_pixel = dense.ptr<int>(0);
  const size_t chunks = static_cast<size_t>(ResolveThreads(threads));
  const size_t num_labels = members.size();
  std::vector<std::vector<std::vector<uint32_t>>> part(chunks);
  ParallelTasks(chunks, threads, [&](size_t c) {
    auto& mine = c == 0 ? members : part[c];
    mine.resize(num_labels);
    const size_t b = scan.size() * c / chunks, e = scan.size() * (c + 1) / chunks;
    for (size_t i = b; i < e; ++i) {
      const int p = image.point_pixel[i];
      if (p < 0 || !image.point_front[i]) continue;
      const int l = label_of_pixel[p];
      if (l > 0) mine[static_cast<size_t>(l)].push_back(static_cast<uint32_t>(i));
    }
  });
  for (size_t c = 1; c < chunks; ++c)
    for (size_t l = 0; l < num_labels; ++l)
      members[l].insert(members[l].end(), part[c][l].begin(), part[c][l].end());
  return members;
}

/// One segment's outcome: the box or why it was rejected; for a box all its points and its
/// PCA plane.
struct Candidate {
  bool accepted = false;
  DetectedBox box;
  RejectedCandidate rej;
  std::vector<Eigen::Vector3d> all_pts;
  Plane start;
};

/// The first geometry of one segment from its points `idx` (or why it is not a box).
void MeasureSegment(const Scan& scan,
                    const ImageSegment& seg,
                    const std::vector<uint32_t>& idx,
                    const Eigen::Matrix3d& R_sp,
                    const BoxGeometryParams& g,
                    Candidate& cand) {
  const Eigen::Vector3d pile_x = R_sp.col(0), pile_y = R_sp.col(1), pile_n = R_sp.col(2);
  RejectedCandidate& rej = cand.rej;
  rej.image_label = seg.label;
  rej.num_points = static_cast<int>(idx.size());
  if (static_cast<int>(idx.size()) < g.min_points) {
    rej.reason = "too few points (" + std::to_string(idx.size()) + " < " +
                 std::to_string(g.min_points) + ")";
    return;
  }
  std::vector<Eigen::Vector3d> all;
  all.reserve(idx.size());
  // Sparse runs of the scan (a region's pixels over many profiles): requested a few ahead.
  constexpr size_t kAhead = 16;
  for (size_t m = 0; m < idx.size(); ++m) {
    if (m + kAhead < idx.size()) __builtin_prefetch(&(*scan.points)[idx[m + kAhead]]);
    all.push_back((*scan.points)[idx[m]].getVector3fMap().cast<double>());
  }
  // Plane by PCA, then again without the points beyond 3 sigma (rounded edges, veil); `pts`
  // are the points of the last fit.
  double rmse = 0;
  auto plane = FitPlane(all, &rmse);
  std::vector<Eigen::Vector3d> inliers;
  const std::vector<Eigen::Vector3d>* fit_pts = &all;
  if (plane) {
    inliers.reserve(all.size());
    const double cut = 3 * std::max(rmse, 0.001);
    for (const auto& p : all)
      if (std::abs(plane->Distance(p)) < cut) inliers.push_back(p);
    if (inliers.size() >= 3) plane = FitPlane(inliers, &rmse), fit_pts = &inliers;
  }
  const std::vector<Eigen::Vector3d>& pts = *fit_pts;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : pts) centroid += p;
  centroid /= static_cast<double>(pts.size());
  rej.center = centroid;
  if (!plane) {
    rej.reason = "degenerate points";
    return;
  }
  Eigen::Vector3d n = plane->normal;
  if (n.dot(pile_n) < 0) n = -n;
  const double tilt = std::acos(std::clamp(n.dot(pile_n), -1.0, 1.0)) * 180 / M_PI;
  if (tilt > g.max_tilt_deg) {
    rej.reason = "not a front face (tilt " + std::to_string(static_cast<int>(tilt)) + " deg)";
    return;
  }
  if (rmse > g.max_plane_rmse_m) {
    rej.reason =
        "not flat (plane RMSE " + std::to_string(rmse * 1000).substr(0, 4) + " mm): a sack?";
    return;
  }
  // In-plane axes from the region's rectangle: image x = pile u, image y = -pile v.
  const double ang = seg.rotated.angle * M_PI / 180;
  const Eigen::Vector3d a1_img = std::cos(ang) * pile_x - std::sin(ang) * pile_y;
  const Eigen::Vector3d a2_img = std::sin(ang) * pile_x + std::cos(ang) * pile_y;
  Eigen::Vector3d x_axis =
      std::abs(a1_img.dot(pile_x)) >= std::abs(a2_img.dot(pile_x)) ? a1_img : a2_img;
  x_axis = (x_axis - x_axis.dot(n) * n).normalized();
  if (x_axis.dot(pile_x) < 0) x_axis = -x_axis;
  const Eigen::Vector3d y_axis = n.cross(x_axis);
  std::vector<double> px, py;
  px.reserve(pts.size()), py.reserve(pts.size());
  for (const auto& p : pts)
    px.push_back((p - centroid).dot(x_axis)), py.push_back((p - centroid).dot(y_axis));
  const auto [x0, x1] = RobustExtent(px, g.extent_bin_m, g.extent_min_share);
  const auto [y0, y1] = RobustExtent(py, g.extent_bin_m, g.extent_min_share);
  DetectedBox& box = cand.box;
  box.width = x1 - x0;
  box.height = y1 - y0;
  box.center = centroid + 0.5 * (x0 + x1) * x_axis + 0.5 * (y0 + y1) * y_axis;
  box.center -= plane->Distance(box.center) * plane->normal;
  if (std::min(box.width, box.height) < g.min_size_m ||
      std::max(box.width, box.height) > g.max_size_m) {
    rej.reason = "face size " + std::to_string(box.width).substr(0, 5) + " x " +
                 std::to_string(box.height).substr(0, 5) + " m outside [" +
                 std::to_string(g.min_size_m).substr(0, 4) + ", " +
                 std::to_string(g.max_size_m).substr(0, 4) + "]";
    return;
  }
  box.normal = n;
  box.x_axis = x_axis;
  box.y_axis = y_axis;
  box.centroid = centroid;
  box.alpha_deg = tilt;
  Eigen::Matrix3d R_sb;
  R_sb << x_axis, y_axis, n;
  box.rpy_rad = RollPitchYaw(R_sp.transpose() * R_sb);
  box.num_points = static_cast<int>(idx.size());
  box.plane_rmse_m = rmse;
  box.fill = seg.fill;
  box.confidence =
      std::clamp(seg.fill, 0.0, 1.0) * std::clamp(1.0 - rmse / g.max_plane_rmse_m, 0.0, 1.0);
  box.image_label = seg.label;
  box.rect_px = seg.rotated;
  box.first_center = box.center;
  box.first_normal = box.normal;
  box.first_x_axis = box.x_axis;
  box.first_width = box.width;
  box.first_height = box.height;
  box.quaternion_wxyz = QuaternionWxyzFromRotation(R_sb);
  cand.all_pts = std::move(all);  // pts no longer used
  cand.start = *plane;
  if (cand.start.normal.dot(n) < 0)
    cand.start.normal = -cand.start.normal, cand.start.d = -cand.start.d;
  cand.accepted = true;
}

}  // namespace

BoxGeometryResult MeasureBoxGeometry(const Scan& scan,
                                     const ZNormalImage& image,
                                     const PileFrame& frame,
                                     const PostProcessResult& regions,
                                     const BoxGeometryParams& params,
                                     int threads) {
  BoxGeometryResult out;
  const auto t0 = std::chrono::steady_clock::now();
  if (Status s = params.Validate(); !s.ok()) {
    out.status = s;
    return out;
  }
  if (image.point_pixel.size() != scan.size() || image.point_front.size() != scan.size() ||
      regions.labels.size() != image.znormal.size()) {
    out.status = InvalidArgument(
        "box geometry: the image and the regions must come from this scan (sizes differ)");
    return out;
  }
  out.regions = GrowBoxRegions(image, regions.labels, params);
  int max_label = 0;
  for (const auto& s : regions.segments) max_label = std::max(max_label, s.label);
  out.members = MembersPerLabel(scan, image, out.regions, max_label, threads);
  const Eigen::Matrix3d R_sp = frame.T_sensor_pile.linear();
  // Per segment, on `threads` cores (one task a segment; the results are assembled in segment
  // order, so they do not depend on the thread count). Biggest segments first: the last task
  // handed out is then a small one, not a 20k-point face that leaves the other core idle.
  std::vector<Candidate> candidates(regions.segments.size());
  std::vector<size_t> by_size(candidates.size());
  for (size_t k = 0; k < by_size.size(); ++k) by_size[k] = k;
  auto segment_points = [&](size_t k) {
    return out.members[static_cast<size_t>(regions.segments[k].label)].size();
  };
  std::stable_sort(by_size.begin(), by_size.end(),
                   [&](size_t a, size_t b) { return segment_points(a) > segment_points(b); });
  ParallelTasks(candidates.size(), threads, [&](size_t task) {
    const size_t k = by_size[task];
    const ImageSegment& seg = regions.segments[k];
    MeasureSegment(scan, seg, out.members[static_cast<size_t>(seg.label)], R_sp, params,
                   candidates[k]);
  });
  for (Candidate& cand : candidates) {
    if (!cand.accepted) {
      out.rejected.push_back(std::move(cand.rej));
      continue;
    }
    out.boxes.push_back(std::move(cand.box));
    out.points.push_back(std::move(cand.all_pts));
    out.planes.push_back(cand.start);
  }
  out.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  out.status = Status::Ok();
  return out;
}

}  // namespace stevedore
