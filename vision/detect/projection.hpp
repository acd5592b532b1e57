#pragma once
// Orthographic projection of the scan onto the pile face: the footprint-dilated z-normal image
// ([Thesis] 4.1.5), with an occlusion test and depth edges added so that the wall behind a gap
// cannot bridge two cartons.
//
// Image geometry: pixel (row, col) covers pile-frame u in [u_min + col * px, + px) and
// v in (v_max - (row + 1) * px, v_max - row * px]: row 0 is the top, columns run to the right
// as the sensor sees the pile. Empty pixels: znormal 0, depth NaN, no points.

#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "core/status.hpp"
#include "vision/detect/pile_frame.hpp"
#include "vision/normals/normals.hpp"
#include "vision/scan.hpp"

namespace stevedore {

struct ProjectionParams {
  double pixel_size_m = 0.0;        ///< image pixel edge [m]; 0 = pixel_per_spacing x the measured
                                    ///< point spacing on the face, clamped to [1.5, 10] mm
  double pixel_per_spacing = 0.75;  ///< see pixel_size_m; (0, 4]. Ours: scores as 0.5 and 1.0
                                    ///< with 2.25x fewer pixels than 0.5 for the image stages
                                    ///< (docs/detection.md, "Projection defaults")
  int footprint_px = 5;             ///< laser footprint, square side [px] ([Thesis] 4.1.5: k = 5);
                                    ///< odd
  bool adaptive_footprint = false;  ///< footprint from the local point spacing instead of k
                                    ///< ([Thesis] 7.3, "deformable projection")
  double front_m = 0.30;            ///< project points up to this far in front of the face [m]
  double behind_m = 1.00;           ///< and up to this far behind it [m]
  double occlusion_m = 0.03;        ///< a point this far behind the front-most surface of its pixel
                                    ///< does not paint it (the wall seen through a gap) [m]
  double depth_edge_m = 0.02;       ///< front-depth step between neighbouring pixels that makes a
                                    ///< boundary (z-normal 0) [m]
  double edge_curvature = 0.005;    ///< edge points: surface variation (normals.curvature) above
                                    ///< this; (0, 1], 1 = off ([Thesis] uses the z-normal
                                    ///< only). The grooves between touching cartons bend the
                                    ///< surface but barely tilt a 2 cm plane fit; the value lies
                                    ///< between faces and edge bands (docs/detection.md,
                                    ///< "Projection defaults")
  double edge_znormal = 0.90;       ///< edge points also: z-normal below this ([Thesis] 4.1.4:
                                    ///< 0.90)
  int edge_window_px = 5;           ///< edge vote window [px]; odd
  double edge_share = 0.30;         ///< a pixel is an edge (z-normal 0) when at least this share
                                    ///< (and 2) of the front points in its window are edge points;
                                    ///< unlike the max z-normal, a vote cannot be painted over by
                                    ///< the footprints of the faces either side; 1 = off
  double edge_min_length_m = 0.02;  ///< keep only edge pixels on horizontal or vertical runs
                                    ///< at least this long [m] (grooves are lines, curvature
                                    ///< noise makes blobs); >= 0, 0 = keep all (docs/detection.md,
                                    ///< "Projection defaults")
  double equalise_spacing_m = 0.0;  ///< density equalisation ([Thesis] 4.1.1): where points are
                                    ///< denser than this spacing, only a share paints the image
                                    ///< [m]; 0 = off (off by default: thinned faces get
                                    ///< holes, docs/detection.md)
  int max_image_side = 6000;        ///< larger images are refused [px]
  Status Validate() const;
};

struct ZNormalImage {
  Status status = FailedPrecondition("ProjectZNormals was not called");
  cv::Mat1f znormal;   ///< max z-normal over the footprints, [0, 1]; 0 = empty/edge
  cv::Mat1f depth;     ///< front-most height above the face plane [m]; NaN = empty
  cv::Mat1b boundary;  ///< 255 on depth edges
  cv::Mat1b edges;     ///< 255 where the edge vote says so
  double pixel_size_m = 0;
  double spacing_m = 0;         ///< measured point spacing on the face [m]
  double u_min = 0, v_max = 0;  ///< pile-frame coordinates of the image's top-left corner [m]
  Eigen::Isometry3d T_sensor_pile = Eigen::Isometry3d::Identity();
  std::vector<int32_t> point_pixel;     ///< per scan point: row * cols + col, -1 = not projected
  std::vector<uint8_t> point_front;     ///< per scan point: 1 = not occluded at its pixel
  std::vector<uint32_t> pixel_offsets;  ///< CSR: points of pixel p are
  std::vector<uint32_t> pixel_points;   ///< pixel_points[pixel_offsets[p] .. pixel_offsets[p+1])
  size_t projected = 0;                 ///< points that landed in the image
  double elapsed_ms = 0;

  /// Whether the pixel -> points index and the per-point arrays belong to a scan of
  /// `scan_points` points and to label images of rows x cols, with a pixel size: what the
  /// stages that read a region's points (groove split, face merge) need.
  bool IndexesScan(size_t scan_points, int rows, int cols) const {
    return pixel_offsets.size() == static_cast<size_t>(rows) * static_cast<size_t>(cols) + 1 &&
           point_front.size() == scan_points && point_pixel.size() == scan_points &&
           pixel_size_m > 0;
  }
  /// Pile-frame (u, v) of a pixel centre, and back.
  Eigen::Vector2d PixelCentre(double row, double col) const {
    return {u_min + (col + 0.5) * pixel_size_m, v_max - (row + 0.5) * pixel_size_m};
  }
  Eigen::Vector2d ToPixel(const Eigen::Vector2d& uv) const {  ///< (col, row), continuous
    return {(uv.x() - u_min) / pixel_size_m - 0.5, (v_max - uv.y()) / pixel_size_m - 0.5};
  }
};

ZNormalImage ProjectZNormals(const Scan& scan,
                             const Normals& normals,
                             const PileFrame& frame,
                             const ProjectionParams& params = {});

}  // namespace stevedore
