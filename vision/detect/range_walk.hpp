#pragma once
// Range-walk compensation: a time-of-flight receiver triggers earlier on a strong echo than on
// a weak one, so a white label reads a few mm nearer and dark print or tape a few mm farther
// than the board around them (SICK specifies a remission-dependent systematic error for the
// LMS4000). On a carton face that is a depth step exactly along the outline of every label,
// print block and tape strip, which a segmenter takes for a seam.
//
// The bias is a property of the echo's strength, so it is estimated from the scan itself: the
// echo amplitude is normalised for range (RSSI x r^2, the lidar equation; the incidence is
// ignored, front faces are seen within ~35 deg), the bias is a piecewise-linear function of its
// logarithm, and its knots are the robust least-squares fit to the range steps at amplitude
// edges: where, along a profile or across profiles, a flat run of one amplitude meets a flat
// run of another on the same line (a label's outline), the step between them, with the slope
// taken out, is the bias difference of the two amplitudes. The echo of median amplitude (the
// board, on a wall of cartons) is the reference and is not moved. Each point is then moved
// along its beam by minus its bias.
//
// Organised scans only: an unorganised cloud has no runs (DetectBoxes regrids a sweep first).
//
// Without intensity, with too few informative neighbour pairs (a wall of plain cartons), or
// with a curve within the fit's own error, the scan is used as it is.

#include <vector>

#include "core/status.hpp"
#include "vision/scan.hpp"

namespace stevedore {

struct RangeWalkParams {
  bool enabled = true;
  int knots = 8;                       ///< knots of the bias curve, at quantiles of log amplitude
  double max_pair_step_m = 0.008;      ///< a larger step at an amplitude edge is not one surface
  double min_amplitude_ratio = 1.4;    ///< a smaller amplitude change is no edge
  int plateau_cells = 4;               ///< cells of the flat run either side of an edge
  double max_side_ratio = 1.25;        ///< amplitude spread within a run (a label is uniform)
  double max_plateau_rms_m = 0.0015;   ///< range RMS about the run's line (the 0.8 mm noise,
                                       ///< not a rounded edge) [m]
  double max_slope_change_m = 0.0005;  ///< the two runs' slopes agree within this per cell [m]:
                                       ///< 1.4 sigma of the difference of two 4-cell slopes at
                                       ///< 0.8 mm noise; a crease between two faces differs more
  int min_pairs = 300;                 ///< fewer informative pairs: no correction
  double max_bias_m = 0.015;           ///< a knot's bias is clamped to +- this [m]
  double min_bias_m = 0.001;           ///< a curve whose largest bias is below this is not
                                       ///< applied: below the 0.8 mm range noise it splits no
                                       ///< face, and the fit's own error is a few tenths [m]
  Status Validate() const;
};

struct RangeWalkResult {
  Status status;
  bool applied = false;                    ///< the scan was corrected (else it is used as it is)
  size_t pairs = 0;                        ///< informative neighbour pairs in the fit
  std::vector<double> knot_log_amplitude;  ///< log(RSSI x r^2), ascending; empty: no estimate
  std::vector<double> knot_bias_m;  ///< estimated range bias at each knot [m]; > 0 = reads far
  double elapsed_ms = 0;
  /// The bias [m] at a log amplitude, linear between the knots, constant beyond them.
  double BiasAt(double log_amplitude) const;
};

/// Estimates the bias curve of `scan` (see above). Does not change the scan.
RangeWalkResult EstimateRangeWalk(const Scan& scan, const RangeWalkParams& params = {});

/// `scan` with every valid point moved along its beam by minus the bias of its amplitude.
Scan CompensateRangeWalk(const Scan& scan, const RangeWalkResult& walk);
/// The same on `scan` itself (its points must not be shared with another scan).
void CompensateRangeWalkInPlace(Scan& scan, const RangeWalkResult& walk);

}  // namespace stevedore
