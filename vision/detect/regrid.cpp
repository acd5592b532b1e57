#include "vision/detect/regrid.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"

namespace stevedore {

Status RegridParams::Validate() const { return CheckParams(RegridParamTable(), *this, "regrid."); }

namespace {

enum class Sweep { kTilt, kLinear };

/// The scan angle of a point under a sweep model [rad].
double ScanAngle(const pcl::PointXYZ& p, Sweep sweep) {
  return sweep == Sweep::kTilt ? std::atan2(p.y, std::hypot(p.x, p.z)) : std::atan2(p.y, p.x);
}

/// The sweep coordinate of a point: tilt angle [rad] or linear position [m].
double SweepCoordinate(const pcl::PointXYZ& p, Sweep sweep) {
  return sweep == Sweep::kTilt ? std::atan2(-p.z, p.x) : p.z;
}

/// The beam lattice of a model measured on `sample`: its phase (in steps, the circular mean of
/// theta / step) and the share of the sample within max_offset steps of a beam.
struct Lattice {
  double phase = 0;
  double on = 0;
};

Lattice FitLattice(const Scan& scan,
                   const std::vector<size_t>& sample,
                   Sweep sweep,
                   double step,
                   double max_offset) {
  double s = 0, c = 0;
  std::vector<double> u(sample.size());
  for (size_t j = 0; j < sample.size(); ++j) {
    u[j] = ScanAngle((*scan.points)[sample[j]], sweep) / step;
    s += std::sin(2 * M_PI * u[j]);
    c += std::cos(2 * M_PI * u[j]);
  }
  Lattice l;
  l.phase = std::atan2(s, c) / (2 * M_PI);
  size_t on = 0;
  for (double v : u) on += std::abs(v - l.phase - std::round(v - l.phase)) <= max_offset;
  l.on = sample.empty() ? 0.0 : static_cast<double>(on) / static_cast<double>(sample.size());
  return l;
}

/// Where a valid point goes: its beam index on the lattice (INT_MIN: off it) and its sweep
/// coordinate.
struct Placed {
  int beam = std::numeric_limits<int>::min();
  double sweep = 0;
};

}  // namespace

RegridResult RegridScan(const Scan& scan, const RegridParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  RegridResult out;
  auto done = [&](std::string reason) {
    out.reason = std::move(reason);
    out.elapsed_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return std::move(out);
  };
  if (out.status = params.Validate(); !out.status.ok()) return done("bad parameters");
  if (!params.enabled) return done("disabled");
  if (scan.IsOrganised()) return done("the scan is organised");
  std::vector<size_t> valid;
  valid.reserve(scan.size());
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) valid.push_back(i);
  if (valid.size() < 2) return done("fewer than two valid points");

  // The model: the one that puts more of an even sample on its beam lattice.
  const double step = params.beam_step_deg * M_PI / 180.0;
  std::vector<size_t> sample;
  const size_t stride = std::max<size_t>(1, valid.size() / 20000);
  for (size_t j = 0; j < valid.size(); j += stride) sample.push_back(valid[j]);
  const Lattice tilt = FitLattice(scan, sample, Sweep::kTilt, step, params.max_beam_offset);
  const Lattice linear = FitLattice(scan, sample, Sweep::kLinear, step, params.max_beam_offset);
  const Sweep sweep = tilt.on >= linear.on ? Sweep::kTilt : Sweep::kLinear;
  const Lattice& lattice = sweep == Sweep::kTilt ? tilt : linear;
  char buf[160];
  if (lattice.on < params.min_on_lattice) {
    std::snprintf(buf, sizeof buf,
                  "%.1f %% of the points on a beam lattice of %.4f deg (tilt %.1f %%, linear "
                  "%.1f %%): not one line-lidar sweep in the sensor frame",
                  100 * lattice.on, params.beam_step_deg, 100 * tilt.on, 100 * linear.on);
    return done(buf);
  }

