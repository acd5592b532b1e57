#pragma once
// Method 7, `graph_segmentation`: Strom, Richardson & Olson, "Graph-based segmentation for
// colored 3D laser point clouds" ([Paper004]), after Felzenszwalb & Huttenlocher (2004).
//  - Graph: the scan's own mesh, each point joined to its 8 grid neighbours (organised
//    scans); edges longer than `edge_cut_m` are cut. Unorganised scans have no mesh: there
//    each point is joined to its 8 nearest neighbours within edge_cut_m (our stand-in).
//  - Two weights per edge: w_rgb = Euclidean RGB distance (eq. 4), w_norm = angle between the
//    normals [rad] (eq. 5).
//  - Edges sorted on w_rgb alone with a counting sort (the squared RGB distance is an integer
//    in [0, 3 * 255^2]), then a union-find pass: two segments merge iff w_rgb < thresh_rgb and
//    w_norm < thresh_norm of both, thresh = Int + k / |S| (eq. 3), Int_rgb = the merging edge's
//    w_rgb (the largest so far, edges being sorted), Int_norm = the largest w_norm inside the
//    segment (edges are not sorted on it; eq. 3's "largest intra-segment weight" reading).
//  - Felzenszwalb's post-pass: in the same edge order, segments smaller than min_size merge
//    across uncut edges; segments still below min_size are unlabelled.
// Colour is required (FAILED_PRECONDITION otherwise).

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct GraphSegmentationParams {
  double edge_cut_m = 0.25;  ///< mesh edges longer than this are cut [m] ([Paper004] Table 1:
                             ///< 0.25); (0, 10]
  double k_rgb = 9000;       ///< colour scale constant [RGB units x points] ([Paper004] Table 1,
                             ///< fig. 4e: 9000); (0, inf)
  double k_norm = 10;        ///< normal scale constant [rad x points] ([Paper004] Table 1: 10);
                             ///< (0, inf)
  int min_size = 100;        ///< smallest segment [points] ([Paper004] Table 1: 100); >= 1
  double normal_radius_m = 0.02;  ///< normals from vision/normals/normals.hpp with this support
                                  ///< [m]; 0 = the paper's PlanePCA over the 8 mesh neighbours
                                  ///< (noisy at full LMS4000 density; [Paper004] downsampled
                                  ///< first); [0, 0.05]
  int threads = 0;                ///< 0 = all cores; results do not depend on it; [0, 256]
  Status Validate() const;
};

/// Its parameters; rows are named without a prefix ("graph_segmentation." in messages).
const ParamTable<GraphSegmentationParams>& GraphSegmentationParamTable();

PlaneSegmentation SegmentGraph(const Scan& scan, const GraphSegmentationParams& params = {});

}  // namespace stevedore
