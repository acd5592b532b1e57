#include "vision/detect/detect.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/pose/orientation.hpp"

namespace stevedore {

Status DetectParams::Validate() const {
  for (const Status& s :
       {regrid.Validate(), front_returns.Validate(), range_walk.Validate(), normals.Validate(),
        pile.Validate(), projection.Validate(), watershed.Validate(), post.Validate(),
        groove.Validate(), face_merge.Validate(), geometry.Validate(), refine.Validate(),
        depth.Validate(), picks.Validate(), calibration.Validate(), ValidateCatalogue(catalogue)})
    if (!s.ok()) return s;
  return {};
}

DetectParams ThesisParams() {
  DetectParams p;
  p.projection.footprint_px = 5;      // [Thesis] 4.1.5
  p.projection.occlusion_m = 10.0;    // no occlusion test
  p.projection.depth_edge_m = 10.0;   // no depth edges
  p.projection.edge_curvature = 1.0;  // z-normal only, no edge vote
  p.projection.edge_znormal = 0.0;
  p.projection.edge_share = 1.0;
  p.projection.edge_min_length_m = 0.0;
  p.watershed.threshold = 0.0;  // Otsu
  p.watershed.min_threshold = 0.0;
  p.watershed.open_iterations = 0;
  p.post.method = PostProcessParams::Method::kThesis;
  p.groove.enabled = false;
  return p;
}

namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// FAILED_PRECONDITION unless some valid point lies in front of the sensor (x > 0).
Status CheckPointsInFront(const Scan& scan) {
  const size_t valid = scan.CountValid();
  if (valid == 0) return FailedPrecondition("the scan has no valid point");
  size_t in_front = 0;
  for (size_t i = 0; i < scan.size(); ++i) in_front += scan.IsValid(i) && (*scan.points)[i].x > 0;
  if (in_front == 0)
    return FailedPrecondition("all " + std::to_string(valid) +
                              " points are behind the sensor (x <= 0 in the sensor frame)");
  return {};
}

/// Scan points whose pile-image pixel lies under one of the three slabs a top or side face of
/// `face` can occupy (MeasureDepth selects them in 3D): the slab along each edge, band_m across
/// it, from the front plane to max_depth_m behind it.
std::vector<uint32_t> PointsNearFace(const ZNormalImage& image,
                                     const FaceRefineResult& face,
                                     const DepthParams& params) {
  std::vector<uint32_t> out;
  const int cols = image.znormal.cols, rows = image.znormal.rows;
  if (image.pixel_offsets.size() != static_cast<size_t>(rows) * cols + 1) return out;
  const Eigen::Isometry3d T_pile_sensor = image.T_sensor_pile.inverse();
  const double hw = 0.5 * face.width, hh = 0.5 * face.height, b = params.band_m;
  // (u0, u1, v0, v1) in the face frame for the top, left and right slabs.
  const double slabs[3][4] = {
      {-hw, hw, hh - b, hh + b}, {-hw - b, -hw + b, -hh, hh}, {hw - b, hw + b, -hh, hh}};
  for (const auto& s : slabs) {
    double c0 = 1e18, c1 = -1e18, r0 = 1e18, r1 = -1e18;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d p = face.center + s[k & 1] * face.x_axis +
                                s[2 + ((k >> 1) & 1)] * face.y_axis -
                                ((k >> 2) ? params.max_depth_m : 0.0) * face.normal;
      const Eigen::Vector3d q = T_pile_sensor * p;
      const double c = (q.x() - image.u_min) / image.pixel_size_m;
      const double r = (image.v_max - q.y()) / image.pixel_size_m;
      c0 = std::min(c0, c), c1 = std::max(c1, c), r0 = std::min(r0, r), r1 = std::max(r1, r);
    }
    const int ca = std::max(0, static_cast<int>(std::floor(c0)));
    const int cb = std::min(cols - 1, static_cast<int>(std::floor(c1)));
    const int ra = std::max(0, static_cast<int>(std::floor(r0)));
    const int rb = std::min(rows - 1, static_cast<int>(std::floor(r1)));
    for (int r = ra; r <= rb; ++r)
      for (int c = ca; c <= cb; ++c) {
        const size_t p = static_cast<size_t>(r) * cols + c;
        for (uint32_t k = image.pixel_offsets[p]; k < image.pixel_offsets[p + 1]; ++k)
          out.push_back(image.pixel_points[k]);
      }
  }
  // The slabs' rectangles overlap at the top corners: each point once, in index order (what
  // sort + unique gave), through a bitmap over the indices' span instead of a sort.
  if (out.empty()) return out;
  const auto [lo_it, hi_it] = std::minmax_element(out.begin(), out.end());
  const uint32_t lo = *lo_it;
  std::vector<uint64_t> bits((static_cast<size_t>(*hi_it - lo) >> 6) + 1, 0);
  for (uint32_t i : out) bits[(i - lo) >> 6] |= uint64_t{1} << ((i - lo) & 63);
  out.clear();
  for (size_t w = 0; w < bits.size(); ++w)
    for (uint64_t word = bits[w]; word; word &= word - 1) {
      const size_t bit = static_cast<size_t>(__builtin_ctzll(word));
      out.push_back(lo + static_cast<uint32_t>(w * 64 + bit));
    }
  return out;
}