  // Every valid point: its beam and sweep coordinate.
  std::vector<Placed> placed(valid.size());
  ParallelBlocks(valid.size(), 0, [&](size_t lo, size_t hi) {
    for (size_t j = lo; j < hi; ++j) {
      const pcl::PointXYZ& p = (*scan.points)[valid[j]];
      const double u = ScanAngle(p, sweep) / step - lattice.phase;
      const double k = std::round(u);
      if (std::abs(u - k) <= params.max_beam_offset && std::abs(k) < 1e6)
        placed[j].beam = static_cast<int>(k);
      placed[j].sweep = SweepCoordinate(p, sweep);
    }
  });
  int beam_lo = std::numeric_limits<int>::max(), beam_hi = std::numeric_limits<int>::min();
  double sweep_lo = std::numeric_limits<double>::infinity(), sweep_hi = -sweep_lo;
  size_t on = 0;
  for (const Placed& p : placed) {
    if (p.beam == std::numeric_limits<int>::min()) continue;
    ++on;
    beam_lo = std::min(beam_lo, p.beam), beam_hi = std::max(beam_hi, p.beam);
    sweep_lo = std::min(sweep_lo, p.sweep), sweep_hi = std::max(sweep_hi, p.sweep);
  }
  out.on_lattice = static_cast<double>(on) / static_cast<double>(valid.size());
  if (out.on_lattice < params.min_on_lattice || on == 0) {
    std::snprintf(buf, sizeof buf, "%.1f %% of the points on the beam lattice",
                  100 * out.on_lattice);
    return done(buf);
  }
  if (beam_hi - beam_lo + 1 > params.max_beams) {
    std::snprintf(buf, sizeof buf, "%d beams on the lattice: more than regrid.max_beams = %d",
                  beam_hi - beam_lo + 1, params.max_beams);
    return done(buf);
  }

  // Profiles: a bucket of profile_tolerance per sweep coordinate; a run of occupied buckets is
  // one profile (its points agree to float rounding), an empty bucket separates two.
  const double tol = params.profile_tolerance;
  const double span = (sweep_hi - sweep_lo) / tol;
  if (!(span < 2e7)) {
    std::snprintf(buf, sizeof buf, "the sweep coordinate spans %.3g x regrid.profile_tolerance",
                  span);
    return done(buf);
  }
  const size_t buckets = static_cast<size_t>(span) + 1;
  auto bucket_of = [&](double v) {
    return std::min(buckets - 1, static_cast<size_t>((v - sweep_lo) / tol));
  };
  std::vector<int32_t> profile_of(buckets, 0);  // first count, then profile index + 1
  for (const Placed& p : placed)
    if (p.beam != std::numeric_limits<int>::min()) profile_of[bucket_of(p.sweep)] = 1;
  int profiles = 0;
  for (size_t b = 0; b < buckets; ++b)
    if (profile_of[b]) {
      if (b == 0 || !profile_of[b - 1]) ++profiles;
      profile_of[b] = profiles;
    }
  // Each profile's coordinate: the mean of its points.
  std::vector<double> centre(static_cast<size_t>(profiles), 0.0);
  std::vector<size_t> count(static_cast<size_t>(profiles), 0);
  for (const Placed& p : placed)
    if (p.beam != std::numeric_limits<int>::min()) {
      const size_t k = static_cast<size_t>(profile_of[bucket_of(p.sweep)] - 1);
      centre[k] += p.sweep, ++count[k];
    }
  for (size_t k = 0; k < centre.size(); ++k) centre[k] /= static_cast<double>(count[k]);

  // The sweep step is the median gap between profiles. A gap of n steps is n - 1 profiles
  // without a valid point (rows of NaN, as the organised scan has them); a gap much smaller
  // than a step means the coordinates do not fall into profiles (rounded coordinates, several
  // sweeps in one cloud).
  std::vector<int> row_of(static_cast<size_t>(profiles), 0);
  int rows = profiles;
  if (profiles >= 3) {
    std::vector<double> gaps(static_cast<size_t>(profiles - 1));
    for (size_t k = 0; k + 1 < centre.size(); ++k) gaps[k] = centre[k + 1] - centre[k];
    std::vector<double> sorted = gaps;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double smallest = *std::min_element(gaps.begin(), gaps.end());
    if (smallest < 0.3 * median) {
      std::snprintf(buf, sizeof buf,
                    "profiles %.3g apart where the sweep step is %.3g: the sweep coordinates "
                    "do not fall into profiles",
                    smallest, median);
      return done(buf);
    }
    rows = 1;
    for (size_t k = 0; k + 1 < centre.size(); ++k) {
      const int skipped = std::max(0, static_cast<int>(std::lround(gaps[k] / median)) - 1);
      if (rows + skipped >= params.max_profiles) {  // refused below
        rows = params.max_profiles + 1;
        break;
      }
      out.empty_profiles += skipped;
      rows += skipped;
      row_of[k + 1] = rows++;
    }
  }
  if (rows > params.max_profiles) {
    std::snprintf(buf, sizeof buf, "%d profiles or more: more than regrid.max_profiles = %d", rows,
                  params.max_profiles);
    return done(buf);
  }

