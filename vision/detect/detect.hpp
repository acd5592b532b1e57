#pragma once
// Box detection from one scan: the pipeline of [Thesis] 4.1-4.2 (normals, pile frame,
// projection, watershed, post-processing, back to 3D) with the changes of docs/detection.md,
// then pose refinement, depth, plausibility gates and the pick order. DetectBoxes runs the
// stages in order; each stage is a Params + function + Result in its own file.

#include <Eigen/Geometry>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "vision/detect/box_geometry.hpp"
#include "vision/detect/face_merge.hpp"
#include "vision/detect/front_returns.hpp"
#include "vision/detect/groove_split.hpp"
#include "vision/detect/pile_frame.hpp"
#include "vision/detect/postprocess.hpp"
#include "vision/detect/projection.hpp"
#include "vision/detect/range_walk.hpp"
#include "vision/detect/regrid.hpp"
#include "vision/detect/watershed.hpp"
#include "vision/normals/normals.hpp"
#include "vision/picks.hpp"
#include "vision/pose/depth.hpp"
#include "vision/pose/refine.hpp"
#include "vision/scan.hpp"

namespace stevedore {

struct DetectParams {
  RegridParams regrid;              ///< an unorganised sweep back on its grid, first
  FrontReturnParams front_returns;  ///< film and dust returns taken out next
  RangeWalkParams range_walk;       ///< range bias of the echo amplitude, taken out then
  NormalParams normals;
  PileFrameParams pile;
  ProjectionParams projection;
  WatershedParams watershed;
  PostProcessParams post;
  GrooveSplitParams groove;       ///< after post-processing (vision/detect/groove_split.hpp)
  FaceMergeParams face_merge;     ///< after the groove split: faces split at a flap seam
  BoxGeometryParams geometry;     ///< back to 3D (vision/detect/box_geometry.hpp)
  PoseRefineParams refine;        ///< robust plane, rectangle, confidence, gates
  DepthParams depth;              ///< depth from a visible top or side face (needs
                                  ///< refine.enabled); the catalogue is the fallback
  PickParams picks;               ///< pick order, workspace, gripper fit
  CalibrationParams calibration;  ///< T_base_sensor for picks in the robot base frame
  /// Expected carton sizes; empty: the gates fall back to geometry.min/max_size_m.
  /// Not in the name=value field table (a list): `--catalogue FILE.json` or the cell YAML.
  std::vector<BoxCatalogueEntry> catalogue;
  Status Validate() const;
};

/// Parameters as [Thesis] published them (k = 5, Otsu, statistical merge, no groove split),
/// for comparison.
DetectParams ThesisParams();

struct Detection {
  Status status = FailedPrecondition("DetectBoxes was not called");
  std::vector<DetectedBox> boxes;
  std::vector<RejectedCandidate> rejected;
  std::vector<uint32_t> point_labels;  ///< per scan point (of the input): box id, 0 = none
  /// Per stage [ms]: regrid, front_returns, range_walk, normals, pile_frame, projection, watershed,
  /// postprocess (with the groove split), geometry, refine, depth, picks; and "total". A failed
  /// stage ends the list (with "total"); refused input (bad params or scan, no point in front) has
  /// no timing.
  std::map<std::string, double> timing_ms;
  /// Whether an unorganised scan was put on its grid (without the grid: its scan and source
  /// are released). When it was, the stage results below (normals, image pixels' points) index
  /// the grid, not the input; point_labels index the input.
  RegridResult regrid;
  /// The film and dust returns taken out (cells of the grid the stages see).
  FrontReturnResult front_returns;
  RangeWalkResult range_walk;  ///< the bias curve taken out of the scan (applied = it was)
  Normals normals;
  PileFrame frame;
  ZNormalImage image;
  WatershedResult watershed;
  PostProcessResult post;      ///< the regions after post-processing and the groove split
  GrooveSplitResult groove;    ///< the groove split's cuts and time
  FaceMergeResult face_merge;  ///< split faces put back together
  cv::Mat1i regions;           ///< post.labels grown by geometry.grow_m (BoxGeometryResult)
  // Picks (PlanPicks on the boxes); poses in the base frame when has_base.
  std::vector<PickTarget> picks;  ///< ordered, pickable boxes only
  std::vector<int> pick_order;    ///< box ids of picks, in order
  bool has_base = false;          ///< calibration.enabled
  Eigen::Isometry3d T_base_sensor = Eigen::Isometry3d::Identity();
};

/// How a caller stops a detection it no longer wants (its client cancelled, its deadline
/// passed, the service is stopping): asked before every stage and before each box's
/// refinement and depth, from any thread; true = stop. It must be cheap and thread-safe
/// (reading an atomic flag or the clock).
using StopRequested = std::function<bool()>;

/// Runs every stage. Bad parameters give their OUT_OF_RANGE / INVALID_ARGUMENT status and a
/// malformed scan INVALID_ARGUMENT, both before any work; a scan without a valid point in front
/// of the sensor or without a pile gives FAILED_PRECONDITION and no boxes; otherwise the first
/// failed stage's status. When `stop` says so, the detection ends at the next check with
/// CANCELLED naming the stage it did not start, and no boxes.
Detection DetectBoxes(const Scan& scan,
                      const DetectParams& params = {},
                      const StopRequested& stop = {});

}  // namespace stevedore
