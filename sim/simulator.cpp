#include "sim/simulator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "sim/raycast.hpp"
#include "sim/realism_returns.hpp"

namespace stevedore::sim {

using internal::BeamDirection;
using internal::CellHit;
using internal::ForEachNeighbourPair;
using internal::Profile;
using internal::ProfileGeometry;

namespace {

constexpr double kDeg = M_PI / 180.0;

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

uint64_t Mix(uint64_t seed, uint64_t stream) {
  // SplitMix64 step: independent, reproducible streams per profile.
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

int PlaneId(int object_index, BoxFace face) {
  return 6 + 6 * object_index + static_cast<int>(face);
}

const char* FaceName(BoxFace f) {
  static const char* names[] = {"front", "back", "left", "right", "bottom", "top"};
  return names[static_cast<int>(f)];
}

}  // namespace

Status LidarParams::Validate() const {
  if (beams < 1 || beams > 100000)
    return OutOfRange("lidar.beams = " + std::to_string(beams) + ", must be in [1, 100000]");
  if (!(beam_step_deg > 0))
    return OutOfRange("lidar.beam_step_deg = " + std::to_string(beam_step_deg) + ", must be > 0");
  if (!(min_range_m >= 0 && max_range_m > min_range_m))
    return OutOfRange("lidar.max_range_m must be > lidar.min_range_m >= 0");
  if (!(range_noise_m >= 0)) return OutOfRange("lidar.range_noise_m must be >= 0");
  if (!(range_quantum_m >= 0)) return OutOfRange("lidar.range_quantum_m must be >= 0");
  if (!(profile_rate_hz > 0)) return OutOfRange("lidar.profile_rate_hz must be > 0");
  if (!(veil_probability >= 0 && veil_probability <= 1))
    return OutOfRange("lidar.veil_probability = " + std::to_string(veil_probability) +
                      ", must be in [0, 1]");
  return {};
}

Status SweepParams::Validate() const {
  if (profiles < 1 || profiles > 100000)
    return OutOfRange("sweep.profiles = " + std::to_string(profiles) + ", must be in [1, 100000]");
  if (kind == Kind::kTilt && (std::abs(start) > 89 || std::abs(end) > 89))
    return OutOfRange("sweep tilt must stay within +-89 deg");
  if (!(encoder_ticks_per_unit > 0)) return OutOfRange("sweep.encoder_ticks_per_unit must be > 0");
  return {};
}

Status SimParams::Validate() const {
  if (Status s = lidar.Validate(); !s.ok()) return s;
  if (Status s = sweep.Validate(); !s.ok()) return s;
  if (Status s = realism.Validate(); !s.ok()) return s;
  if (threads < 0) return OutOfRange("threads = " + std::to_string(threads) + ", must be >= 0");
  if (!(colour_noise >= 0 && colour_noise <= 64))
    return OutOfRange("colour_noise = " + std::to_string(colour_noise) + ", must be in [0, 64]");
  if (!(colour_shading >= 0 && colour_shading <= 1))
    return OutOfRange("colour_shading = " + std::to_string(colour_shading) + ", must be in [0, 1]");
  return {};
}

SimParams ParamsForPreset(const ScenePreset& preset) {
  SimParams p;
  p.sweep.start = preset.sensor.sweep_start_deg;
  p.sweep.end = preset.sensor.sweep_end_deg;
  p.realism = preset.realism;
  return p;
}

Expected<SimResult> Simulate(const Scene& scene, const SimParams& params, uint64_t seed) {
  if (Status s = params.Validate(); !s.ok()) return s;
  const auto t_cast = std::chrono::steady_clock::now();
  const LidarParams& lidar = params.lidar;
  const int rows = params.sweep.profiles, cols = lidar.beams;
  const size_t n = static_cast<size_t>(rows) * cols;

  SimResult result;
  Scan& scan = result.scan;
  scan = Scan::Organised(rows, cols);
  scan.intensity.assign(n, 0.0f);
  if (params.colour) scan.rgb.assign(n, Rgb{});
  scan.profiles.resize(static_cast<size_t>(rows));
  std::vector<CellHit> cells(n);

  const SceneCaster caster(scene);
  const RealismParams& realism = params.realism;
  const bool realism_on = realism.AnyEnabled() || !scene.films.empty();
  const Eigen::Isometry3d& T_CS = scene.T_container_sensor;
  const Eigen::Matrix3d R_CS = T_CS.linear();

  auto cast_rows = [&](int first, int step) {
    for (int k = first; k < rows; k += step) {
      // g: the reported geometry (ProfileInfo, point placement); gt: the rays' true geometry,
      // different only with sweep errors.
      const ProfileGeometry g = Profile(params.sweep, k);
      const ProfileGeometry gt =
          realism.sweep.enabled
              ? internal::TrueProfile(params.sweep, realism.sweep, lidar.profile_rate_hz, seed, k)
              : g;
      const Eigen::Vector3d origin_C = T_CS * gt.origin_S;
      const Eigen::Vector3d plane_normal_C = R_CS * gt.R_S_profile * Eigen::Vector3d::UnitZ();
      const std::vector<int> candidates = caster.ObjectsNearPlane(origin_C, plane_normal_C);
      std::mt19937_64 rng(Mix(seed, static_cast<uint64_t>(k)));
      std::normal_distribution<double> range_noise(0.0, lidar.range_noise_m);
      std::normal_distribution<double> rssi_noise(0.0, lidar.rssi_noise);
      // Colour noise has its own stream (profile k + 2^32), so colour settings leave the
      // range and RSSI draws of a seed as they were.
      std::mt19937_64 colour_rng(Mix(seed, (uint64_t{1} << 32) + static_cast<uint64_t>(k)));
      std::normal_distribution<double> colour_noise(0.0, 1.0);
      internal::BeamRealism beam_realism(realism, lidar, seed, k);

      ProfileInfo& info = scan.profiles[static_cast<size_t>(k)];
      info.device_time_us = static_cast<int64_t>(std::llround(k * 1e6 / lidar.profile_rate_hz));
      info.encoder_ticks =
          static_cast<int64_t>(std::llround(g.value * params.sweep.encoder_ticks_per_unit));
      if (params.sweep.kind == SweepParams::Kind::kTilt)
        info.sweep_angle_rad = g.value * kDeg;
      else
        info.sweep_position_m = g.value;

      for (int c = 0; c < cols; ++c) {
        const size_t i = static_cast<size_t>(k) * cols + c;
        const Eigen::Vector3d d_S = g.R_S_profile * BeamDirection(lidar, c);
        const Eigen::Vector3d d_S_ray =
            realism.sweep.enabled ? Eigen::Vector3d(gt.R_S_profile * BeamDirection(lidar, c)) : d_S;
        RayHit hit = caster.Cast(origin_C, R_CS * d_S_ray, candidates);
        const double walk =
            realism_on ? beam_realism.Apply(scene, origin_C, R_CS * d_S_ray, hit) : 0.0;
        // Noise is drawn for every beam so that the stream does not depend on the scene.
        const double noise = lidar.range_noise_m > 0 ? range_noise(rng) : 0.0;
        const double rssi_n = lidar.rssi_noise > 0 ? rssi_noise(rng) : 0.0;
        double colour_n[3] = {0, 0, 0};
        if (params.colour)
          for (double& v : colour_n) v = params.colour_noise * colour_noise(colour_rng);
        if (hit.kind == SurfaceKind::kNone) continue;  // stays kNoEcho
        double r = hit.t + noise;
        r += walk;  // 0 without realism: the range is unchanged
        if (lidar.range_quantum_m > 0)
          r = std::round(r / lidar.range_quantum_m) * lidar.range_quantum_m;
        if (r < lidar.min_range_m || r > lidar.max_range_m) {
          scan.status[i] = ReturnStatus::kOutOfRange;
          continue;
        }
        const Eigen::Vector3d p = g.origin_S + r * d_S;
        (*scan.points)[i] = pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                          static_cast<float>(p.z()));
        scan.status[i] = ReturnStatus::kValid;
        const double cos_i = std::abs(hit.normal.dot(R_CS * d_S_ray));
        const double rssi =
            lidar.rssi_gain * hit.reflectivity * (0.3 + 0.7 * cos_i) * (2.5 / r) * (2.5 / r) +
            rssi_n;
        scan.intensity[i] = static_cast<float>(std::clamp(std::round(rssi), 1.0, 65534.0));
        if (params.colour) {
          const double shade = 1.0 - params.colour_shading * (1.0 - cos_i);
          auto channel = [&](uint8_t albedo, double noise_counts) {
            return static_cast<uint8_t>(
                std::clamp(std::round(albedo * shade + noise_counts), 0.0, 255.0));
          };
          scan.rgb[i] = {channel(hit.r, colour_n[0]), channel(hit.g, colour_n[1]),
                         channel(hit.b, colour_n[2])};
        }
        const bool spurious = hit.kind == SurfaceKind::kFilm || hit.kind == SurfaceKind::kAirborne;
        cells[i] = {static_cast<float>(r),
                    hit.object_index,
                    static_cast<uint8_t>(hit.kind),
                    static_cast<uint8_t>(hit.face),
                    false,
                    spurious,
                    static_cast<float>(hit.t)};
      }
    }
  };
  const int threads = params.threads > 0
                          ? params.threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  {
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(cast_rows, t, threads);
    cast_rows(0, threads);
    for (auto& th : pool) th.join();
  }