/// Task order for per-box work: biggest faces first, so that the last task handed out is a
/// small one, not a 20k-point face that leaves the other core idle.
std::vector<size_t> BiggestFirst(const std::vector<std::vector<Eigen::Vector3d>>& points) {
  std::vector<size_t> order(points.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return points[a].size() > points[b].size(); });
  return order;
}

/// Per box of `geometry`: RefineFace from its points and PCA plane (default results, not ok,
/// when refinement is off).
std::vector<FaceRefineResult> RefineBoxes(const BoxGeometryResult& geometry,
                                          const PileFrame& frame,
                                          const std::vector<size_t>& order,
                                          const PoseRefineParams& params,
                                          const StopRequested& stop) {
  std::vector<FaceRefineResult> refined(geometry.boxes.size());
  if (params.enabled)
    ParallelTasks(refined.size(), params.threads, [&](size_t task) {
      if (stop && stop()) return;
      const size_t k = order[task];
      refined[k] = RefineFace(geometry.points[k], geometry.planes[k], frame.T_sensor_pile, params);
    });
  return refined;
}

/// Per refined face: MeasureDepth on the points near it (default results, not ok, when depth
/// or refinement is off or the face's refinement failed).
std::vector<DepthResult> MeasureBoxDepths(const Scan& scan,
                                          const Normals& normals,
                                          const ZNormalImage& image,
                                          const std::vector<FaceRefineResult>& refined,
                                          const std::vector<size_t>& order,
                                          const DetectParams& params,
                                          const StopRequested& stop) {
  std::vector<DepthResult> depths(refined.size());
  if (params.refine.enabled && params.depth.enabled)
    ParallelTasks(refined.size(), params.refine.threads, [&](size_t task) {
      if (stop && stop()) return;
      const size_t k = order[task];
      if (refined[k].status.ok())
        depths[k] = MeasureDepth(scan, &normals, PointsNearFace(image, refined[k], params.depth),
                                 refined[k], params.depth);
    });
  return depths;
}

