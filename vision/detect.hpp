#pragma once
// Box detection: the whole pipeline of the thesis (sections 4.1-4.2) from a scan to the
// visible carton faces, with the first geometry of every box.

#include <Eigen/Geometry>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "vision/normals.hpp"
#include "vision/pile_frame.hpp"
#include "vision/postprocess.hpp"
#include "vision/projection.hpp"
#include "vision/scan.hpp"
#include "vision/status.hpp"
#include "vision/watershed.hpp"

namespace stevedore {

struct BoxGeometryParams {
  int min_points = 150;             ///< fewer labelled points: rejected
  double max_plane_rmse_m = 0.005;  ///< a flatter face is a carton; sacks bulge far more [m]
  double min_size_m = 0.08;         ///< smaller face side: rejected [m]
  double max_size_m = 1.50;         ///< larger face side: rejected [m]
  double max_tilt_deg = 45.0;       ///< face normal vs pile normal: larger is a side/top face [deg]
  double grow_m = 0.02;             ///< regions grow this far into the edge band around them
                                    ///< (not across depth edges) before points are taken, so a
                                    ///< face includes its rounded edges [m]
  double extent_bin_m = 0.002;      ///< extents: histogram bin along each face axis [m]
  double extent_min_share = 0.2;    ///< extent ends where bins fall below this x median bin
  Status Validate() const;
};

struct DetectParams {
  NormalParams normals;
  PileFrameParams pile;
  ProjectionParams projection;
  WatershedParams watershed;
  PostProcessParams post;
  BoxGeometryParams geometry;
  Status Validate() const;
};

/// Parameters as the thesis published them (k = 5, Otsu, statistical merge), for comparison.
DetectParams ThesisParams();

/// A visible carton face. Frame: x_axis along the width (horizontal-most, to the right as the
/// sensor sees it), y_axis along the height, normal towards the sensor; x cross y = normal.
struct DetectedBox {
  int id = 0;                                        ///< 1..N, also the point label
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< centre of the visible face [m]
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  Eigen::Vector3d x_axis = Eigen::Vector3d::Zero();
  Eigen::Vector3d y_axis = Eigen::Vector3d::Zero();
  double width = 0, height = 0;                        ///< [m]
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< mean of its points (thesis eq. 13)
  double alpha_deg = 0;  ///< angle between its plane and the pile plane (eq. 14)
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();  ///< roll, pitch, yaw of the face frame
                                                      ///< relative to the pile frame (eq. 19-20)
  int num_points = 0;
  double plane_rmse_m = 0;
  double fill = 0;          ///< image region / its rectangle
  double confidence = 0;    ///< [0, 1]
  int image_label = 0;      ///< region in the post-processed label image
  cv::RotatedRect rect_px;  ///< its rectangle in the z-normal image
};

struct RejectedCandidate {
  int image_label = 0;
  std::string reason;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  int num_points = 0;
};

struct Detection {
  Status status = FailedPrecondition("DetectBoxes was not called");
  std::vector<DetectedBox> boxes;
  std::vector<RejectedCandidate> rejected;
  std::vector<uint32_t> point_labels;       ///< per scan point: box id, 0 = none
  std::map<std::string, double> timing_ms;  ///< per stage and "total"
  Normals normals;
  PileFrame frame;
  ZNormalImage image;
  WatershedResult watershed;
  PostProcessResult post;
  cv::Mat1i regions;  ///< post-processed regions grown by grow_m
};

/// Runs every stage. A scan without a pile gives a Detection with status FAILED_PRECONDITION
/// and no boxes; bad parameters give INVALID/OUT_OF_RANGE before any work.
Detection DetectBoxes(const Scan& scan, const DetectParams& params = {});

}  // namespace stevedore