  // The grid. A cell that two points claim keeps the nearer (a return in front of another
  // along one ray), independently of the input order.
  const int cols = beam_hi - beam_lo + 1;
  const size_t cells = static_cast<size_t>(rows) * static_cast<size_t>(cols);
  std::vector<uint32_t> source(cells, RegridResult::kNoSource);
  std::vector<float> range(cells, std::numeric_limits<float>::infinity());
  size_t collisions = 0;
  for (size_t j = 0; j < placed.size(); ++j) {
    const Placed& p = placed[j];
    if (p.beam == std::numeric_limits<int>::min()) continue;
    const int row = row_of[static_cast<size_t>(profile_of[bucket_of(p.sweep)] - 1)];
    const size_t cell = static_cast<size_t>(row) * cols + static_cast<size_t>(p.beam - beam_lo);
    const size_t i = valid[j];
    const float r = (*scan.points)[i].getVector3fMap().squaredNorm();
    if (source[cell] != RegridResult::kNoSource) {
      ++collisions;
      if (r > range[cell] || (r == range[cell] && i > source[cell])) continue;
    }
    source[cell] = static_cast<uint32_t>(i);
    range[cell] = r;
  }
  if (static_cast<double>(collisions) > params.max_collisions * static_cast<double>(on)) {
    std::snprintf(buf, sizeof buf,
                  "%zu points find their grid cell taken: not a single sweep (at most %.1f %%)",
                  collisions, 100 * params.max_collisions);
    return done(buf);
  }

  Scan grid = Scan::Organised(rows, cols);
  grid.frame_id = scan.frame_id;
  if (scan.HasIntensity()) grid.intensity.assign(cells, 0.0f);
  if (scan.HasRgb()) grid.rgb.assign(cells, Rgb{});
  if (scan.HasLabel()) grid.label.assign(cells, 0);
  size_t kept = 0;
  for (size_t cell = 0; cell < cells; ++cell) {
    const uint32_t i = source[cell];
    if (i == RegridResult::kNoSource) continue;
    ++kept;
    (*grid.points)[cell] = (*scan.points)[i];
    grid.status[cell] = ReturnStatus::kValid;
    if (scan.HasIntensity()) grid.intensity[cell] = scan.intensity[i];
    if (scan.HasRgb()) grid.rgb[cell] = scan.rgb[i];
    if (scan.HasLabel()) grid.label[cell] = scan.label[i];
  }
  // Each row's sweep coordinate; an inserted row's between its neighbours.
  grid.profiles.assign(static_cast<size_t>(rows), ProfileInfo{});
  std::vector<double> coordinate(static_cast<size_t>(rows),
                                 std::numeric_limits<double>::quiet_NaN());
  for (size_t k = 0; k < centre.size(); ++k) coordinate[static_cast<size_t>(row_of[k])] = centre[k];
  for (int r = 0, prev = 0; r < rows; ++r) {
    if (std::isnan(coordinate[static_cast<size_t>(r)])) continue;
    for (int m = prev + 1; m < r; ++m)
      coordinate[static_cast<size_t>(m)] =
          coordinate[static_cast<size_t>(prev)] +
          (coordinate[static_cast<size_t>(r)] - coordinate[static_cast<size_t>(prev)]) *
              (m - prev) / (r - prev);
    prev = r;
  }
  for (int r = 0; r < rows; ++r) {
    ProfileInfo& info = grid.profiles[static_cast<size_t>(r)];
    (sweep == Sweep::kTilt ? info.sweep_angle_rad : info.sweep_position_m) =
        coordinate[static_cast<size_t>(r)];
  }
  out.applied = true;
  out.sweep = sweep == Sweep::kTilt ? "tilt" : "linear";
  out.dropped = valid.size() - kept;
  out.rows = rows, out.cols = cols;
  out.scan = std::move(grid);
  out.source = std::move(source);
  return done("");
}

}  // namespace stevedore