/// The boxes that pass: with refinement, each takes its refined pose and must pass the
/// plausibility gates (ImplausibleReason), then its measured depth; with a catalogue, it must
/// match an entry, which scales its confidence and gives the depth where none was measured.
/// The others go to `rejected` with the reason, in box order.
std::vector<DetectedBox> GateBoxes(std::vector<DetectedBox> boxes,
                                   const std::vector<FaceRefineResult>& refined,
                                   const std::vector<DepthResult>& depths,
                                   const PileFrame& frame,
                                   const DetectParams& params,
                                   std::vector<RejectedCandidate>& rejected) {
  const Eigen::Matrix3d R_sp = frame.T_sensor_pile.linear();
  const Eigen::Vector3d pile_n = R_sp.col(2);
  const BoxGeometryParams& g = params.geometry;
  const PoseRefineParams& rp = params.refine;
  std::vector<DetectedBox> kept;
  for (size_t k = 0; k < boxes.size(); ++k) {
    DetectedBox box = std::move(boxes[k]);
    RejectedCandidate rej;
    rej.image_label = box.image_label;
    rej.num_points = box.num_points;
    rej.center = box.centroid;
    auto reject = [&](std::string why) {
      rej.reason = std::move(why);
      rejected.push_back(rej);
    };
    if (rp.enabled) {
      const FaceRefineResult& r = refined[k];
      if (!r.status.ok()) {
        reject("pose refinement failed: " + r.status.message());
        continue;
      }
      box.refined = true;
      box.center = r.center;
      box.normal = r.normal;
      box.x_axis = r.x_axis;
      box.y_axis = r.y_axis;
      box.width = r.width;
      box.height = r.height;
      box.plane_rmse_m = r.rmse_m;
      box.inlier_count = r.inlier_count;
      box.coverage = r.coverage;
      box.confidence = r.confidence;
      box.alpha_deg = std::acos(std::clamp(box.normal.dot(pile_n), -1.0, 1.0)) * 180 / M_PI;
      Eigen::Matrix3d R_sb;
      R_sb << box.x_axis, box.y_axis, box.normal;
      box.rpy_rad = RollPitchYaw(R_sp.transpose() * R_sb);
      box.quaternion_wxyz = QuaternionWxyzFromRotation(R_sb);
      rej.center = box.center;
      CatalogueMatch match;
      const std::string why = ImplausibleReason(r, box.alpha_deg, params.catalogue, g.min_size_m,
                                                g.max_size_m, rp, &match);
      if (!why.empty()) {
        reject(why);
        continue;
      }
      box.depth_min_m = depths[k].depth_min_m;
      if (std::isfinite(depths[k].depth_m)) {
        box.depth_m = depths[k].depth_m;
        box.depth_source = depths[k].source;
      }
    }
    if (!params.catalogue.empty()) {
      const CatalogueMatch m = MatchCatalogue(params.catalogue, box.width, box.height);
      if (m.index < 0) {
        reject("no catalogue entry matches the " + std::to_string(box.width).substr(0, 5) + " x " +
               std::to_string(box.height).substr(0, 5) +
               " m face: a merged pair, a half box, a sack or a wall patch?");
        continue;
      }
      const BoxCatalogueEntry& e = params.catalogue[static_cast<size_t>(m.index)];
      box.catalogue_entry = e.name;
      box.confidence *= 1.0 - 0.5 * m.error_m / e.tolerance_m;
      if (!std::isfinite(box.depth_m)) {  // a measured depth comes first
        box.depth_m = m.depth_m;
        box.depth_source = "catalogue";
      }
    }
    kept.push_back(std::move(box));
  }
  return kept;
}

/// Sorts `boxes` into reading order (top to bottom by rows of boxes, then left to right in the
/// pile frame), numbers them 1..N and labels each box's points (`members` per image label, as
/// BoxGeometryResult holds them) with its id.
void NumberBoxes(const std::vector<std::vector<uint32_t>>& members,
                 const PileFrame& frame,
                 std::vector<DetectedBox>& boxes,
                 std::vector<uint32_t>& point_labels) {
  const Eigen::Vector3d pile_x = frame.T_sensor_pile.linear().col(0);
  const Eigen::Vector3d pile_y = frame.T_sensor_pile.linear().col(1);
  std::sort(boxes.begin(), boxes.end(), [&](const DetectedBox& a, const DetectedBox& b) {
    const double va = a.center.dot(pile_y), vb = b.center.dot(pile_y);
    if (std::abs(va - vb) > 0.5 * std::min(a.height, b.height)) return va > vb;
    return a.center.dot(pile_x) < b.center.dot(pile_x);
  });
  std::vector<int> label_to_id(members.size(), 0);
  for (size_t k = 0; k < boxes.size(); ++k) {
    boxes[k].id = static_cast<int>(k) + 1;
    label_to_id[static_cast<size_t>(boxes[k].image_label)] = boxes[k].id;
  }
  for (size_t l = 1; l < members.size(); ++l)
    if (label_to_id[l])
      for (uint32_t i : members[l]) point_labels[i] = static_cast<uint32_t>(label_to_id[l]);
}