  // Mixed pixels ("veil points"): a beam whose footprint straddles a depth jump returns a range
  // between the two surfaces. Modelled on the farther cell of each neighbouring pair (along the
  // profile, then across profiles) whose ranges differ by more than veil_min_jump_m.
  {
    std::mt19937_64 rng(Mix(seed, 0xFFFFFFFFull));
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    auto mix = [&](size_t a, size_t b) {
      if (scan.status[a] != ReturnStatus::kValid || scan.status[b] != ReturnStatus::kValid) return;
      if (cells[a].veil || cells[b].veil) return;
      const double ra = cells[a].true_range, rb = cells[b].true_range;
      if (std::abs(ra - rb) < lidar.veil_min_jump_m) return;
      const double draw = u01(rng), w = 0.15 + 0.7 * u01(rng);
      if (draw >= lidar.veil_probability) return;
      const size_t far = ra > rb ? a : b, near = ra > rb ? b : a;
      const int fr = static_cast<int>(far / cols), fc = static_cast<int>(far % cols);
      const ProfileGeometry g = Profile(params.sweep, fr);
      const Eigen::Vector3d d_S = g.R_S_profile * BeamDirection(lidar, fc);
      const Eigen::Vector3d p_far((*scan.points)[far].x, (*scan.points)[far].y,
                                  (*scan.points)[far].z);
      const double r_far = (p_far - g.origin_S).norm();
      double r = r_far + w * (cells[near].true_range - cells[far].true_range);
      if (lidar.range_quantum_m > 0)
        r = std::round(r / lidar.range_quantum_m) * lidar.range_quantum_m;
      const Eigen::Vector3d p = g.origin_S + r * d_S;
      (*scan.points)[far] = pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                          static_cast<float>(p.z()));
      scan.intensity[far] = std::round(static_cast<float>(w) * scan.intensity[near] +
                                       static_cast<float>(1 - w) * scan.intensity[far]);
      cells[far].veil = true;
    };
    ForEachNeighbourPair(rows, cols, [&](size_t a, size_t b, size_t) { mix(a, b); });
  }
  if (realism.multipath.enabled)
    internal::ApplyMultipath(realism.multipath, params, seed, scan, cells);
  if (realism.mixed_pixels.enabled)
    internal::ApplyMixedPixels(realism.mixed_pixels, params, seed, scan, cells);
  result.cast_ms = MsSince(t_cast);

