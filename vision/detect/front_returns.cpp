#include "vision/detect/front_returns.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/normals/normals.hpp"

namespace stevedore {

namespace {

/// mask[c] |= bit where other[c] - centre[c] >= step (false for NaN), c < n. The pointers do not
/// alias, so that the loop vectorises (a uint8_t store may alias anything otherwise).
void MarkFarther(const float* __restrict centre,
                 const float* __restrict other,
                 float step,
                 uint8_t bit,
                 int n,
                 uint8_t* __restrict mask) {
  for (int c = 0; c < n; ++c) mask[c] |= other[c] - centre[c] >= step ? bit : uint8_t{0};
}

}  // namespace

Status FrontReturnParams::Validate() const {
  return CheckParams(FrontReturnParamTable(), *this, "front_returns.");
}

FrontReturnResult FindFrontReturns(const Scan& scan, const FrontReturnParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  FrontReturnResult out;
  auto done = [&] {
    out.elapsed_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return std::move(out);
  };
  if (out.status = params.Validate(); !out.status.ok()) return done();
  if (!params.enabled || !scan.IsOrganised()) return done();
  const int rows = scan.rows(), cols = scan.cols();
  const int reach = params.reach_cells;
  const float step = static_cast<float>(params.min_step_m);
  const float deepest = static_cast<float>(params.max_behind_m);
  // Range from the point's viewpoint (one per profile), on the grid padded by `reach` cells of
  // NaN on every side (NaN = no return, so no bounds to check below).
  const int pcols = cols + 2 * reach;
  std::vector<float> range(static_cast<size_t>(rows + 2 * reach) * pcols,
                           std::numeric_limits<float>::quiet_NaN());
  auto at = [&](int row, int col) {
    return static_cast<size_t>(row + reach) * pcols + static_cast<size_t>(col + reach);
  };
  ParallelBlocks(static_cast<size_t>(rows), 0, [&](size_t lo, size_t hi) {
    for (int row = static_cast<int>(lo); row < static_cast<int>(hi); ++row) {
      const size_t first = static_cast<size_t>(row) * cols;
      const Eigen::Vector3f viewpoint = ViewpointOf(scan, first);
      float* out_row = &range[at(row, 0)];
      for (int col = 0; col < cols; ++col)
        if (scan.IsValid(first + col))
          out_row[col] = ((*scan.points)[first + col].getVector3fMap() - viewpoint).norm();
    }
  });

  // The surface lies behind a cell along a direction when some return within reach on each
  // side lies `step` farther (film over a gap: along the gap the beams that pass the film go
  // deep), or some chord between a return k_a cells on one side and one k_b cells on the other
  // passes `step` behind it, both ends at most `deepest` behind (film on a face seen obliquely:
  // the range changes by mm per cell, and the board a few cells downhill reads nearer than the
  // film in front of it; the chord takes the slope out, and an end in a gap or on the wall would
  // put any point near an edge in front of its chord). A peak has the surface behind in all
  // four directions.
  //
  // First, per cell and per direction and side, whether some return within reach lies `step`
  // farther (bit 2 d + side), one contiguous pass per offset. A chord is an average of its two
  // ends, so a direction with neither bit set has nothing behind: most cells end there.
  constexpr int kDirections[4][2] = {{0, 1}, {1, 0}, {1, 1}, {1, -1}};  // (row, col) steps
  std::vector<uint8_t> far(static_cast<size_t>(rows) * cols, 0);
  ParallelBlocks(static_cast<size_t>(rows), 0, [&](size_t lo, size_t hi) {
    for (int row = static_cast<int>(lo); row < static_cast<int>(hi); ++row) {
      uint8_t* mask = &far[static_cast<size_t>(row) * cols];
      const float* centre = &range[at(row, 0)];
      for (int d = 0; d < 4; ++d)
        for (int side = 0; side < 2; ++side) {
          const int sign = side == 0 ? 1 : -1;
          const std::ptrdiff_t offset =
              sign * (static_cast<std::ptrdiff_t>(kDirections[d][0]) * pcols + kDirections[d][1]);
          const uint8_t bit = static_cast<uint8_t>(1u << (2 * d + side));
          for (int k = 1; k <= reach; ++k)
            MarkFarther(centre, centre + k * offset, step, bit, cols, mask);
        }
    }
  });

  // Then the chords, where one side only has a return behind: the best end on each side on its
  // own, as b A_a + a B_b >= step (a + b) is (A_a - step) / a + (B_b - step) / b >= 0.
  auto chord_behind = [&](size_t i, std::ptrdiff_t offset) {
    const float r = range[i];
    float best_ahead = -std::numeric_limits<float>::infinity(), best_back = best_ahead;
    for (int k = 1; k <= reach; ++k) {
      const float a = range[i + k * offset] - r, b = range[i - k * offset] - r;
      if (a <= deepest) best_ahead = std::max(best_ahead, (a - step) / k);
      if (b <= deepest) best_back = std::max(best_back, (b - step) / k);
    }
    return best_ahead + best_back >= 0;
  };
  std::vector<uint8_t> front(far.size(), 0);
  ParallelBlocks(static_cast<size_t>(rows), 0, [&](size_t lo, size_t hi) {
    for (int row = static_cast<int>(lo); row < static_cast<int>(hi); ++row)
      for (int col = 0; col < cols; ++col) {
        const size_t cell = static_cast<size_t>(row) * cols + col;
        const uint8_t m = far[cell];
        if (!(m & 0x03) || !(m & 0x0C) || !(m & 0x30) || !(m & 0xC0)) continue;
        bool peak = true;
        for (int d = 0; d < 4 && peak; ++d) {
          const uint8_t both = static_cast<uint8_t>(3u << (2 * d));
          if ((m & both) == both) continue;
          peak = chord_behind(at(row, col), static_cast<std::ptrdiff_t>(kDirections[d][0]) * pcols +
                                                kDirections[d][1]);
        }
        front[cell] = peak;
      }
  });
  for (size_t i = 0; i < front.size(); ++i)
    if (front[i]) out.cells.push_back(static_cast<uint32_t>(i));
  return done();
}

}  // namespace stevedore
