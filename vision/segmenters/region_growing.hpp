#pragma once
// Method 2, `region_growing`: smoothness-constrained region growing (Rabbani et al. 2006) as
// PCL's pcl::RegionGrowing implements it and [Paper001] (sec. 2.2) evaluates it: seeds in order of
// increasing curvature; a neighbour joins the region when the angle between its normal and
// the current point's normal is below the smoothness threshold (PCL's "smooth mode" compares
// with the point it is reached from, |cos|); it becomes a seed itself when its curvature is
// below the curvature threshold. Regions outside [min, max] size are dropped.
//
// Ours vs PCL (bench/segmenters_bench.cpp measures both): the same algorithm over our normals
// (vision/normals/normals.hpp, the organised fast path on organised scans) and a k-NN graph built
// on all cores. One deliberate difference: PCL lets points without a finite normal join any
// region (NaN comparisons pass); here they stay unlabelled.

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct RegionGrowingParams {
  int neighbours = 30;                  ///< k nearest, counting the point itself as PCL does
                                        ///< ([Paper001] sec. 3.1, PCL's tutorial: 30); [2, 100]
  double smoothness_deg = 3.0;          ///< max angle between neighbouring normals [deg]
                                        ///< ([Paper001]: 3); (0, 90]
  double curvature_threshold = 1.0;     ///< points below this curvature grow further ([Paper001]:
                                        ///< 1, i.e. every point, as curvature <= 1/3); (0, inf)
  int min_segment_size = 50;            ///< smaller regions are dropped [points] (PCL tutorial 50);
                                        ///< >= 1
  int max_segment_size = 1000000;       ///< larger regions are dropped [points] (PCL tutorial 1e6);
                                        ///< >= min_segment_size
  double normal_radius_m = 0.02;        ///< normal support radius [m] (vision/normals/normals.hpp;
                                        ///< [Thesis] 4.1.3: 2 cm); (0, 0.05]
  double max_neighbour_distance_m = 0;  ///< k-NN beyond this are ignored [m]; 0 = no limit (PCL)
  int threads = 0;                      ///< 0 = all cores; results do not depend on it; [0, 256]
  Status Validate() const;
};

/// Its parameters; rows are named without a prefix ("region_growing." in messages).
const ParamTable<RegionGrowingParams>& RegionGrowingParamTable();

PlaneSegmentation SegmentRegionGrowing(const Scan& scan, const RegionGrowingParams& params = {});

}  // namespace stevedore
