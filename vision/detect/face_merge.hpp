#pragma once
// Face merge: puts back together the two halves of one carton face that a seam inside the face
// split. The outer flaps of a regular slotted carton (FEFCO 0201) meet along the long axis of
// the flap face, at its middle; a flap that stands slightly open leaves a groove a few mm deep
// and wide there, which looks like the seam between two cartons to the edge vote and to the
// groove split. Two real cartons and the two flaps of one differ in what a rigid carton
// keeps:
//   - the seam of a flap face runs along the long side of the whole face, at its middle; two
//     stacked or side-by-side cartons meet along the short side of their union (each face is
//     less than twice as long as it is high);
//   - both flaps share the carton's sides: the two parts end at the same place along the seam;
//   - both flaps lie on the carton's face plane: the same slope along the seam and, at the
//     seam, the same height within the lift of a flap (a few mm), while two cartons stand at
//     their own depth and yaw.
// Two sides that pass all three, with nothing between them but the seam, become one region. A
// side is one region, or the regions just across from it within its ends (a half that a dent
// or a label cut in two); each region joins one seam at most (a face has one flap seam).
// A pair of real cartons fails the first test unless each face is more than twice as long as
// high, and then must also agree in depth, yaw and extent to be merged.

#include "core/status.hpp"
#include "vision/detect/postprocess.hpp"
#include "vision/detect/projection.hpp"
#include "vision/scan.hpp"

namespace stevedore {

struct FaceMergeParams {
  bool enabled = true;
  double max_separation_m = 0.05;   ///< the parts are at most this far apart across the seam [m]:
                                    ///< the edge band of a seam spans the 2 cm normal radius
                                    ///< either side
  double side_tolerance_m = 0.008;  ///< their ends along the seam agree within this [m]
  double max_seam_offset = 0.15;    ///< seam within this share of the union's height from its
                                    ///< middle (flaps are cut to half the face)
  double max_step_m = 0.005;        ///< the parts' planes at the seam differ by at most this [m]
  double max_slope_deg = 0.2;       ///< their slopes along the seam by at most this [deg]
  double band_m = 0.06;             ///< plane fit on this band of each part beside the seam [m]
  double skip_m = 0.012;            ///< leaving out this much next to the seam (its flanks) [m]
  Status Validate() const;
};

struct FaceMergeResult {
  Status status = FailedPrecondition("MergeSplitFaces was not called");
  int merged = 0;  ///< pairs put back together
  double elapsed_ms = 0;
};

/// Merges split faces of `post` in place (labels; segments rebuilt in label order; a merged
/// part's label disappears and the seam pixels between the parts join the face). Reads the
/// points of `scan` through the pixel index of `image`. Nothing is merged, with an ok status,
/// when params.enabled is false or there are fewer than two regions.
FaceMergeResult MergeSplitFaces(const Scan& scan,
                                const ZNormalImage& image,
                                const FaceMergeParams& params,
                                PostProcessResult& post);

}  // namespace stevedore
