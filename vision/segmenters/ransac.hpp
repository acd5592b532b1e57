#pragma once
// Method 1, `ransac`: iterative multi-plane RANSAC (Fischler & Bolles 1981) as compared in
// [Paper001] (sec. 2.1): find the plane with most inliers among the remaining points, take its
// inliers out, repeat until too few points remain. Like PCL's SACSegmentation + ExtractIndices
// loop (the reference in bench/segmenters_bench.cpp), with two speed-ups of ours: hypotheses
// are scored on a fixed random subset of the remaining points (the winner is then scored on
// all of them), and the number of hypotheses adapts to the inlier share found so far.
// Known limitation ([Paper001] sec. 3.2.2): coplanar surfaces far apart become one segment.

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct RansacParams {
  double distance_threshold = 0.03;      ///< inlier distance to the plane [m]; (0, inf)
                                         ///< ([Paper001] sec. 3.1: 0.03 m for noisy laser data)
  int max_iterations = 1000;             ///< hypotheses per plane at most; [1, 10000]
  double probability = 0.99;             ///< adaptive stop: chance that one hypothesis was drawn
                                         ///< from inliers only (PCL's default 0.99); (0, 1)
  int min_inliers = 100;                 ///< a best plane with fewer inliers ends the search and is
                                         ///< not kept [points]; >= 3
  double min_remaining_fraction = 0.05;  ///< stop when fewer than this share of the valid
                                         ///< points is left ([Paper001]: "until the number of
                                         ///< remaining points reaches the predefined number",
                                         ///< no value; ours: PCL's tutorial uses 0.3, which
                                         ///< stops before the carton faces of a container
                                         ///< scan); [0, 1)
  int max_planes = 100;                  ///< at most this many planes; [1, 200]
  int score_sample = 20000;              ///< hypotheses are scored on this many random remaining
                                         ///< points (ours; PCL: on all); [100, 1e6]. The cost
                                         ///< bound: max_planes x max_iterations x score_sample
                                         ///< <= 2e9 (the defaults' product)
  bool refit = true;                     ///< least-squares refit on the inliers, then select the
                      ///< inliers again (PCL's optimize_coefficients, default on)
  int seed = 1;  ///< random seed; results are deterministic per seed; >= 0
  Status Validate() const;
};

/// Its parameters; rows are named without a prefix ("ransac." in messages).
const ParamTable<RansacParams>& RansacParamTable();

PlaneSegmentation SegmentRansac(const Scan& scan, const RansacParams& params = {});

}  // namespace stevedore
