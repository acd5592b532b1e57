#pragma once
// The pile-face frame: the plane of the front of the carton wall, with its horizontal axis
// aligned to the container (floor and walls). Replaces the three hand-picked points of
// [Thesis] 4.1.5 (eq. 2-3), which stay available as Method::kThreePoints.
//
// Pile frame P: origin on the face plane (at the inliers' centroid), z = face normal towards
// the sensor, x = horizontal to the right as the sensor sees it, y = up (x cross y = z).

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>

#include "core/status.hpp"
#include "vision/geometry.hpp"
#include "vision/normals/normals.hpp"
#include "vision/scan.hpp"

namespace stevedore {

struct PileFrameParams {
  enum class Method { kAuto, kThreePoints };
  Method method = Method::kAuto;
  int ransac_iterations = 200;      ///< RANSAC trials for the face plane; >= 1
  double inlier_distance_m = 0.04;  ///< face points within this of the plane [m]: the wall is
                                    ///< not flat (depth offsets, bulges); (0, 0.5]
  double min_facing = 0.8;          ///< candidates: cos(normal, direction to the sensor) >= this;
                                    ///< [0, 1)
  int max_samples = 4000;           ///< points drawn for RANSAC and the axis histogram; >= 100
  double perpendicular_max_cos = 0.25;  ///< |n . face| below this votes for the axes; (0, 1)
  int min_axis_votes = 300;             ///< fewer votes: up = sensor z projected on the face
  uint64_t seed = 1;                    ///< RANSAC seed (results are deterministic per seed)
  std::array<Eigen::Vector3d, 3> three_points{};  ///< kThreePoints: P1, P2, P3 [m, sensor]
  Status Validate() const;
};

struct PileFrame {
  Status status = FailedPrecondition("FindPileFrame was not called");
  Eigen::Isometry3d T_sensor_pile = Eigen::Isometry3d::Identity();
  Plane face;                        ///< sensor frame, normal towards the sensor
  size_t inliers = 0;                ///< scan points within inlier_distance_m of the face
  bool axes_from_container = false;  ///< x/y from floor/wall normals (else from sensor z)
  int axis_votes = 0;
  double elapsed_ms = 0;
};

PileFrame FindPileFrame(const Scan& scan,
                        const Normals& normals,
                        const PileFrameParams& params = {});

}  // namespace stevedore
