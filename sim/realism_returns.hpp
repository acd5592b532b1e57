#pragma once
// Internal to the simulator: the geometry of a sweep's profiles, the per-cell record of the
// cast, and the realism effects on the returns (range walk, film, dust, multipath, mixed
// pixels) and on the sweep (jitter, drift, encoder error). Not part of the sim API.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <vector>

#include "sim/raycast.hpp"
#include "sim/realism.hpp"
#include "sim/simulator.hpp"
#include "vision/scan.hpp"

namespace stevedore::sim::internal {

/// Geometry of one profile: where its rays start and how they are turned.
struct ProfileGeometry {
  Eigen::Vector3d origin_S = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_S_profile = Eigen::Matrix3d::Identity();
  double value = 0;  ///< tilt [deg] or position [m]
};

/// The nominal (reported) geometry of profile k.
ProfileGeometry Profile(const SweepParams& sweep, int k);

/// The geometry the rays of profile k really have: the reported one plus jitter, drift and
/// encoder error (tilt sweeps; a linear sweep is returned as reported).
ProfileGeometry TrueProfile(const SweepParams& sweep,
                            const SweepErrorParams& errors,
                            double profile_rate_hz,
                            uint64_t seed,
                            int k);

Eigen::Vector3d BeamDirection(const LidarParams& lidar, int beam);

/// Calls fn(a, b, key) once for every pair of neighbouring cells of a rows x cols sweep: along
/// each profile (b = a + 1, key 2a), then across profiles (b = a + cols, key 2a + 1). The veil
/// passes draw their random numbers in this order, so it is part of the simulator's output.
template <typename Fn>
void ForEachNeighbourPair(int rows, int cols, Fn&& fn) {
  for (int k = 0; k < rows; ++k)
    for (int c = 0; c + 1 < cols; ++c) {
      const size_t a = static_cast<size_t>(k) * cols + c;
      fn(a, a + 1, 2 * a);
    }
  for (int k = 0; k + 1 < rows; ++k)
    for (int c = 0; c < cols; ++c) {
      const size_t a = static_cast<size_t>(k) * cols + c;
      fn(a, a + cols, 2 * a + 1);
    }
}

/// Per-cell record of what the beam hit, before labels are assigned.
struct CellHit {
  float true_range = 0;
  int32_t object = -1;
  uint8_t kind = 0;  // SurfaceKind
  uint8_t face = 0;  // BoxFace
  bool veil = false;
  bool spurious = false;    ///< film, dust or multipath: not on a surface, labelled 0
  float surface_range = 0;  ///< range of the hit without noise or walk [m] (realism passes)
};

/// The per-beam realism of one profile: film, dust and range walk, each with its own
/// per-profile stream, drawn for every beam so that the draws never depend on the scene.
class BeamRealism {
 public:
  BeamRealism(const RealismParams& realism, const LidarParams& lidar, uint64_t seed, int k);

  /// Replaces `hit` by a film or dust return where one occurs (kind kFilm / kAirborne) and
  /// returns the range walk to add to its range [m]. `origin_C`, `dir_C`: the ray.
  double Apply(const Scene& scene,
               const Eigen::Vector3d& origin_C,
               const Eigen::Vector3d& dir_C,
               RayHit& hit);

 private:
  const RealismParams& realism_;
  const LidarParams& lidar_;
  std::mt19937_64 walk_rng_, film_rng_, dust_rng_;
};

/// Multipath in concave corners, after the cast and the veil pass: moves the corner cells
/// farther along their reported rays and marks them spurious.
void ApplyMultipath(const MultipathParams& params,
                    const SimParams& sim,
                    uint64_t seed,
                    Scan& scan,
                    std::vector<CellHit>& cells);

/// Extra mixed pixels at depth jumps (order-independent draws); marks them as veil.
void ApplyMixedPixels(const MixedPixelParams& params,
                      const SimParams& sim,
                      uint64_t seed,
                      Scan& scan,
                      std::vector<CellHit>& cells);

}  // namespace stevedore::sim::internal
