#include "sim/realism_returns.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace stevedore::sim::internal {

namespace {

constexpr double kDeg = M_PI / 180.0;

std::mt19937_64 ProfileStream(uint64_t seed, RealismStream s, int k) {
  return std::mt19937_64(MixSeed(seed, StreamId(s, static_cast<uint64_t>(k))));
}

/// Moves the point of cell i to range r along its reported ray.
void PlaceAt(const SimParams& sim, Scan& scan, size_t i, double r) {
  const int cols = sim.lidar.beams;
  const ProfileGeometry g = Profile(sim.sweep, static_cast<int>(i / cols));
  const Eigen::Vector3d d_S = g.R_S_profile * BeamDirection(sim.lidar, static_cast<int>(i % cols));
  if (sim.lidar.range_quantum_m > 0)
    r = std::round(r / sim.lidar.range_quantum_m) * sim.lidar.range_quantum_m;
  const Eigen::Vector3d p = g.origin_S + r * d_S;
  (*scan.points)[i] = pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                    static_cast<float>(p.z()));
}

double MeasuredRange(const SimParams& sim, const Scan& scan, size_t i) {
  const ProfileGeometry g = Profile(sim.sweep, static_cast<int>(i / sim.lidar.beams));
  const pcl::PointXYZ& p = (*scan.points)[i];
  return (Eigen::Vector3d(p.x, p.y, p.z) - g.origin_S).norm();
}

}  // namespace

ProfileGeometry Profile(const SweepParams& sweep, int k) {
  ProfileGeometry g;
  const double f = sweep.profiles > 1 ? static_cast<double>(k) / (sweep.profiles - 1) : 0.0;
  g.value = sweep.start + f * (sweep.end - sweep.start);
  if (sweep.kind == SweepParams::Kind::kTilt)
    g.R_S_profile = Eigen::AngleAxisd(g.value * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
  else
    g.origin_S = Eigen::Vector3d(0, 0, g.value);
  return g;
}

ProfileGeometry TrueProfile(const SweepParams& sweep,
                            const SweepErrorParams& errors,
                            double profile_rate_hz,
                            uint64_t seed,
                            int k) {
  ProfileGeometry g = Profile(sweep, k);
  if (!errors.enabled || sweep.kind != SweepParams::Kind::kTilt) return g;
  std::mt19937_64 jitter_rng = ProfileStream(seed, RealismStream::kSweepJitter, k);
  const double jitter = errors.jitter_deg * std::normal_distribution<double>(0.0, 1.0)(jitter_rng);
  const double drift = errors.drift_deg_per_s * k / profile_rate_hz;
  const double phase = 2 * M_PI * HashUniform(seed, RealismStream::kSweepEncoder, 0);
  const double encoder =
      errors.encoder_error_deg * std::sin(2 * M_PI * g.value / errors.encoder_period_deg + phase);
  g.value += jitter + drift + encoder;
  g.R_S_profile = Eigen::AngleAxisd(g.value * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return g;
}

Eigen::Vector3d BeamDirection(const LidarParams& lidar, int beam) {
  const double theta = (lidar.first_beam_deg + beam * lidar.beam_step_deg) * kDeg;
  return {std::cos(theta), std::sin(theta), 0.0};
}

BeamRealism::BeamRealism(const RealismParams& realism,
                         const LidarParams& lidar,
                         uint64_t seed,
                         int k)
    : realism_(realism),
      lidar_(lidar),
      walk_rng_(ProfileStream(seed, RealismStream::kRangeWalk, k)),
      film_rng_(ProfileStream(seed, RealismStream::kFilmBeams, k)),
      dust_rng_(ProfileStream(seed, RealismStream::kDust, k)) {}

double BeamRealism::Apply(const Scene& scene,
                          const Eigen::Vector3d& origin_C,
                          const Eigen::Vector3d& dir_C,
                          RayHit& hit) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double surface_t =
      hit.kind == SurfaceKind::kNone ? std::numeric_limits<double>::infinity() : hit.t;
  if (realism_.film.enabled) {
    // The nearest film crossed before the surface returns this beam with its return fraction.
    const double draw = u01(film_rng_);
    for (const FilmSheet& film : scene.films) {
      if (std::abs(dir_C.x()) < 1e-12) continue;
      const double t = (film.x - origin_C.x()) / dir_C.x();
      if (t <= 0 || t >= surface_t || (hit.kind == SurfaceKind::kFilm && t >= hit.t)) continue;
      const Eigen::Vector3d p = origin_C + t * dir_C;
      if (p.y() < film.y_min || p.y() > film.y_max || p.z() < film.z_min || p.z() > film.z_max)
        continue;
      if (draw >= film.return_fraction) continue;
      hit.t = t;
      hit.kind = SurfaceKind::kFilm;
      hit.object_index = -1;
      hit.normal = -Eigen::Vector3d::UnitX();
      hit.reflectivity = film.reflectivity;
      hit.r = hit.g = hit.b = 210;
    }
  }
  if (realism_.dust.enabled) {
    const double draw = u01(dust_rng_), where = u01(dust_rng_);
    const double far =
        std::min(hit.kind == SurfaceKind::kNone ? lidar_.max_range_m : hit.t, lidar_.max_range_m);
    if (draw < realism_.dust.probability && far > lidar_.min_range_m) {
      hit.t = lidar_.min_range_m + where * (far - lidar_.min_range_m);
      hit.kind = SurfaceKind::kAirborne;
      hit.object_index = -1;
      hit.normal = -dir_C;
      hit.reflectivity = realism_.dust.reflectivity;
      hit.r = hit.g = hit.b = 128;
    }
  }
  if (!realism_.range_walk.enabled) return 0.0;
  const RangeWalkParams& w = realism_.range_walk;
  const double n = std::normal_distribution<double>(0.0, 1.0)(walk_rng_);
  if (hit.kind == SurfaceKind::kNone) return 0.0;
  const double dark = std::max(0.0, (w.reference_reflectivity - hit.reflectivity) /
                                        std::max(w.reference_reflectivity, 1e-9));
  return w.walk_m * (w.reference_reflectivity - hit.reflectivity) + w.dark_noise_m * dark * n;
}

void ApplyMultipath(const MultipathParams& params,
                    const SimParams& sim,
                    uint64_t seed,
                    Scan& scan,
                    std::vector<CellHit>& cells) {
  const int rows = sim.sweep.profiles, cols = sim.lidar.beams, w = params.window;
  auto usable = [&](size_t i) {
    return scan.status[i] == ReturnStatus::kValid && !cells[i].veil && !cells[i].spurious;
  };
  // A concave corner: the cell reads farther than the mean of its two neighbours at +-window,
  // which themselves are no depth jump apart.
  auto concave = [&](size_t a, size_t i, size_t b) {
    if (!usable(a) || !usable(b)) return false;
    const double ra = cells[a].surface_range, rb = cells[b].surface_range,
                 ri = cells[i].surface_range;
    const double excess = ri - (ra + rb) / 2;
    return excess > params.min_excess_m && excess < params.max_excess_m &&
           std::abs(ra - rb) < params.max_excess_m;
  };
  std::vector<size_t> corners;
  for (int k = 0; k < rows; ++k)
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(k) * cols + c;
      if (!usable(i)) continue;
      const bool along = c >= w && c + w < cols && concave(i - w, i, i + w);
      const bool across =
          k >= w && k + w < rows &&
          concave(i - static_cast<size_t>(w) * cols, i, i + static_cast<size_t>(w) * cols);
      if (!along && !across) continue;
      if (HashUniform(seed, RealismStream::kMultipath, 2 * i) >= params.probability) continue;
      corners.push_back(i);
    }
  for (size_t i : corners) {
    const double extra =
        params.extra_min_m + (params.extra_max_m - params.extra_min_m) *
                                 HashUniform(seed, RealismStream::kMultipath, 2 * i + 1);
    PlaceAt(sim, scan, i, MeasuredRange(sim, scan, i) + extra);
    cells[i].spurious = true;
  }
}

