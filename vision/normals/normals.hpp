#pragma once
// Surface normals of a scan, oriented towards the sensor.
//
// Organised scans (the fast path): neighbours come from the profile/beam grid. The stencil's
// half-width in cells is chosen per point from the local point spacing so that it spans
// `radius_m`; neighbours farther than radius_m in 3D (across a depth jump, or a veil point)
// are rejected. Unorganised clouds: all points within radius_m, found through a voxel grid.
// Both fit a plane by PCA (smallest eigenvector of the neighbourhood covariance).
//
// Output contract: for a point with fewer than `min_neighbours` accepted neighbours, or an
// invalid point, normal = (NaN, NaN, NaN) and curvature = NaN.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/status.hpp"
#include "vision/scan.hpp"

namespace stevedore {

struct NormalParams {
  double radius_m = 0.02;    ///< neighbourhood radius [m] ([Thesis] 4.1.3: 2 cm); (0, 0.5]
  int max_stencil_half = 8;  ///< organised: largest stencil half-width [cells]; >= 1
  int samples_per_axis = 5;  ///< organised: stencil samples along each grid axis; >= 3, odd
  int min_neighbours = 5;    ///< fewer accepted neighbours (incl. the point) -> NaN; >= 3
  int threads = 0;           ///< 0 = all cores; results do not depend on it
  Status Validate() const;
};

struct Normals {
  Status status = FailedPrecondition("EstimateNormals was not called");
  std::vector<Eigen::Vector3f> normal;  ///< unit, towards the sensor; NaN where not estimated
  std::vector<float> curvature;         ///< lambda_min / (sum of eigenvalues); NaN likewise
  size_t estimated = 0;                 ///< points with a normal
  double elapsed_ms = 0;
  bool organised_path = false;
};

/// Dispatches on scan.IsOrganised().
Normals EstimateNormals(const Scan& scan, const NormalParams& params = {});
Normals EstimateNormalsOrganised(const Scan& scan, const NormalParams& params = {});
/// The reference EstimateNormalsOrganised is tested against: the same stencil and fit
/// computed point by point in scalar code. Same output, bit for bit; slower.
Normals EstimateNormalsOrganisedPointwise(const Scan& scan, const NormalParams& params = {});

/// Organised scans: half-widths [cells] of the grid window around point i that holds every
/// point within radius_m of it, from the distance of the point to its grid neighbours' rays
/// (the sensor geometry, not the surface: a depth jump beside the point does not shrink it);
/// at most max_half. `valid` as Scan::IsValid per cell.
struct GridWindow {
  int rows = 0, cols = 0;
};
GridWindow RadiusWindow(
    const Scan& scan, const std::vector<uint8_t>& valid, size_t i, double radius_m, int max_half);

/// Organised scans, radius-search normals: the PCA plane of *every* valid point within
/// radius_m of the point in 3D, the neighbourhood of PCL's NormalEstimation::setRadiusSearch
/// (and of EstimateNormalsUnorganised), found through the grid instead of a tree. The cells
/// searched are those whose rays pass within radius_m of the point, sized from the sensor
/// geometry (the distance of the point to its grid neighbours' rays), not from the spacing of
/// the surface, so a depth jump next to the point cannot shrink the search the way it shrinks
/// the EstimateNormalsOrganised stencil. Blocks of grid cells whose bounding box lies inside
/// the ball are added whole, those outside it skipped, the rest tested point by point: the
/// result is exact, not sampled (RadiusWindow bounds the search). max_stencil_half caps the
/// searched half-width [cells]; samples_per_axis is not used. Same output contract as above.
Normals EstimateRadiusNormalsOrganised(const Scan& scan, const NormalParams& params = {});
Normals EstimateNormalsUnorganised(const Scan& scan, const NormalParams& params = {});

/// Where the sensor was when point i was measured (sensor frame): the origin for tilt sweeps,
/// (0, 0, sweep_position_m) of its profile for linear sweeps.
Eigen::Vector3f ViewpointOf(const Scan& scan, size_t i);

}  // namespace stevedore
