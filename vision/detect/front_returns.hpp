#pragma once
// Front returns: the returns of stretch film and dust, which lie in front of the surface their
// beam's neighbours see, are taken out of an organised scan before anything else reads it.
//
// Stretch film returns part of the beams (30-50 %) a few mm in front of the faces it wraps and
// lets the others through to the board; dust returns single beams anywhere in front. Mixed
// among the board's returns, those points make the local planes of the normals two layers
// deep, and the curvature edge vote sees edges all over a wrapped face.
//
// A film or dust return is a peak towards the sensor. In every direction across the grid
// (along the profile, across profiles, both diagonals) the surface lies behind it: some
// return within reach_cells on each side lies min_step_m farther, or the chord between a
// return on one side and one on the other passes min_step_m behind it. The chord takes the
// slope out: on a face seen obliquely the range changes by mm per cell. A surface is no peak
// in every direction: a face is continuous, and a convex carton edge or a strap runs along one
// direction at least. Film over the gap between two cartons is a peak: along the gap the beams
// that pass the film go deep. The beams the film let through keep the faces and the gaps; the
// removed cells are invalid (status kInvalid), as if nothing had come back.
//
// Also removed: about 1 % of a wall's surface cells, at the corners and rims of faces in front
// of deeper ones, where a grid direction along a slanted edge runs off the face and the chord
// across the edge ends on the deeper face (docs/detection.md). Not found: film closer to the
// board than about min_step_m (a 3 mm standoff on the proudest face), and film over a void
// with nothing within range behind it (the film is then the only surface there).
//
// Organised scans only (an unorganised cloud has no grid directions; regrid it first).

#include <cstdint>
#include <vector>

#include "core/status.hpp"
#include "vision/scan.hpp"

namespace stevedore {

struct FrontReturnParams {
  bool enabled = true;
  double min_step_m = 0.0035;  ///< a surface this much behind [m]: 3.5 x the ~1 mm noise of a
                               ///< chord's midpoint minus a point at 0.8 mm range noise
  double max_behind_m = 0.03;  ///< a chord end farther behind is not the surface under the film
                               ///< (a gap, the wall): film is wrapped tight, within ~3 cm [m]
  int reach_cells = 6;         ///< cells looked at on each side: at 50 % film returns one of six
                               ///< is the board with probability 0.98
  Status Validate() const;
};

struct FrontReturnResult {
  Status status;
  std::vector<uint32_t> cells;  ///< the front returns, ascending cell index
  double elapsed_ms = 0;
};

/// The front returns of an organised `scan` (see above); none for an unorganised one or when
/// disabled.
FrontReturnResult FindFrontReturns(const Scan& scan, const FrontReturnParams& params = {});

}  // namespace stevedore
