#include "vision/detect/front_returns.hpp"

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cmath>
#include <limits>
#include <vector>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/normals/normals.hpp"

namespace stevedore {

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
  const size_t n = scan.size();
  // Range from the point's viewpoint (one per profile); NaN for an invalid cell.
  std::vector<float> range(n, std::numeric_limits<float>::quiet_NaN());
  ParallelBlocks(static_cast<size_t>(rows), 0, [&](size_t lo, size_t hi) {
    for (size_t row = lo; row < hi; ++row) {
      const size_t first = row * static_cast<size_t>(cols);
      const Eigen::Vector3f viewpoint = ViewpointOf(scan, first);
      for (size_t i = first; i < first + static_cast<size_t>(cols); ++i)
        if (scan.IsValid(i)) range[i] = ((*scan.points)[i].getVector3fMap() - viewpoint).norm();
    }
  });
  const float step = static_cast<float>(params.min_step_m);
  const float deepest = static_cast<float>(params.max_behind_m);
  const int reach = params.reach_cells;
  constexpr int kDirections[4][2] = {{0, 1}, {1, 0}, {1, 1}, {1, -1}};  // (row, col) steps
  // The surface lies behind (row, col) along (dr, dc) when some return within reach on each
  // side lies `step` farther (film over a gap: along the gap the beams that pass the film go
  // deep), or some chord between a return k_a cells on one side and one k_b cells on the other
  // passes `step` behind it, both ends at most `deepest` behind (film on a face seen obliquely:
  // the range changes by mm per cell, and the board a few cells downhill reads nearer than the
  // film in front of it; the chord takes the slope out, and an end in a gap or on the wall would
  // put any point near an edge in front of its chord). A peak has the surface behind in all four
  // directions.
  //
  // One direction through a cell: range minus r on each side (NaN where there is no return)
  // and whether some return on that side lies `step` farther.
  struct Line {
    float ahead[16], back[16];
    bool far_ahead = false, far_back = false;
  };
  auto load = [&](int row, int col, int dr, int dc, float r, Line& l) {
    // Steps that stay on the grid, ahead (+) and back (-).
    auto room = [&](int d, int pos, int size) {
      return d > 0 ? size - 1 - pos : d < 0 ? pos : reach;
    };
    const int ka = std::min({reach, room(dr, row, rows), room(dc, col, cols)});
    const int kb = std::min({reach, room(-dr, row, rows), room(-dc, col, cols)});
    const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(dr) * cols + dc;
    const float* here = range.data() + static_cast<size_t>(row) * cols + col;
    for (int k = 1; k <= reach; ++k) {
      l.ahead[k - 1] = k <= ka ? here[k * stride] - r : std::numeric_limits<float>::quiet_NaN();
      l.back[k - 1] = k <= kb ? here[-k * stride] - r : std::numeric_limits<float>::quiet_NaN();
      l.far_ahead = l.far_ahead || l.ahead[k - 1] >= step;  // false for NaN
      l.far_back = l.far_back || l.back[k - 1] >= step;
    }
  };
  // Some chord with both ends at most `deepest` behind passes `step` behind the cell:
  // b A_a + a B_b >= step (a + b), i.e. (A_a - step) / a + (B_b - step) / b >= 0, so the best
  // end on each side is found on its own.
  auto chord_behind = [&](const Line& l) {
    float best_ahead = -std::numeric_limits<float>::infinity(), best_back = best_ahead;
    for (int k = 1; k <= reach; ++k) {
      if (l.ahead[k - 1] <= deepest) best_ahead = std::max(best_ahead, (l.ahead[k - 1] - step) / k);
      if (l.back[k - 1] <= deepest) best_back = std::max(best_back, (l.back[k - 1] - step) / k);
    }
    return best_ahead + best_back >= 0;
  };
  std::vector<uint8_t> front(n, 0);
  ParallelBlocks(static_cast<size_t>(rows), 0, [&](size_t lo, size_t hi) {
    Line lines[4];
    for (int row = static_cast<int>(lo); row < static_cast<int>(hi); ++row)
      for (int col = 0; col < cols; ++col) {
        const size_t i = static_cast<size_t>(row) * cols + col;
        const float r = range[i];
        if (std::isnan(r)) continue;
        // Cheap test first, in every direction (most cells end here: a face that is not
        // sloped in some direction has nothing behind on either side), then the chords.
        bool peak = true;
        for (int d = 0; d < 4 && peak; ++d) {
          lines[d] = Line{};
          load(row, col, kDirections[d][0], kDirections[d][1], r, lines[d]);
          peak = lines[d].far_ahead || lines[d].far_back;
        }
        for (int d = 0; d < 4 && peak; ++d)
          peak = (lines[d].far_ahead && lines[d].far_back) || chord_behind(lines[d]);
        front[i] = peak;
      }
  });
  for (size_t i = 0; i < n; ++i)
    if (front[i]) out.cells.push_back(static_cast<uint32_t>(i));
  return done();
}

}  // namespace stevedore
