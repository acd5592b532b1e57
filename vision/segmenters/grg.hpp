#pragma once
// Method 8, `grg`: segmentation and surface classification of range images after Arbeiter,
// Fuchs, Hampp & Bormann, "Efficient segmentation and surface classification of range images"
// ([Paper003]), written after the paper. Organised scans only (FAILED_PRECONDITION otherwise).
//  - Normals from a fixed 2-D search mask (sec. III-A, Fig. 2): square frames every s_f cells
//    out to s_r, mask points every s_p cells along each frame, mask points failing the depth
//    test dropped; n = sum of cross products of consecutive mask vectors (eq. 1).
//  - Region growing from the upper-left cell over the 4-neighbourhood (Fig. 1): q joins when
//    |q - p| < c * |p|^2 (eq. 2, |p| = range) and the angle between n_q and the segment's
//    average normal is below alpha_th (eq. 3-4); the wave front is a priority queue on that
//    angle so that segments fill homogeneous areas first.
//  - A segment graph whose edges hold the border point pairs between segments (Fig. 3).
//  - Refinement (sec. III-C): normals of border points recomputed from their own segment's
//    mask points only, P_s = share of pairs with angle <= beta_th (eq. 5); P_s > P_th merges.
//  - Classification (sec. III-D): PCA of each segment's points says plane or not; non-planar
//    segments get the dominant per-point principal-curvature class (PCL's method: covariance
//    of the neighbours' normals projected on the tangent plane): plane, cylinder or complex.
//  - Hull: the segment's outer border traced on the grid (OpenCV contour following) and
//    resampled to equal spacing in 3-D, projected onto the plane.
// Thresholds the paper does not give (classification, hull spacing, minimum size) are ours.

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct GrgParams {
  int mask_frame_step = 2;     ///< s_f, distance between mask frames [cells] ([Paper003] Table I:
                               ///< 2); [1, 16]
  int mask_point_step = 2;     ///< s_p, mask point spacing along a frame [cells] (Table I: 2);
                               ///< [1, 16]
  int mask_radius = 8;         ///< s_r, outermost frame [cells] (Table I: 8); [1, 32]; the mask
                               ///< (the three together) holds at most 320 points
  double c = 0.006;            ///< depth threshold factor d_th = c |p|^2 [1/m] (Table I:
                               ///< 0.006); (0, 1]; mask points are tested against d_th times
                               ///< their frame distance
  double alpha_th_rad = 0.61;  ///< growth: max angle to the average normal [rad] (Table I:
                               ///< 0.61); (0, pi/2]
  double beta_th_rad = 0.87;   ///< refinement: smooth border pair angle [rad] (Table I: 0.87);
                               ///< (0, pi/2]
  double p_th = 0.8;           ///< refinement: merge when P_s exceeds this (Table I: 0.8); [0, 1)
  int min_segment_size = 50;   ///< smaller final segments are dropped [points] (ours); >= 1
  double plane_ratio = 0.01;   ///< PCA: planar when lambda_min < this x lambda_mid (ours);
                               ///< (0, 1]
  double flat_curvature = 0.002;  ///< per point: principal curvature pc1 below = plane (ours;
                                  ///< PCL's pc1, variance of projected normals); (0, 1]
  double cylinder_ratio = 0.3;    ///< per point: pc2 < this x pc1 = cylinder, else complex
                                  ///< (ours); (0, 1]
  double hull_spacing_m = 0.01;   ///< hull resampling step along the border [m] (ours); (0, 1]
  int threads = 0;                ///< 0 = all cores; results do not depend on it; [0, 256]
  Status Validate() const;
};

/// Its parameters; rows are named without a prefix ("grg." in messages).
const ParamTable<GrgParams>& GrgParamTable();

PlaneSegmentation SegmentGrg(const Scan& scan, const GrgParams& params = {});

}  // namespace stevedore
