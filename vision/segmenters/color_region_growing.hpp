#pragma once
// Method 6, `color_region_growing`: the colour-enhanced hybrid region growing of [Paper000]
// (Wen et al., ISPRS Annals II-1, 2014), written after the paper (PCL has no such method).
//  - Per point, over its k nearest neighbours within r: the PCA normal and curvature (eq. 1-2)
//    and the first three colour moments of H, S and V (mean, standard deviation, cube root of
//    the third central moment; eq. 3-5), a 9-vector.
//  - Seeds in order of the unstable value U = alpha * Sigma + (1 - alpha) * curvature (eq. 6),
//    Sigma = the mean of the three second-order moments.
//  - Growth over the same neighbourhoods; q joins p's segment (eq. 7-10) when they are
//    connected (q is one of p's neighbours within r) and
//      d_colour < colour_strict  OR  angle < angle_strict  OR
//      (angle < angle_loose AND d_colour < colour_loose),
//    d_colour = Euclidean distance of the moment vectors, angle between the normals.
// The symbols of eq. (6)-(10) survive in our copy of [Paper000] but their threshold values do not;
// the defaults below are ours and say so. Colour is required (FAILED_PRECONDITION otherwise).

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct ColorRegionGrowingParams {
  double alpha = 0.7;             ///< hybrid seed weight ([Paper000] sec. 4.1: 0.7 was best);
                                  ///< [0, 1]
  int neighbours = 30;            ///< k nearest for normals, moments and growth ([Paper000]: "k
                                  ///< neighbour points of radius r", values lost; ours as
                                  ///< region_growing); [3, 100]
  double radius_m = 0.02;         ///< r [m] (value lost; ours, [Thesis] 4.1.3); (0, 0.05]
  double colour_strict = 0.01;    ///< epsilon_1 on the moment distance, alone enough to join
                                  ///< (value lost; ours); [0, 2], 0 = this case off
  double angle_strict_deg = 3.0;  ///< theta_1, alone enough (value lost; ours = [Paper001]'s region
                                  ///< growing smoothness); [0, 90], 0 = off
  double angle_loose_deg = 10.0;  ///< theta_2 >> theta_1, with colour_loose (ours); [0, 90],
                                  ///< 0 = this case off
  double colour_loose = 0.05;     ///< epsilon_2 >> epsilon_1, with angle_loose (ours); [0, 2]
  int min_segment_size = 50;      ///< smaller segments are dropped [points] (ours); >= 1
  int threads = 0;                ///< 0 = all cores; results do not depend on it; [0, 256]
  Status Validate() const;
};

/// Its parameters; rows are named without a prefix ("color_region_growing." in messages).
const ParamTable<ColorRegionGrowingParams>& ColorRegionGrowingParamTable();

PlaneSegmentation SegmentColorRegionGrowing(const Scan& scan,
                                            const ColorRegionGrowingParams& params = {});

}  // namespace stevedore
