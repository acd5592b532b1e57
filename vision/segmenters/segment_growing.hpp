#pragma once
// Method 9, `segment_growing`: the direct point-cloud segmentation of [Thesis] 4.1.4.
// The feature of a point is its "z-normal", the component of its unit normal along the axis
// the pile faces (the thesis rotated its clouds so that this is z). Points with z-normal
// below the threshold are edges; segments grow from seeds over the k-NN graph through points
// whose z-normal is close to the segment's running mean; finally a majority filter gives each
// point left without a segment the most frequent segment label around it.
//
// It finds the surfaces that face along the axis (carton fronts), not the others (floor, side
// walls, carton sides): by design of [Thesis], those stay unlabelled or are absorbed by the
// majority filter.

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct SegmentGrowingParams {
  int neighbours = 30;              ///< k nearest neighbours ([Thesis] 4.1.4: 30); [1, 100]
  double znormal_threshold = 0.90;  ///< edge below, surface at or above ([Thesis]: 0.90); (0, 1)
  double similarity = 0.10;         ///< a candidate joins when |z-normal - segment mean| is at
                                    ///< most this ([Thesis]: "close to the average", no value;
                                    ///< ours); (0, 1]
  int axis = -1;                    ///< -1 = the dominant normal direction of the scan (largest
                                    ///< eigenvector of sum n n^T: the pile face in a container
                                    ///< scan); 0/1/2 = the sensor's x/y/z; [-1, 2]
  int min_segment_size = 50;        ///< smaller segments are dissolved before the majority
                                    ///< filter [points] ([Thesis]: none given; ours); >= 1
  bool majority_filter = true;      ///< thesis: on
  double majority_radius_m = 0.10;  ///< majority filter neighbourhood [m] ([Thesis]: 1 m in its
                                    ///< 10x scaled coordinates = 0.1 m); (0, 0.2]
  double normal_radius_m = 0.02;    ///< normal support radius [m] ([Thesis] 4.1.3: 2 cm); (0, 0.05]
  int threads = 0;                  ///< 0 = all cores; results do not depend on it; [0, 256]
  Status Validate() const;
};

/// Its parameters; rows are named without a prefix ("segment_growing." in messages).
const ParamTable<SegmentGrowingParams>& SegmentGrowingParamTable();

PlaneSegmentation SegmentSegmentGrowing(const Scan& scan, const SegmentGrowingParams& params = {});

}  // namespace stevedore