  // Ground truth.
  const auto t_truth = std::chrono::steady_clock::now();
  GroundTruth& truth = result.truth;
  truth.T_container_sensor = T_CS;
  truth.instance_label.assign(n, 0);
  truth.plane_label.assign(n, 0);
  const Eigen::Isometry3d T_SC = T_CS.inverse();

  // Planes: container surfaces 1..5, then six faces per object.
  struct ContainerPlane {
    const char* kind;
    Eigen::Vector3d n;
    Eigen::Vector3d p;
  };
  const Container& cont = scene.container;
  const ContainerPlane container_planes[] = {
      {"floor", Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()},
      {"left_wall", -Eigen::Vector3d::UnitY(), {0, cont.width / 2, 0}},
      {"right_wall", Eigen::Vector3d::UnitY(), {0, -cont.width / 2, 0}},
      {"roof", -Eigen::Vector3d::UnitZ(), {0, 0, cont.height}},
      {"back_wall", -Eigen::Vector3d::UnitX(), {cont.length, 0, 0}},
  };
  for (int j = 0; j < 5; ++j) {
    PlaneTruth pt;
    pt.id = j + 1;
    pt.kind = container_planes[j].kind;
    pt.normal = T_SC.linear() * container_planes[j].n;
    pt.d = -pt.normal.dot(T_SC * container_planes[j].p);
    truth.planes.push_back(pt);
  }
  for (size_t oi = 0; oi < scene.objects.size(); ++oi) {
    const SceneObject& o = scene.objects[oi];
    if (o.kind != SceneObject::Kind::kBox) continue;
    const Eigen::Isometry3d T_SB = T_SC * o.T_container_object;
    const Eigen::Vector3d h = o.size / 2;
    const Eigen::Vector3d normals[6] = {-Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitX(),
                                        Eigen::Vector3d::UnitY(),  -Eigen::Vector3d::UnitY(),
                                        -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ()};
    for (int f = 0; f < 6; ++f) {
      PlaneTruth pt;
      pt.id = PlaneId(static_cast<int>(oi), static_cast<BoxFace>(f));
      pt.kind = "box_face";
      pt.box_id = o.id;
      pt.face = FaceName(static_cast<BoxFace>(f));
      pt.normal = T_SB.linear() * normals[f];
      const Eigen::Vector3d on_face = normals[f].cwiseProduct(h);
      pt.d = -pt.normal.dot(T_SB * on_face);
      truth.planes.push_back(pt);
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (scan.status[i] != ReturnStatus::kValid || cells[i].veil || cells[i].spurious) continue;
    const auto kind = static_cast<SurfaceKind>(cells[i].kind);
    if (kind == SurfaceKind::kObject) {
      const SceneObject& o = scene.objects[static_cast<size_t>(cells[i].object)];
      if (o.kind != SceneObject::Kind::kBox) continue;
      truth.instance_label[i] = static_cast<uint32_t>(o.id);
      truth.plane_label[i] =
          static_cast<uint32_t>(PlaneId(cells[i].object, static_cast<BoxFace>(cells[i].face)));
    } else {
      truth.plane_label[i] = static_cast<uint32_t>(cells[i].kind);  // kFloor = 1 ... kBackWall = 5
    }
  }
  {
    std::vector<int> plane_count(6 + 6 * scene.objects.size() + 1, 0);
    for (uint32_t l : truth.plane_label) plane_count[l]++;
    for (auto& pt : truth.planes) pt.num_points = plane_count[static_cast<size_t>(pt.id)];
  }

  // Boxes: pose, faces and what the sensor can see of the front face.
  std::vector<int> box_points(scene.objects.size() + 2, 0);
  for (uint32_t l : truth.instance_label) box_points[l]++;
  const double first_beam = lidar.first_beam_deg,
               last_beam = lidar.first_beam_deg + (cols - 1) * lidar.beam_step_deg;
  const double sweep_lo = std::min(params.sweep.start, params.sweep.end);
  const double sweep_hi = std::max(params.sweep.start, params.sweep.end);
  for (size_t oi = 0; oi < scene.objects.size(); ++oi) {
    const SceneObject& o = scene.objects[oi];
    BoxTruth bt;
    bt.id = o.id;
    bt.kind = o.kind == SceneObject::Kind::kBox ? "box" : "sack";
    bt.layer = o.layer, bt.column = o.column, bt.row = o.row;
    bt.T_sensor_box = T_SC * o.T_container_object;
    bt.depth = o.size.x(), bt.width = o.size.y(), bt.height = o.size.z();
    bt.edge_radius = o.edge_radius, bt.front_bulge = o.front_bulge;
    const Eigen::Matrix3d R = bt.T_sensor_box.linear();
    const Eigen::Vector3d h = o.size / 2;
    auto face_rect = [&](double u0, double u1, double v0, double v1) {
      // u along box y (left), v along box z (up); x_axis points right = -y.
      FaceRect fr;
      fr.normal = -R.col(0);
      fr.x_axis = -R.col(1);
      fr.y_axis = R.col(2);
      fr.center = bt.T_sensor_box * Eigen::Vector3d(-h.x(), (u0 + u1) / 2, (v0 + v1) / 2);
      fr.width = u1 - u0;
      fr.height = v1 - v0;
      return fr;
    };
    bt.face = face_rect(-h.y(), h.y(), -h.z(), h.z());
    bt.num_points = o.kind == SceneObject::Kind::kBox ? box_points[static_cast<size_t>(o.id)] : 0;

    // Sample the front face every ~1 cm and ask whether a beam could see each sample.
    const int nu = std::max(8, static_cast<int>(std::ceil(o.size.y() / 0.01)));
    const int nv = std::max(8, static_cast<int>(std::ceil(o.size.z() / 0.01)));
    const double du = o.size.y() / nu, dv = o.size.z() / nv;
    int seen = 0;
    double u_lo = 1e9, u_hi = -1e9, v_lo = 1e9, v_hi = -1e9;
    for (int a = 0; a < nu; ++a)
      for (int b = 0; b < nv; ++b) {
        const double u = -h.y() + (a + 0.5) * du, v = -h.z() + (b + 0.5) * dv;
        const Eigen::Vector3d q =
            o.relief.active ? caster.FrontSurfacePoint(static_cast<int>(oi), u, v)
                            : Eigen::Vector3d(-h.x() - FrontBulge(u, v, h, o.front_bulge), u, v);
        const Eigen::Vector3d p_S = T_SC * (o.T_container_object * q);
        Eigen::Vector3d origin_S = Eigen::Vector3d::Zero();
        Eigen::Vector3d local = p_S;
        if (params.sweep.kind == SweepParams::Kind::kTilt) {
          const double phi = std::atan2(-p_S.z(), p_S.x()) / kDeg;
          if (phi < sweep_lo || phi > sweep_hi) continue;
          local = Eigen::AngleAxisd(-phi * kDeg, Eigen::Vector3d::UnitY()) * p_S;
        } else {
          if (p_S.z() < sweep_lo || p_S.z() > sweep_hi) continue;
          origin_S = Eigen::Vector3d(0, 0, p_S.z());
          local = p_S - origin_S;
        }
        const double theta = std::atan2(local.y(), local.x()) / kDeg;
        if (theta < first_beam || theta > last_beam) continue;
        const double dist = (p_S - origin_S).norm();
        if (dist < lidar.min_range_m || dist > lidar.max_range_m) continue;
        const Eigen::Vector3d origin_C = T_CS * origin_S;
        const Eigen::Vector3d dir_C = (T_CS * p_S - origin_C).normalized();
        const RayHit hit = caster.Cast(origin_C, dir_C, caster.AllObjects());
        if (hit.kind != SurfaceKind::kObject || hit.object_index != static_cast<int>(oi) ||
            std::abs(hit.t - dist) > 0.003)
          continue;
        ++seen;
        u_lo = std::min(u_lo, u - du / 2), u_hi = std::max(u_hi, u + du / 2);
        v_lo = std::min(v_lo, v - dv / 2), v_hi = std::max(v_hi, v + dv / 2);
      }
    bt.visible_fraction = static_cast<double>(seen) / (nu * nv);
    if (seen > 0)
      bt.visible = face_rect(u_lo, u_hi, v_lo, v_hi);
    else
      bt.visible = face_rect(0, 0, 0, 0);
    truth.boxes.push_back(bt);
  }
  result.truth_ms = MsSince(t_truth);
  if (Status s = scan.Validate(); !s.ok()) return s;
  return result;
}

}  // namespace stevedore::sim
