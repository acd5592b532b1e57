// EstimateNormalsOrganised and its point-by-point reference EstimateNormalsOrganisedPointwise:
// the PCA plane of a stencil of grid samples sized from the local point spacing.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "vision/normals/grid.hpp"
#include "vision/normals/moments.hpp"
#include "vision/normals/normals.hpp"
#include "vision/normals/simd.hpp"

namespace stevedore {

using normals_internal::Cell;
using normals_internal::D4;
using normals_internal::Empty;
using normals_internal::F4;
using normals_internal::FitBatch;
using normals_internal::FitLanes;
using normals_internal::FitResult;
using normals_internal::ForRowChunks;
using normals_internal::HalfWidthOf;
using normals_internal::I4;
using normals_internal::kFitLanes;
using normals_internal::kLanes;
using normals_internal::kNaN;
using normals_internal::Moments;
using normals_internal::Moments4;
using normals_internal::MsSince;
using normals_internal::OrganisedSetup;
using normals_internal::PaddedGrid;
using normals_internal::SetUpOrganised;
using normals_internal::Spacing;
using normals_internal::Sqrt;
using normals_internal::StencilStep;
using normals_internal::StoreFit;
using normals_internal::Transpose;
using normals_internal::Wide;
using normals_internal::Xyz4;

namespace {

/// Spacing() of the four points at `p` .. p + 3 (centres px, py, pz) along the grid offset
/// `off` (cells): k = 1, else k = 2, else 0. A cell beyond the grid is a NaN of the border,
/// which fails like Spacing()'s end of the grid. (always_inline: GCC kept it a call, a cost
/// that showed in the profile; docs/detection.md, "Normals".)
__attribute__((always_inline)) inline F4 Spacing4(const Cell* p,
                                                  ptrdiff_t off,
                                                  const Xyz4& c,
                                                  F4 r2) {
  const Xyz4 a = Transpose(p + off, p + off + 1, p + off + 2, p + off + 3);
  const Xyz4 b = Transpose(p + 2 * off, p + 2 * off + 1, p + 2 * off + 2, p + 2 * off + 3);
  const F4 ax = a.x - c.x, ay = a.y - c.y, az = a.z - c.z;
  const F4 bx = b.x - c.x, by = b.y - c.y, bz = b.z - c.z;
  const F4 d1 = Sqrt(ax * ax + ay * ay + az * az), d2 = Sqrt(bx * bx + by * by + bz * bz);
  const F4 s2 = d2 / 2.0f;
  return d1 * d1 < r2 ? d1 : (d2 * d2 < r2 ? s2 : F4{});
}

/// Moments::AddMasked of the stencil samples of four points at once: point l at centre[l],
/// its samples at centre[l] + kr row_step[l] + kc col_step[l], |kr|, |kc| <= half, in the
/// point-by-point order (kr outer, kc inner).
Moments4 Sum4(const Cell* const centre[kLanes],
              const ptrdiff_t row_step[kLanes],
              const ptrdiff_t col_step[kLanes],
              int half,
              const Xyz4& p,
              float r2) {
  auto keep = [](F4 v, I4 m) { return reinterpret_cast<F4>(reinterpret_cast<I4>(v) & m); };
  const F4 rr = F4{} + r2, one = F4{} + 1.0f;
  Moments4 s;
  auto add = [&](const Cell* const row[kLanes], int kc) {
    const Xyz4 q = Transpose(row[0] + kc * col_step[0], row[1] + kc * col_step[1],
                             row[2] + kc * col_step[2], row[3] + kc * col_step[3]);
    const F4 dx0 = q.x - p.x, dy0 = q.y - p.y, dz0 = q.z - p.z;
    const I4 in = dx0 * dx0 + dy0 * dy0 + dz0 * dz0 <= rr;  // all-zero lanes for NaN
    const F4 dx = keep(dx0, in), dy = keep(dy0, in), dz = keep(dz0, in);
    s.n += keep(one, in), s.sx += dx, s.sy += dy, s.sz += dz;
    s.xx += dx * dx, s.xy += dx * dy, s.xz += dx * dz;
    s.yy += dy * dy, s.yz += dy * dz, s.zz += dz * dz;
  };
  for (int kr = -half; kr <= half; ++kr) {
    const Cell* row[kLanes];
    for (int l = 0; l < kLanes; ++l) row[l] = centre[l] + kr * row_step[l];
    if (kr != 0) {
      for (int kc = -half; kc <= half; ++kc) add(row, kc);
      continue;
    }
    for (int kc = -half; kc < 0; ++kc) add(row, kc);
    // The point itself, offset (0, 0, 0) where it is valid: it adds 1 to n and +0 to every
    // other sum, which leaves it unchanged (a sum of these terms is never -0, nor NaN), so
    // only n is counted. (n holds small integers: exact in any order.)
    const F4 ox = p.x - p.x, oy = p.y - p.y, oz = p.z - p.z;
    s.n += keep(one, ox * ox + oy * oy + oz * oz <= rr);
    for (int kc = 1; kc <= half; ++kc) add(row, kc);
  }
  return s;
}

}  // namespace

Normals EstimateNormalsOrganisedPointwise(const Scan& scan, const NormalParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  Expected<OrganisedSetup> setup = SetUpOrganised(scan, params);
  if (!setup.ok()) return Failed<Normals>(setup.status());
  const PaddedGrid& g = setup->grid;
  const float r2 = setup->r2;
  const int half_samples = setup->half_samples;
  Normals out = Empty(scan.size());
  out.organised_path = true;
  out.estimated = ForRowChunks(g.rows, params.threads, [&](int r) {
    size_t estimated = 0;
    const Eigen::Vector3f viewpoint = ViewpointOf(scan, static_cast<size_t>(r) * g.cols);
    for (int c = 0; c < g.cols; ++c) {
      const size_t g0 = g.At(r, c);
      const Cell p = g.cells[g0];
      if (std::isnan(p.x)) continue;
      const float sc = std::max(Spacing(g, r, c, 0, 1, r2), Spacing(g, r, c, 0, -1, r2));
      const float sr = std::max(Spacing(g, r, c, 1, 0, r2), Spacing(g, r, c, -1, 0, r2));
      const int step_c = StencilStep(sc, params), step_r = StencilStep(sr, params);
      Moments m;
      for (int dr = -half_samples * step_r; dr <= half_samples * step_r; dr += step_r) {
        const size_t row = g0 + static_cast<size_t>(static_cast<ptrdiff_t>(dr) * g.pcols);
        for (int dc = -half_samples * step_c; dc <= half_samples * step_c; dc += step_c) {
          const Cell& q = g.cells[row + static_cast<size_t>(static_cast<ptrdiff_t>(dc))];
          const float dx = q.x - p.x, dy = q.y - p.y, dz = q.z - p.z;
          const bool in = dx * dx + dy * dy + dz * dz <= r2;  // false for NaN
          m.AddMasked(in, dx, dy, dz);
        }
      }
      if (m.n < params.min_neighbours) continue;
      Eigen::Vector3f n;
      float curv;
      if (!m.Fit(n, curv)) continue;
      StoreFit(out, static_cast<size_t>(r) * g.cols + c, p, viewpoint, n, curv);
      ++estimated;
    }
    return estimated;
  });
  out.elapsed_ms = MsSince(t0);
  return out;
}

Normals EstimateNormalsOrganised(const Scan& scan, const NormalParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  Expected<OrganisedSetup> setup = SetUpOrganised(scan, params);
  if (!setup.ok()) return Failed<Normals>(setup.status());
  const PaddedGrid& g = setup->grid;
  const float r2 = setup->r2;
  const F4 r2v = F4{} + r2;
  const int half_samples = setup->half_samples;
  std::vector<ptrdiff_t> step_of_half(static_cast<size_t>(params.max_stencil_half) + 1);
  for (int h = 1; h <= params.max_stencil_half; ++h)
    step_of_half[static_cast<size_t>(h)] = std::max(1, h / half_samples);
  // Each point's slots are written in its row's task, NaN first: Empty()'s fill would be one
  // more pass over the 17 MB of results, on one thread. (Eigen leaves the normals
  // uninitialised here.)
  Normals out;
  out.status = {};
  out.normal.resize(scan.size());
  out.curvature.resize(scan.size());
  out.organised_path = true;
  // kLanes neighbouring points of a row at a time, everything side by side: the spacing, the
  // stencil sums (each lane at its own steps: they follow the neighbour distances, range
  // noise included, so neighbouring points often differ by one) and the eigen solve.
  out.estimated = ForRowChunks(g.rows, params.threads, [&](int r) {
    size_t estimated = 0;
    const size_t row_begin = static_cast<size_t>(r) * g.cols, row_end = row_begin + g.cols;
    std::fill(&out.normal[row_begin], &out.normal[0] + row_end, Eigen::Vector3f(kNaN, kNaN, kNaN));
    std::fill(&out.curvature[row_begin], &out.curvature[0] + row_end, kNaN);
    const Eigen::Vector3f viewpoint = ViewpointOf(scan, row_begin);
    FitBatch batch;
    auto fit_batch = [&] {
      batch.Pad();
      FitResult f;
      FitLanes(batch, f);
      size_t fitted = 0;
      for (int k = 0; k < batch.count; ++k) {
        Eigen::Vector3f n(f.nx[k], f.ny[k], f.nz[k]);
        float curv = f.curvature[k];
        if (!f.ok[k] && !batch.Lane(k).Fit(n, curv)) continue;
        StoreFit(out, batch.index[k], *batch.cell[k], viewpoint, n, curv);
        ++fitted;
      }
      batch.count = 0;
      return fitted;
    };
    for (int c0 = 0; c0 < g.cols; c0 += kLanes) {
      const Cell* p = &g.cells[g.At(r, c0)];
      bool live[kLanes], any = false;
      for (int l = 0; l < kLanes; ++l) {
        live[l] = c0 + l < g.cols && !std::isnan(p[l].x);
        any = any || live[l];
      }
      if (!any) continue;
      const Xyz4 centre = Transpose(p, p + 1, p + 2, p + 3);
      const ptrdiff_t row = g.pcols;
      const F4 sc0 = Spacing4(p, 1, centre, r2v), sc1 = Spacing4(p, -1, centre, r2v);
      const F4 sr0 = Spacing4(p, row, centre, r2v), sr1 = Spacing4(p, -row, centre, r2v);
      const F4 sc = sc0 < sc1 ? sc1 : sc0, sr = sr0 < sr1 ? sr1 : sr0;  // std::max
      // StencilStep() per lane, the quotients side by side, the division by half_samples
      // from a table.
      const D4 qc = params.radius_m / Wide(sc), qr = params.radius_m / Wide(sr);
      const Cell* centres[kLanes];
      ptrdiff_t row_step[kLanes], col_step[kLanes];
      for (int l = 0; l < kLanes; ++l) {
        centres[l] = p + l;
        // A dead lane (NaN point, or past the row's end) samples at step 1, inside the border.
        const int hc = live[l] && sc[l] > 0 ? HalfWidthOf(qc[l], params.max_stencil_half) : 1;
        const int hr = live[l] && sr[l] > 0 ? HalfWidthOf(qr[l], params.max_stencil_half) : 1;
        col_step[l] = step_of_half[static_cast<size_t>(hc)];
        row_step[l] = step_of_half[static_cast<size_t>(hr)] * row;
      }
      const Moments4 m = Sum4(centres, row_step, col_step, half_samples, centre, r2);
      for (int l = 0; l < kLanes; ++l) {
        if (!live[l] || m.n[l] < params.min_neighbours) continue;
        batch.Push(m, l, static_cast<size_t>(r) * g.cols + (c0 + l), p + l);
        if (batch.count == kFitLanes) estimated += fit_batch();
      }
    }
    if (batch.count > 0) estimated += fit_batch();
    return estimated;
  });
  out.elapsed_ms = MsSince(t0);
  return out;
}

}  // namespace stevedore
