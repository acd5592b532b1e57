#pragma once
// Method 5, `supervoxel`: voxel cloud connectivity segmentation (Papon et al. 2013) through
// PCL's pcl::SupervoxelClustering with [Paper001]'s settings (sec. 2.5, 3.1), followed by our merge
// of supervoxels into planes: adjacent supervoxels join (union-find over PCL's adjacency graph)
// when their normals differ by less than merge_angle_deg and each centroid lies within
// merge_distance_m of the other's plane.
//
// [Paper001] chose R_seed = 5 m "to contain all points", i.e. very few, huge supervoxels, and found
// the method unsuited to planes (64.5 % accuracy, Table 2); the default keeps that value, so
// expect the same. R_seed around 0.1 m with the merge gives a usable plane segmenter.
// This method calls PCL (its octree adjacency is the method); it is not re-implemented.

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct SupervoxelParams {
  double voxel_resolution_m = 0.01;  ///< R_voxel, octree leaf size [m] ([Paper001] sec. 3.1: 0.01);
                                     ///< [0.008, 1]
  double seed_resolution_m = 5.0;    ///< R_seed, seed grid [m] ([Paper001]: 5.0);
                                     ///< [0.05, 10], > voxel_resolution_m and <= 500 x it
                                     ///< (PCL's growth costs seed / voxel steps)
  double colour_importance = 0.0;    ///< w_c ([Paper001]: 0; our scans have no colour anyway); >= 0
  double spatial_importance = 0.0;   ///< w_s ([Paper001]: 0); >= 0
  double normal_importance = 1.0;    ///< w_n ([Paper001]: 1); >= 0
  bool merge = true;                 ///< merge supervoxels into planes (ours, not in [Paper001])
  double merge_angle_deg = 10.0;     ///< max normal angle between merged supervoxels [deg]
                                     ///< (ours); (0, 90]
  double merge_distance_m = 0.02;    ///< max centroid-to-plane distance [m] (ours); (0, 1]
  int min_segment_size = 50;         ///< smaller segments are dropped [points] (ours); >= 1
  Status Validate() const;
};

/// Its parameters; rows are named without a prefix ("supervoxel." in messages).
const ParamTable<SupervoxelParams>& SupervoxelParamTable();

PlaneSegmentation SegmentSupervoxel(const Scan& scan, const SupervoxelParams& params = {});

}  // namespace stevedore