void ApplyMixedPixels(const MixedPixelParams& params,
                      const SimParams& sim,
                      uint64_t seed,
                      Scan& scan,
                      std::vector<CellHit>& cells) {
  const int rows = sim.sweep.profiles, cols = sim.lidar.beams;
  auto mix = [&](size_t a, size_t b, uint64_t key) {
    if (scan.status[a] != ReturnStatus::kValid || scan.status[b] != ReturnStatus::kValid) return;
    if (cells[a].veil || cells[b].veil || cells[a].spurious || cells[b].spurious) return;
    const double ra = cells[a].true_range, rb = cells[b].true_range;
    if (std::abs(ra - rb) < params.min_jump_m) return;
    if (HashUniform(seed, RealismStream::kMixedPixels, 2 * key) >= params.probability) return;
    const double w = 0.05 + 0.9 * HashUniform(seed, RealismStream::kMixedPixels, 2 * key + 1);
    const size_t far = ra > rb ? a : b, near = ra > rb ? b : a;
    PlaceAt(sim, scan, far,
            MeasuredRange(sim, scan, far) + w * (cells[near].true_range - cells[far].true_range));
    scan.intensity[far] = std::round(static_cast<float>(w) * scan.intensity[near] +
                                     static_cast<float>(1 - w) * scan.intensity[far]);
    cells[far].veil = true;
  };
  ForEachNeighbourPair(rows, cols, mix);
}

}  // namespace stevedore::sim::internal
