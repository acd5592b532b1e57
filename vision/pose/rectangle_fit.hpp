#pragma once
// Rectangle of a face in its plane: the points are projected into the plane and the
// minimum-area enclosing rectangle of their convex hull is found by testing every hull edge
// direction (the rotating-calipers theorem of Freeman & Shapira 1975: a minimum-area rectangle
// has one side collinear with a hull edge). Unlike min/max along fixed axes it follows the
// in-plane rotation of the face. Optionally robust (trim_fraction > 0): a trimmed-area search
// finds the approximate angle, points far beyond that rectangle are dropped, the calipers run
// on the rest and the extents are trimmed quantiles, so a few stray points neither rotate nor
// grow it (see rectangle_fit.cpp for the steps).

#include <Eigen/Core>
#include <vector>

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/geometry.hpp"

namespace stevedore {

struct RectangleFitParams {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  ///< vertical of the points' frame (sensor: z
                                                  ///< up); of the two rectangle axes the one
                                                  ///< with the smaller |dot(axis, up)| is x
  Eigen::Vector3d x_reference = -Eigen::Vector3d::UnitY();  ///< x_axis is signed so that
                                                            ///< dot(x_axis, x_reference) >= 0
                                                            ///< (sensor: -y = right as the
                                                            ///< sensor sees it, docs/frames.md)
  double trim_fraction = 0.0;  ///< robust extents: share of the points allowed beyond each of
                               ///< the four sides; [0, 0.2). 0 = exact minimum-area rectangle
                               ///< of all points. With > 0 the quantile extents are widened by
                               ///< trim / (1 - 2 trim) of the span on each side, which is exact
                               ///< for uniformly sampled faces (a laser face is close to it)
  int max_orientation_points = 4000;  ///< robust mode only: orientation is searched on at most
                                      ///< this many points (evenly strided); [100, 100000]
  double coverage_cell_m = 0.01;  ///< coverage grid cell side [m]; [0.001, 1]; must be larger than
                                  ///< about 2 x the point spacing (LMS4000 at 2 m: ~3 mm) or
                                  ///< empty cells between scan lines count as holes
  Status Validate() const;
};

struct RectangleFitResult {
  Status status = FailedPrecondition("FitRectangle was not called");
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< rectangle centre, on the plane [m]
  Eigen::Vector3d x_axis = Eigen::Vector3d::Zero();  ///< along `width`, see the params
  Eigen::Vector3d y_axis = Eigen::Vector3d::Zero();  ///< normal x x_axis: with the normal
                                                     ///< towards the sensor and x to the right,
                                                     ///< y is up (the face frame of detect.hpp)
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< the plane's normal as given
  double width = 0;                                  ///< extent along x_axis [m]
  double height = 0;                                 ///< extent along y_axis [m]
  double coverage = 0;        ///< share of grid cells over the rectangle holding a point; [0, 1]
  int num_points = 0;         ///< points used
  int num_hull_vertices = 0;  ///< convex hull of the projected points
};

/// The rows of the three numbers (named without a prefix; "rectangle_fit." in messages); up and
/// x_reference are frame conventions set by the caller and checked by Validate(). Detection
/// does not reach this struct: PoseRefineParams holds its own rect_* rows and copies them in.
const ParamTable<RectangleFitParams>& RectangleFitParamTable();

/// Fits the rectangle of `points` (any frame) in `plane` (unit normal; the points need not lie
/// exactly on it, they are projected). Ambiguities, by design: at 45 deg in-plane (both axes
/// equally horizontal) and for a face whose normal is along `up` (a top face) the choice of
/// x among the two axes is arbitrary; with x_reference along the normal the sign of x is. Fails
/// with INVALID_ARGUMENT for bad params, a non-finite point or a plane without a unit normal, and
/// FAILED_PRECONDITION for fewer than 3 points or points whose projections are collinear (a
/// rectangle side < 1e-6 m).
RectangleFitResult FitRectangle(const std::vector<Eigen::Vector3d>& points,
                                const Plane& plane,
                                const RectangleFitParams& params = {});

}  // namespace stevedore
