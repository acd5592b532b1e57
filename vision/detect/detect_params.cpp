#include "vision/detect/detect_params.hpp"

#include <limits>

#include "vision/normals/normal_params.hpp"
#include "vision/pose/pose_params.hpp"

namespace stevedore {

// Ranges bound the cost of a request as well as the meaning: image windows and iteration
// counts are per pixel of an image of at most projection.max_image_side^2 pixels; bins and
// strips are per face of at most 1.5 m (the largest carton); distances stay within the
// LMS4000's 0.65-3.15 m range.

const ParamTable<PileFrameParams>& PileFrameParamTable() {
  using P = PileFrameParams;
  static const ParamTable<P> table = {
      EnumRow<P, P::Method>("method", &P::method,
                            {{"auto", P::Method::kAuto}, {"three_points", P::Method::kThreePoints}},
                            "[Thesis] 4.1.5",
                            "How the pile frame is found: RANSAC on the scan, or the thesis's "
                            "three user points."),
      Row("ransac_iterations", &P::ransac_iterations, "", Closed(1, 10000), "ours",
          "RANSAC trials for the face plane, each over at most max_samples points."),
      Row("inlier_distance_m", &P::inlier_distance_m, "m", OpenClosed(0, 0.5), "ours",
          "Face points lie within this of the plane; the wall is not flat (depth offsets, "
          "bulges)."),
      Row("min_facing", &P::min_facing, "", ClosedOpen(0, 1), "ours",
          "Candidate points: cos(normal, direction to the sensor) at least this."),
      Row("max_samples", &P::max_samples, "", Closed(100, 100000), "ours",
          "Points drawn for RANSAC and the axis histogram."),
      Row("perpendicular_max_cos", &P::perpendicular_max_cos, "", Open(0, 1), "ours",
          "A normal with |n . face| below this votes for the pile axes."),
      Row("min_axis_votes", &P::min_axis_votes, "", Closed(0, 100000), "ours",
          "Fewer votes: up is the sensor z projected on the face."),
      Row("seed", &P::seed, "", AtLeast(0), "ours",
          "RANSAC seed; results are deterministic per seed."),
  };
  return table;
}

const ParamTable<ProjectionParams>& ProjectionParamTable() {
  using P = ProjectionParams;
  static const ParamTable<P> table = {
      Row("pixel_size_m", &P::pixel_size_m, "m", Closed(0, 0.05), "ours",
          "Image pixel edge; 0 = pixel_per_spacing x the measured point spacing, clamped to "
          "[1.5, 10] mm."),
      Row("pixel_per_spacing", &P::pixel_per_spacing, "", OpenClosed(0, 4), "ours",
          "Pixel edge in point spacings when pixel_size_m is 0."),
      Row("footprint_px", &P::footprint_px, "px", Closed(1, 31), "[Thesis] 4.1.5",
          "Laser footprint, square side k (odd)."),
      BoolRow("adaptive_footprint", &P::adaptive_footprint, "[Thesis] 7.3",
              "Footprint from the local point spacing instead of k (deformable projection)."),
      Row("front_m", &P::front_m, "m", Closed(0, 3.15), "ours",
          "Project points up to this far in front of the pile face."),
      Row("behind_m", &P::behind_m, "m", Closed(0, 3.15), "ours",
          "Project points up to this far behind the pile face."),
      Row("occlusion_m", &P::occlusion_m, "m", OpenClosed(0, 10), "ours",
          "A point this far behind the front-most surface of its pixel does not paint it; "
          ">= 3.15 = off."),
      Row("depth_edge_m", &P::depth_edge_m, "m", OpenClosed(0, 10), "ours",
          "Front-depth step between neighbouring pixels that makes a boundary; >= 3.15 = off."),
      Row("edge_curvature", &P::edge_curvature, "", OpenClosed(0, 1), "ours",
          "Edge points: surface variation above this; 1 = off (z-normal only, as the thesis)."),
      Row("edge_znormal", &P::edge_znormal, "", Closed(0, 1), "[Thesis] 4.1.4",
          "Edge points also: z-normal below this."),
      Row("edge_window_px", &P::edge_window_px, "px", Closed(1, 31), "ours",
          "Edge vote window side (odd)."),
      Row("edge_share", &P::edge_share, "", OpenClosed(0, 1), "ours",
          "A pixel is an edge when at least this share (and 2) of the front points in its "
          "window are edge points; 1 = off."),
      Row("edge_min_length_m", &P::edge_min_length_m, "m", Closed(0, 1.5), "ours",
          "Keep only edge pixels on horizontal or vertical runs at least this long; 0 = all."),
      Row("equalise_spacing_m", &P::equalise_spacing_m, "m", Closed(0, 0.05), "[Thesis] 4.1.1",
          "Density equalisation: where points are denser than this spacing only a share paints "
          "the image; 0 = off."),
      Row("max_image_side", &P::max_image_side, "px", Closed(16, 8000), "ours",
          "Larger images are refused (8000^2 float pixels are 256 MB per image)."),
  };
  return table;
}

const ParamTable<WatershedParams>& WatershedParamTable() {
  using P = WatershedParams;
  static const ParamTable<P> table = {
      Row("gaussian_px", &P::gaussian_px, "px", Closed(1, 31), "[Thesis] 4.1.6.1",
          "Gaussian window side (odd); 1 = no smoothing."),
      Row("threshold", &P::threshold, "", ClosedOpen(0, 1), "[Thesis] 4.1.6.1",
          "Foreground: z-normal above this; 0 = Otsu."),
      Row("min_threshold", &P::min_threshold, "", ClosedOpen(0, 1), "[Thesis] 4.1.4",
          "Otsu's threshold is never taken below this."),
      Row("close_iterations", &P::close_iterations, "", Closed(0, 20), "[Thesis] 4.1.6.2",
          "3 x 3 dilations, then as many erosions: fills holes."),
      Row("open_iterations", &P::open_iterations, "", Closed(0, 20), "ours",
          "3 x 3 erosions, then as many dilations: cuts thin bridges."),
      Row("marker_distance_m", &P::marker_distance_m, "m", OpenClosed(0, 0.75), "ours",
          "Markers: connected pixels farther than this from the background; at most half the "
          "largest carton."),
  };
  return table;
}

const ParamTable<PostProcessParams>& PostProcessParamTable() {
  using P = PostProcessParams;
  static const ParamTable<P> table = {
      EnumRow<P, P::Method>("method", &P::method,
                            {{"evidence", P::Method::kEvidence}, {"thesis", P::Method::kThesis}},
                            "[Thesis] 4.1.6.4",
                            "Region post-processing: ours (evidence of cut lines) or the "
                            "thesis's statistical merge."),
      Row("merge_line_foreground", &P::merge_line_foreground, "", Closed(0, 1), "ours",
          "Evidence: merge two regions if this share of their cut line is foreground."),
      Row("merge_min_fill", &P::merge_min_fill, "", Closed(0, 1), "ours",
          "Evidence: and the union fills its rotated rectangle this well."),
      Row("min_side_m", &P::min_side_m, "m", Closed(0, 3), "ours",
          "Evidence: regions narrower than this are dropped (at most the sensor's 3 m range)."),
      Row("min_fill", &P::min_fill, "", Closed(0, 1), "ours",
          "Evidence: regions filling less of their rectangle are dropped."),
      Row("split_min_gap", &P::split_min_gap, "", Closed(0, 1), "ours",
          "Evidence: split a region along a straight cut when this share of the cut is not the "
          "region; 1 = never."),
      Row("split_band_m", &P::split_band_m, "m", Closed(0, 0.1), "ours",
          "Evidence: a cut position counts as region only if region pixels span +- this across "
          "it (at most 10 cm, half the smallest carton: wider bands cut nothing)."),
      Row("split_any_gap_below_fill", &P::split_any_gap_below_fill, "", Closed(0, 1), "ours",
          "Evidence: regions filling less than this count every gap on a cut, not only slits."),
      Row("small_sigma_k", &P::small_sigma_k, "", AtLeast(0), "[Thesis] 4.1.6.4",
          "Thesis: a region is too small when its area is below mean - k sigma."),
      Row("merge_distance_fraction", &P::merge_distance_fraction, "", AtLeast(0),
          "[Thesis] 4.1.6.4", "Thesis: merge if the centre distance is below this x the mean."),
      Row("keep_fraction", &P::keep_fraction, "", AtLeast(0), "[Thesis] 4.1.6.4",
          "Thesis: keep unmerged small regions above this x the ideal area."),
      Row("overlap_iou", &P::overlap_iou, "", Closed(0, 1), "[Thesis] 4.1.6.4",
          "Thesis: prune rectangle pairs whose IoU exceeds this."),
  };
  return table;
}

const ParamTable<RangeWalkParams>& RangeWalkParamTable() {
  using P = RangeWalkParams;
  static const ParamTable<P> table = {
      BoolRow("enabled", &P::enabled, "ours",
              "Estimate the range bias of the echo amplitude from the scan and take it out "
              "(labels, print and tape read nearer or farther than the board)."),
      Row("knots", &P::knots, "", Closed(2, 32), "ours",
          "Knots of the bias curve, at quantiles of the log amplitude (RSSI x range^2)."),
      Row("max_pair_step_m", &P::max_pair_step_m, "m", Closed(0.001, 0.05), "ours",
          "A larger range step at an amplitude edge is not one surface."),
      Row("min_amplitude_ratio", &P::min_amplitude_ratio, "", Closed(1.05, 100), "ours",
          "A smaller amplitude change between two runs is no edge."),
      Row("plateau_cells", &P::plateau_cells, "cells", Closed(2, 16), "ours",
          "Cells of the flat run either side of an amplitude edge."),
      Row("max_side_ratio", &P::max_side_ratio, "", Closed(1, 100), "ours",
          "Amplitude spread (max / min) allowed within a run."),
      Row("max_plateau_rms_m", &P::max_plateau_rms_m, "m", Closed(0.0001, 0.02), "ours",
          "Range RMS about a run's line: the sensor noise, not a rounded edge."),
      Row("max_slope_change_m", &P::max_slope_change_m, "m", Closed(0, 0.02), "ours",
          "The two runs' slopes per cell agree within this."),
      Row("min_pairs", &P::min_pairs, "", Closed(10, 10000000), "ours",
          "Fewer informative neighbour pairs: the scan is used as it is."),
      Row("max_bias_m", &P::max_bias_m, "m", Closed(0, 0.05), "ours",
          "The bias at a knot is clamped to +- this."),
      Row("min_bias_m", &P::min_bias_m, "m", Closed(0, 0.05), "ours",
          "A curve whose largest bias is below this is not applied (within the noise)."),
  };
  return table;
}

const ParamTable<RegridParams>& RegridParamTable() {
  using P = RegridParams;
  static const ParamTable<P> table = {
      BoolRow("enabled", &P::enabled, "ours",
              "Put an unorganised sweep back on its profile x beam grid from each point's beam "
              "and sweep angle, so that it takes the organised path."),
      Row("beam_step_deg", &P::beam_step_deg, "deg", Closed(0.001, 10), "LMS4000 datasheet",
          "Angular step between the beams of a profile."),
      Row("max_beam_offset", &P::max_beam_offset, "steps", Closed(0.001, 0.5), "ours",
          "A point's scan angle within this of a beam puts it on the lattice."),
      Row("min_on_lattice", &P::min_on_lattice, "", Closed(0, 1), "ours",
          "Fewer of the valid points on the beam lattice: the cloud is used as it is."),
      Row("profile_tolerance", &P::profile_tolerance, "rad or m", Closed(1e-9, 0.01), "ours",
          "Points whose sweep angle (tilt) or position (linear) differ by less are one "
          "profile; float rounding is ~1e-7, the sweep step ~1e-3."),
      Row("max_collisions", &P::max_collisions, "", Closed(0, 1), "ours",
          "A larger share of points finding their cell taken: not one sweep, used as it is."),
      Row("max_beams", &P::max_beams, "", Closed(1, 65536), "ours",
          "A wider lattice is not one line lidar's fan: used as it is."),
      Row("max_profiles", &P::max_profiles, "", Closed(1, 100000), "ours",
          "More profiles are not one sweep: used as it is."),
  };
  return table;
}

const ParamTable<FrontReturnParams>& FrontReturnParamTable() {
  using P = FrontReturnParams;
  static const ParamTable<P> table = {
      BoolRow("enabled", &P::enabled, "ours",
              "Take out the returns of stretch film and dust: peaks towards the sensor in "
              "every grid direction."),
      Row("min_step_m", &P::min_step_m, "m", Closed(0.0005, 0.1), "ours",
          "A return this much farther than a point lies behind it (3 x the range noise)."),
      Row("max_behind_m", &P::max_behind_m, "m", Closed(0.001, 0.5), "ours",
          "A return farther behind than this is a gap or the wall, not the surface under the "
          "film."),
      Row("reach_cells", &P::reach_cells, "cells", Closed(1, 16), "ours",
          "Cells looked at on each side of a point for a return behind it."),
  };
  return table;
}

const ParamTable<FaceMergeParams>& FaceMergeParamTable() {
  using P = FaceMergeParams;
  static const ParamTable<P> table = {
      BoolRow("enabled", &P::enabled, "ours",
              "Put back together the two halves of a face split along its flap seam."),
      Row("max_separation_m", &P::max_separation_m, "m", Closed(0, 0.1), "ours",
          "The halves are at most this far apart across the seam."),
      Row("side_tolerance_m", &P::side_tolerance_m, "m", Closed(0, 0.05), "ours",
          "Their ends along the seam agree within this (one carton's sides)."),
      Row("max_seam_offset", &P::max_seam_offset, "", Closed(0, 0.5), "ours",
          "The seam lies within this share of the face's height from its middle."),
      Row("max_step_m", &P::max_step_m, "m", Closed(0, 0.05), "ours",
          "The halves' planes at the seam differ by at most this (a flap's lift)."),
      Row("max_slope_deg", &P::max_slope_deg, "deg", Closed(0, 10), "ours",
          "Their slopes along the seam differ by at most this (one rigid face)."),
      Row("band_m", &P::band_m, "m", Closed(0.005, 0.5), "ours",
          "Each half's plane is fitted on this band beside the seam."),
      Row("skip_m", &P::skip_m, "m", Closed(0, 0.1), "ours",
          "Leaving out this much next to the seam (its flanks)."),
  };
  return table;
}

const ParamTable<GrooveSplitParams>& GrooveSplitParamTable() {
  using P = GrooveSplitParams;
  static const ParamTable<P> table = {
      BoolRow("enabled", &P::enabled, "ours",
              "Cut faces along a V-shaped groove (merged pairs); only with post.method evidence."),
      Row("bin_m", &P::bin_m, "m", Closed(0.0005, 0.05), "ours",
          "Profile bin across the cut, about the point spacing (3 mm at 2 m)."),
      Row("strip_m", &P::strip_m, "m", Closed(0.005, 1.5), "ours",
          "The face is cut into strips this long along the cut; each strip votes."),
      Row("inner_m", &P::inner_m, "m", Closed(0, 0.2), "ours",
          "Flanks of the V run from inner_m to window_m either side; window >= inner >= bin."),
      Row("window_m", &P::window_m, "m", Closed(0, 0.2), "ours", "Outer end of the V's flanks."),
      Row("centre_m", &P::centre_m, "m", Closed(0, 0.2), "ours",
          "The V's centre height is the mean within +- this; below inner_m."),
      Row("min_depth_m", &P::min_depth_m, "m", OpenClosed(0, 0.05), "ours",
          "A strip votes when its V is at least this deep (merged pairs 0.9-1.6 mm)."),
      Row("min_share", &P::min_share, "", Closed(0, 1), "ours",
          "Cut when at least this share of the strips vote."),
  };
  return table;
}

const ParamTable<BoxGeometryParams>& BoxGeometryParamTable() {
  using P = BoxGeometryParams;
  static const ParamTable<P> table = {
      Row("min_points", &P::min_points, "", AtLeast(3), "ours",
          "Regions with fewer labelled points are rejected."),
      Row("max_plane_rmse_m", &P::max_plane_rmse_m, "m", Positive(), "ours",
          "A flatter face is a carton; sacks bulge far more."),
      Row("min_size_m", &P::min_size_m, "m", AtLeast(0), "ours",
          "A smaller face side is rejected."),
      Row("max_size_m", &P::max_size_m, "m", Positive(), "ours",
          "A larger face side is rejected; above min_size_m."),
      Row("max_tilt_deg", &P::max_tilt_deg, "deg", OpenClosed(0, 90), "ours",
          "Face normal against the pile normal; larger is a side or top face."),
      Row("grow_m", &P::grow_m, "m", Closed(0, 0.1), "ours",
          "Regions grow this far into the edge band around them, so a face includes its rounded "
          "edges."),
      Row("extent_bin_m", &P::extent_bin_m, "m", Closed(0.0005, 0.1), "ours",
          "Extents: histogram bin along each face axis."),
      Row("extent_min_share", &P::extent_min_share, "", ClosedOpen(0, 1), "ours",
          "An extent ends where bins fall below this x the median bin."),
  };
  return table;
}

const ParamTable<PickParams>& PickParamTable() {
  using P = PickParams;
  const ParamRange nonneg = NonNegative();
  const ParamRange cell = Closed(-1000, 1000);
  static const ParamTable<P> table = {
      EnumRow<P, PickPolicy>("policy", &P::policy,
                             {{"top_down", PickPolicy::kTopDown},
                              {"highest_first", PickPolicy::kHighestFirst},
                              {"nearest_first", PickPolicy::kNearestFirst},
                              {"left_to_right", PickPolicy::kLeftToRight}},
                             "ours", "Order in which boxes are offered."),
      BoolRow("respect_support", &P::respect_support, "ours",
              "Never offer a box that something rests on."),
      Row("support_gap_m", &P::support_gap_m, "m", nonneg, "ours",
          "Rests-on: bottom-to-top edge gap at most this."),
      Row("min_support_overlap_m", &P::min_support_overlap_m, "m", nonneg, "ours",
          "Rests-on: horizontal overlap more than this."),
      Row("row_band_m", &P::row_band_m, "m", nonneg, "ours",
          "top_down: top edges within this count as one row."),
      Row("column_band_m", &P::column_band_m, "m", nonneg, "ours",
          "left_to_right: centres within this are one column."),
      Row("depth_band_m", &P::depth_band_m, "m", nonneg, "ours",
          "nearest_first: pile-z within this counts as equally near."),
      BoolRow("workspace_enabled", &P::workspace_enabled, "ours",
              "Offer only faces whose centre lies in the workspace box (base frame if "
              "calibrated, else sensor frame)."),
      Row("workspace_min_x_m", &P::workspace_min_x_m, "m", cell, "ours", "Workspace box: min x."),
      Row("workspace_min_y_m", &P::workspace_min_y_m, "m", cell, "ours", "Workspace box: min y."),
      Row("workspace_min_z_m", &P::workspace_min_z_m, "m", cell, "ours", "Workspace box: min z."),
      Row("workspace_max_x_m", &P::workspace_max_x_m, "m", cell, "ours",
          "Workspace box: max x, above min x."),
      Row("workspace_max_y_m", &P::workspace_max_y_m, "m", cell, "ours",
          "Workspace box: max y, above min y."),
      Row("workspace_max_z_m", &P::workspace_max_z_m, "m", cell, "ours",
          "Workspace box: max z, above min z."),
      BoolRow("gripper_check", &P::gripper_check, "ours",
              "The suction area grown by edge_margin_m must fit inside the face."),
      Row("suction_width_m", &P::suction_width_m, "m", Positive(), "ours",
          "Suction area along the face width."),
      Row("suction_height_m", &P::suction_height_m, "m", Positive(), "ours",
          "Suction area along the face height."),
      Row("edge_margin_m", &P::edge_margin_m, "m", nonneg, "ours",
          "Keeps the seal off the rounded edges."),
      Row("min_confidence", &P::min_confidence, "", Closed(0, 1), "ours",
          "Boxes below this confidence are not offered."),
  };
  return table;
}

const ParamTable<CalibrationParams>& CalibrationParamTable() {
  using P = CalibrationParams;
  const ParamRange finite = Finite();
  static const ParamTable<P> table = {
      BoolRow("enabled", &P::enabled, "ours",
              "Picks also in the robot base frame through T_base_sensor below."),
      Row("x_m", &P::x_m, "m", finite, "hand-eye calibration", "T_base_sensor translation x."),
      Row("y_m", &P::y_m, "m", finite, "hand-eye calibration", "T_base_sensor translation y."),
      Row("z_m", &P::z_m, "m", finite, "hand-eye calibration", "T_base_sensor translation z."),
      Row("qw", &P::qw, "", finite, "hand-eye calibration",
          "T_base_sensor rotation quaternion w (normalised on use)."),
      Row("qx", &P::qx, "", finite, "hand-eye calibration", "Rotation quaternion x."),
      Row("qy", &P::qy, "", finite, "hand-eye calibration", "Rotation quaternion y."),
      Row("qz", &P::qz, "", finite, "hand-eye calibration", "Rotation quaternion z."),
  };
  return table;
}

namespace {

ParamTable<DetectParams> BuildDetectTable() {
  using P = DetectParams;
  ParamTable<P> t;
  Append(t, Nest("regrid.", &P::regrid, RegridParamTable()));
  Append(t, Nest("front_returns.", &P::front_returns, FrontReturnParamTable()));
  Append(t, Nest("range_walk.", &P::range_walk, RangeWalkParamTable()));
  Append(t, Nest("normals.", &P::normals, NormalParamTable()));
  Append(t, Nest("pile.", &P::pile, PileFrameParamTable()));
  Append(t, Nest("projection.", &P::projection, ProjectionParamTable()));
  Append(t, Nest("watershed.", &P::watershed, WatershedParamTable()));
  // After all post rows, not among them where post.groove_* were: the cell YAML writes one
  // mapping per stage, and a second `post:` would be a duplicate key.
  Append(t, Nest("post.", &P::post, PostProcessParamTable()));
  Append(t, Nest("groove.", &P::groove, GrooveSplitParamTable()));
  Append(t, Nest("face_merge.", &P::face_merge, FaceMergeParamTable()));
  Append(t, Nest("geometry.", &P::geometry, BoxGeometryParamTable()));
  Append(t, Nest("refine.", &P::refine, PoseRefineParamTable()));
  Append(t, Nest("depth.", &P::depth, DepthParamTable()));
  Append(t, Nest("picks.", &P::picks, PickParamTable()));
  Append(t, Nest("calibration.", &P::calibration, CalibrationParamTable()));
  return t;
}

}  // namespace

const ParamTable<DetectParams>& DetectParamTable() {
  static const ParamTable<DetectParams> table = BuildDetectTable();
  return table;
}

std::vector<DetectParamInfo> ListDetectParams(const DetectParams& params) {
  std::vector<DetectParamInfo> out;
  for (const ParamListing& l : ListParams(DetectParamTable(), params))
    out.push_back({l.name, l.type, l.value, l.type == "enum" ? l.range : ""});
  return out;
}

std::string CanonicalDetectParamName(const std::string& name) {
  if (name == "post.groove_split") return "groove.enabled";
  if (name.rfind("post.groove_", 0) == 0) return "groove." + name.substr(12);
  return name;
}

Status SetDetectParam(DetectParams& params, const std::string& name, const std::string& value) {
  return SetParam(DetectParamTable(), params, CanonicalDetectParamName(name), value);
}

Status ApplyDetectOverrides(DetectParams& params, const std::vector<std::string>& assignments) {
  for (const std::string& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0)
      return InvalidArgument("parameter override '" + a + "' is not NAME=VALUE");
    if (Status s = SetDetectParam(params, a.substr(0, eq), a.substr(eq + 1)); !s.ok()) return s;
  }
  return params.Validate();
}

}  // namespace stevedore
