#pragma once
// Regridding: puts an unorganised line-lidar sweep back on its profile x beam grid, from the
// geometry alone, so that it takes the organised path (grid normals, the range-walk estimate).
//
// Every point of a sweep lies on a ray of the sensor (docs/frames.md): beam c of profile k
// points along R_y(phi_k) (cos theta_c, sin theta_c, 0) for a tilt sweep and along
// (cos theta_c, sin theta_c, 0) from (0, 0, s_k) for a linear one, and range noise, range walk,
// dust, multipath and mixed pixels only move a point along its ray. So from the point alone:
// - its scan angle theta (tilt: atan2(y, hypot(x, z)); linear: atan2(y, x)) lies on the beam
//   lattice theta_0 + c * beam_step, which gives the column;
// - its sweep coordinate (tilt: phi = atan2(-z, x); linear: z) is the same for every point of a
//   profile, up to float rounding (~1e-7), and differs between profiles by the sweep step
//   (LMS4000 at 600 Hz: ~0.05 deg, or ~1-2 mm): points within profile_tolerance are one
//   profile, in ascending order (the first profile first for a sweep from start to end).
//
// The lattice phase theta_0 is measured (the circular mean of theta / beam_step), the model
// (tilt or linear) is the one that puts more points on the lattice. A cloud that fits neither
// (another sensor, points moved into another frame, coordinates rounded in a text file) is
// left as it is, with the reason: the unorganised path handles it.

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "vision/scan.hpp"

namespace stevedore {

struct RegridParams {
  bool enabled = true;
  double beam_step_deg = 0.0833;    ///< angular step of the beams (LMS4000: 0.0833 deg)
  double max_beam_offset = 0.15;    ///< a point on the lattice lies within this many steps of
                                    ///< a beam: float rounding is < 0.001 step at 3 m
  double min_on_lattice = 0.99;     ///< fewer of the valid points on the lattice: left as is
  double profile_tolerance = 1e-5;  ///< sweep coordinates closer than this are one profile
                                    ///< [rad for a tilt sweep, m for a linear one]
  double max_collisions = 0.01;     ///< share of points that find their cell taken (one
                                    ///< return per cell: more means no single sweep)
  int max_beams = 4096;             ///< a wider lattice is not one line lidar's fan
  int max_profiles = 20000;         ///< more profiles are not one sweep (LMS4000: 600/s)
  Status Validate() const;
};

struct RegridResult {
  Status status;
  bool applied = false;    ///< `scan` holds the grid
  std::string sweep;       ///< "tilt" or "linear" when applied
  std::string reason;      ///< why the cloud was left as it is (not applied)
  double on_lattice = 0;   ///< share of the valid points whose scan angle lies on the lattice
  size_t dropped = 0;      ///< valid points off the lattice or in a taken cell (not on the grid)
  int empty_profiles = 0;  ///< rows inserted where the sweep skipped a step (no valid point)
  int rows = 0, cols = 0;  ///< the grid's size (kept when `scan` is released)
  Scan scan;               ///< the grid: rows = profiles, cols = beams; empty if not applied
  /// Per grid cell: the index of its point in the input, or kNoSource.
  std::vector<uint32_t> source;
  static constexpr uint32_t kNoSource = 0xFFFFFFFFu;
  double elapsed_ms = 0;
};

/// The grid of an unorganised `scan` (see above); not applied to an organised scan, when
/// disabled, or when the cloud is no single sweep. Bad params give their status.
RegridResult RegridScan(const Scan& scan, const RegridParams& params = {});

}  // namespace stevedore
