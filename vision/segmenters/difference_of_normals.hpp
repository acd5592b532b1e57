#pragma once
// Method 4, `difference_of_normals`: DoN-based segmentation (Ioannou et al. 2012) as [Paper001]
// (sec. 2.4) uses it: normals at a small and a large support radius, the DoN vector
// (n(r_s) - n(r_l)) / 2 (eq. 4), removal of the points whose |DoN| exceeds the threshold (the
// edges between planes; PCL's ConditionalRemoval), then Euclidean clustering of the rest.
//
// Normals: both scales are radius-search normals as in PCL's DoN and [Paper001] eq. (4), n(p, r) =
// the PCA plane of every point within r: on unorganised scans through a voxel grid, on
// organised scans through the scan grid (vision/normals/normals.hpp EstimateRadiusNormalsOrganised;
// exact, not sampled). Points without a normal at either scale are removed with the edges.

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct DifferenceOfNormalsParams {
  double small_radius_m = 0.015;       ///< r_s [m] ([Paper001] sec. 3.1: 0.015);
                                       ///< (0, 0.05], < large_radius_m
  double large_radius_m = 0.075;       ///< r_l [m] ([Paper001]: 0.075 = 5 r_s, Ioannou's advice);
                                       ///< (0, 0.15]
  double threshold = 0.1;              ///< points with |DoN| above are removed ([Paper001]: 0.1 was
                                       ///< best); (0, 1]
  double cluster_tolerance_m = 0.015;  ///< Euclidean clustering distance [m] ([Paper001] gives
                                       ///< none; ours: r_s); (0, 0.025]
  int min_cluster_size = 50;           ///< smaller clusters dropped [points] (PCL's DoN tutorial:
                                       ///< 50); >= 1
  int max_cluster_size = 1000000;      ///< larger clusters dropped [points] (PCL's tutorial 1e5;
                                       ///< ours 1e6 as [Paper001]'s CEC, walls are larger); >= min
  int threads = 0;                     ///< 0 = all cores; results do not depend on it; [0, 256]
  Status Validate() const;
};

/// Its parameters; rows are named without a prefix ("difference_of_normals." in messages).
const ParamTable<DifferenceOfNormalsParams>& DifferenceOfNormalsParamTable();

PlaneSegmentation SegmentDifferenceOfNormals(const Scan& scan,
                                             const DifferenceOfNormalsParams& params = {});

}  // namespace stevedore
