#include "vision/normals/normals.hpp"

#include "vision/normals/normal_params.hpp"

// The params, the viewpoint and the dispatch. One estimator a file: organised.cpp (the stencil
// and its pointwise reference), organised_radius.cpp, unorganised.cpp; what they share is in
// the internal headers moments.hpp (the PCA fit), grid.hpp (the padded grid, the stencil
// sizing) and simd.hpp (the vector types, the eight-lane solve).

#include <cmath>
#include <string>

namespace stevedore {

Status NormalParams::Validate() const {
  if (Status s = CheckParams(NormalParamTable(), *this, "normals."); !s.ok()) return s;
  if (samples_per_axis % 2 == 0)
    return OutOfRange("normals.samples_per_axis = " + std::to_string(samples_per_axis) +
                      ", must be odd");
  return {};
}

Eigen::Vector3f ViewpointOf(const Scan& scan, size_t i) {
  if (scan.IsOrganised() && !scan.profiles.empty()) {
    const double s = scan.profiles[i / static_cast<size_t>(scan.cols())].sweep_position_m;
    if (std::isfinite(s)) return {0.0f, 0.0f, static_cast<float>(s)};
  }
  return Eigen::Vector3f::Zero();
}

Normals EstimateNormals(const Scan& scan, const NormalParams& params) {
  return scan.IsOrganised() ? EstimateNormalsOrganised(scan, params)
                            : EstimateNormalsUnorganised(scan, params);
}

}  // namespace stevedore