/// The pick plan of the numbered boxes, written into `det` (picks, order, each box's rank or
/// why it is not offered) with the calibration.
Status PlanBoxPicks(const DetectParams& params, Detection& det) {
  det.has_base = params.calibration.enabled;
  det.T_base_sensor = params.calibration.T_base_sensor();
  PickPlan plan = PlanPicks(det.boxes, det.frame.T_sensor_pile, params.picks, params.calibration);
  if (!plan.status.ok()) return plan.status;
  for (size_t k = 0; k < det.boxes.size(); ++k)
    det.boxes[k].not_pickable_reason = plan.not_pickable_reason[k];
  for (const PickTarget& t : plan.picks)
    det.boxes[static_cast<size_t>(t.box_id - 1)].pick_rank = t.rank;
  det.picks = std::move(plan.picks);
  det.pick_order = std::move(plan.order);
  return {};
}

}  // namespace

Detection DetectBoxes(const Scan& scan, const DetectParams& params, const StopRequested& stop) {
  Detection det;
  const auto t_total = Clock::now();
  // Bad input is refused before any work, without timings; a failed stage ends the detection
  // with its status and the total time.
  auto failed = [&](const Status& s, bool with_total = true) {
    det.status = s;
    if (with_total) det.timing_ms["total"] = MsSince(t_total);
    det.boxes.clear(), det.picks.clear(), det.pick_order.clear();
    return std::move(det);
  };
  // Asked before each stage; the stage that would start next is named.
  auto stop_now = [&] { return stop && stop(); };
  auto cancelled = [&](const char* stage) {
    return failed(Status(StatusCode::kCancelled,
                         std::string("detection stopped before the ") + stage + " stage"));
  };
  if (Status s = params.Validate(); !s.ok()) return failed(s, false);
  if (Status s = scan.Validate(); !s.ok())
    return failed(InvalidArgument("scan: " + s.message()), false);
  det.point_labels.assign(scan.size(), 0);
  if (Status s = CheckPointsInFront(scan); !s.ok()) return failed(s, false);

  // An unorganised sweep goes back on its grid; the film and dust returns are taken out, then
  // the range walk. `work` is the scan the later stages see when it differs from the input.
  if (stop_now()) return cancelled("regrid");
  det.regrid = RegridScan(scan, params.regrid);
  if (!det.regrid.status.ok()) return failed(det.regrid.status);
  det.timing_ms["regrid"] = det.regrid.elapsed_ms;
  Scan work;
  const std::vector<uint32_t> source = std::move(det.regrid.source);
  if (det.regrid.applied) work = std::move(det.regrid.scan);
  det.regrid.scan = {}, det.regrid.source = {};
  auto own = [&]() -> Scan& {  // `work`, a copy of the input unless it is one already
    if (!det.regrid.applied && work.empty()) {
      work = scan;
      work.points = std::make_shared<Scan::Cloud>(*scan.points);
    }
    return work;
  };
  const Scan* current = det.regrid.applied ? &work : &scan;

  if (stop_now()) return cancelled("front_returns");
  det.front_returns = FindFrontReturns(*current, params.front_returns);
  if (!det.front_returns.status.ok()) return failed(det.front_returns.status);
  if (!det.front_returns.cells.empty()) {
    Scan& w = own();
    for (uint32_t i : det.front_returns.cells) w.Invalidate(i, ReturnStatus::kInvalid);
    current = &w;
  }
  det.timing_ms["front_returns"] = det.front_returns.elapsed_ms;

  if (stop_now()) return cancelled("range_walk");
  det.range_walk = EstimateRangeWalk(*current, params.range_walk);
  if (!det.range_walk.status.ok()) return failed(det.range_walk.status);
  if (det.range_walk.applied) {
    const auto t_walk = Clock::now();
    CompensateRangeWalkInPlace(own(), det.range_walk);
    current = &work;
    det.range_walk.elapsed_ms += MsSince(t_walk);
  }
  const Scan& in = *current;
  det.timing_ms["range_walk"] = det.range_walk.elapsed_ms;

  if (stop_now()) return cancelled("normals");
  det.normals = EstimateNormals(in, params.normals);
  if (!det.normals.status.ok()) return failed(det.normals.status);
  det.timing_ms["normals"] = det.normals.elapsed_ms;

  if (stop_now()) return cancelled("pile_frame");
  det.frame = FindPileFrame(in, det.normals, params.pile);
  if (!det.frame.status.ok()) return failed(det.frame.status);
  det.timing_ms["pile_frame"] = det.frame.elapsed_ms;

  if (stop_now()) return cancelled("projection");
  det.image = ProjectZNormals(in, det.normals, det.frame, params.projection);
  if (!det.image.status.ok()) return failed(det.image.status);
  det.timing_ms["projection"] = det.image.elapsed_ms;

  if (stop_now()) return cancelled("watershed");
  det.watershed = SegmentWatershed(det.image, params.watershed);
  if (!det.watershed.status.ok()) return failed(det.watershed.status);
  det.timing_ms["watershed"] = det.watershed.elapsed_ms;

  if (stop_now()) return cancelled("postprocess");
  det.post = PostProcess(det.watershed, det.image, params.post);
  if (!det.post.status.ok()) return failed(det.post.status);
  // In 3D, the grooves between touching faces that the image lost.
  if (stop_now()) return cancelled("groove");
  det.groove = SplitAlongGrooves(in, det.image, params.groove, params.post, det.post);
  if (!det.groove.status.ok()) return failed(det.groove.status);
  // Then the faces a flap seam split, put back together.
  if (stop_now()) return cancelled("face_merge");
  det.face_merge = MergeSplitFaces(in, det.image, params.face_merge, det.post);
  if (!det.face_merge.status.ok()) return failed(det.face_merge.status);
  det.timing_ms["postprocess"] =
      det.post.elapsed_ms + det.groove.elapsed_ms + det.face_merge.elapsed_ms;

  if (stop_now()) return cancelled("geometry");
  BoxGeometryResult geometry = MeasureBoxGeometry(in, det.image, det.frame, det.post,
                                                  params.geometry, params.refine.threads);
  if (!geometry.status.ok()) return failed(geometry.status);
  det.regions = std::move(geometry.regions);
  det.rejected = std::move(geometry.rejected);
  det.timing_ms["geometry"] = geometry.elapsed_ms;

  if (stop_now()) return cancelled("refine");
  const std::vector<size_t> order = BiggestFirst(geometry.points);
  const auto t_refine = Clock::now();
  const std::vector<FaceRefineResult> refined =
      RefineBoxes(geometry, det.frame, order, params.refine, stop);
  det.timing_ms["refine"] = MsSince(t_refine);

  if (stop_now()) return cancelled("depth");
  const auto t_depth = Clock::now();
  const std::vector<DepthResult> depths =
      MeasureBoxDepths(in, det.normals, det.image, refined, order, params, stop);
  det.timing_ms["depth"] = MsSince(t_depth);

  if (stop_now()) return cancelled("gates");
  det.boxes =
      GateBoxes(std::move(geometry.boxes), refined, depths, det.frame, params, det.rejected);
  if (det.regrid.applied) {
    std::vector<uint32_t> grid_labels(in.size(), 0);
    NumberBoxes(geometry.members, det.frame, det.boxes, grid_labels);
    for (size_t cell = 0; cell < grid_labels.size(); ++cell)
      if (grid_labels[cell]) det.point_labels[source[cell]] = grid_labels[cell];
  } else {
    NumberBoxes(geometry.members, det.frame, det.boxes, det.point_labels);
  }

  const auto t_picks = Clock::now();
  // The params were validated above: a failure here is an internal error.
  if (Status s = PlanBoxPicks(params, det); !s.ok())
    return failed(Internal("picks: " + s.message()));
  det.timing_ms["picks"] = MsSince(t_picks);
  det.timing_ms["total"] = MsSince(t_total);
  det.status = {};
  return det;
}

}  // namespace stevedore
