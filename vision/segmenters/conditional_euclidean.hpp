#pragma once
// Method 3, `conditional_euclidean`: conditional Euclidean clustering (PCL's
// pcl::ConditionalEuclideanClustering) with the dominant-axis condition of [Paper001] (sec. 2.3,
// eq. 3): two points within the radius join the same cluster when the largest component of
// their normals is on the same axis. The component is taken in absolute value: normals are
// oriented towards the sensor, so a floor and a ceiling (or two facing walls) must both map to
// their axis. Clusters outside [min, max] size are dropped.
//
// Ours vs PCL: the condition is symmetric and transitive, so PCL's breadth-first growth equals
// the connected components of the radius graph restricted to same-axis pairs; we build that
// graph on all cores and join it with a union-find.

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct ConditionalEuclideanParams {
  double radius_m = 0.015;         ///< cluster tolerance [m] ([Paper001] sec. 3.1: 0.015, about 30
                                   ///< neighbours on its data); (0, 0.025]
  int min_cluster_size = 3000;     ///< smaller clusters are dropped [points] ([Paper001]: 3000);
                                   ///< >= 1
  int max_cluster_size = 1000000;  ///< larger clusters are dropped [points] ([Paper001]: 1e6);
                                   ///< >= min_cluster_size
  double normal_radius_m = 0.02;   ///< normal support radius [m] ([Thesis] 4.1.3); (0, 0.05]
  int threads = 0;                 ///< 0 = all cores; results do not depend on it; [0, 256]
  Status Validate() const;
};

/// Its parameters; rows are named without a prefix ("conditional_euclidean." in messages).
const ParamTable<ConditionalEuclideanParams>& ConditionalEuclideanParamTable();

PlaneSegmentation SegmentConditionalEuclidean(const Scan& scan,
                                              const ConditionalEuclideanParams& params = {});

}  // namespace stevedore
