// stevedore eval: detection scored against the simulator's exact ground truth.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <sstream>
#include <vector>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "apps/stevedore/detect_common.hpp"
#include "sim/ground_truth.hpp"
#include "sim/output.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/box_eval.hpp"
#include "vision/detect/detect.hpp"
#include "vision/detect/detect_params.hpp"
#if STEVEDORE_WITH_SEGMENTERS
#include "vision/segmenters/registry.hpp"
#else
#include "apps/stevedore/segmenters_exec.hpp"
#endif

namespace stevedore::cli {

#if STEVEDORE_WITH_SEGMENTERS
/// A plane segmenter's segments as face rectangles, for the comparison of [Thesis] 5.2 (direct
/// segment growing against the watershed): each segment facing the pile (within 45 deg)
/// becomes the rectangle of its outline along the pile's axes.
std::vector<FaceRectangle> SegmentFaces(const PlaneSegmentation& seg,
                                        const Eigen::Isometry3d& T_sensor_pile) {
  std::vector<FaceRectangle> out;
  const Eigen::Vector3d px = T_sensor_pile.linear().col(0), pn = T_sensor_pile.linear().col(2);
  for (const PlaneSegment& s : seg.segments) {
    Eigen::Vector3d n = s.plane.normal;
    if (n.dot(pn) < 0) n = -n;
    if (n.dot(pn) < std::cos(45 * M_PI / 180) || s.hull.size() < 3) continue;
    const Eigen::Vector3d x = (px - px.dot(n) * n).normalized(), y = n.cross(x);
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (const Eigen::Vector3d& h : s.hull) {
      x0 = std::min(x0, (h - s.centroid).dot(x)), x1 = std::max(x1, (h - s.centroid).dot(x));
      y0 = std::min(y0, (h - s.centroid).dot(y)), y1 = std::max(y1, (h - s.centroid).dot(y));
    }
    out.push_back(
        {s.centroid + 0.5 * (x0 + x1) * x + 0.5 * (y0 + y1) * y, n, x, y, x1 - x0, y1 - y0});
  }
  return out;
}

#endif

namespace {

/// Pose errors of the correctly detected boxes (IoU >= iou_strict with a required reference),
/// for the refined pose (the box fields) and the unrefined first estimate (first_*).
struct PoseErrors {
  std::vector<double> center_mm[2], normal_deg[2], in_plane_deg[2], size_mm[2];
  // Depth (refined boxes): signed error of a measured depth (top/side face) [mm], and of
  // the lower bound (depth_min_m) of every box that has one.
  std::vector<double> depth_top_mm, depth_side_mm, bound_mm;
  void Add(const PoseErrors& o) {
    depth_top_mm.insert(depth_top_mm.end(), o.depth_top_mm.begin(), o.depth_top_mm.end());
    depth_side_mm.insert(depth_side_mm.end(), o.depth_side_mm.begin(), o.depth_side_mm.end());
    bound_mm.insert(bound_mm.end(), o.bound_mm.begin(), o.bound_mm.end());
    for (int k = 0; k < 2; ++k) {
      center_mm[k].insert(center_mm[k].end(), o.center_mm[k].begin(), o.center_mm[k].end());
      normal_deg[k].insert(normal_deg[k].end(), o.normal_deg[k].begin(), o.normal_deg[k].end());
      in_plane_deg[k].insert(in_plane_deg[k].end(), o.in_plane_deg[k].begin(),
                             o.in_plane_deg[k].end());
      size_mm[k].insert(size_mm[k].end(), o.size_mm[k].begin(), o.size_mm[k].end());
    }
  }
};

/// Why a scan scored below 1: the required boxes no detection covers at IoU >= iou and the
/// detections that cover no box at IoU >= iou, each with its best partner, in the pile frame
/// (u to the right, v up, metres).
void Explain(const std::vector<FaceRectangle>& faces,
             const std::vector<ReferenceBox>& refs,
             const Eigen::Isometry3d& T,
             double iou) {
  const Eigen::Isometry3d T_pile_sensor = T.inverse();
  auto where = [&](const FaceRectangle& f) {
    const Eigen::Vector3d q = T_pile_sensor * f.center;
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.3f x %.3f m at u %+.3f v %+.3f", f.width, f.height, q.x(),
                  q.y());
    return std::string(buf);
  };
  // The best IoU of `f` among `n` candidates (face k = get(k)), and which (-1: none overlaps).
  auto best_of = [&](const FaceRectangle& f, size_t n, auto get) {
    std::pair<double, int> best{0.0, -1};
    for (size_t k = 0; k < n; ++k)
      if (const double v = FaceIoU(f, get(k), T); v > best.first) best = {v, static_cast<int>(k)};
    return best;
  };
  for (const ReferenceBox& r : refs) {
    if (!r.required) continue;
    const auto [v, k] = best_of(r.face, faces.size(), [&](size_t i) { return faces[i]; });
    if (v >= iou) continue;
    std::string partner;
    if (k >= 0) partner = " with detection " + where(faces[static_cast<size_t>(k)]);
    std::printf("  miss: box %d, %s; best IoU %.2f%s\n", r.id, where(r.face).c_str(), v,
                partner.c_str());
  }
  for (const FaceRectangle& f : faces) {
    const auto [v, j] = best_of(f, refs.size(), [&](size_t i) { return refs[i].face; });
    if (v >= iou) continue;
    std::string partner;
    if (j >= 0) {
      const ReferenceBox& r = refs[static_cast<size_t>(j)];
      partner = std::string(r.required ? " with box " : " with optional box ") +
                std::to_string(r.id) + ", " + where(r.face);
    }
    std::printf("  extra: detection %s; best IoU %.2f%s\n", where(f).c_str(), v, partner.c_str());
  }
}

/// The realism effects by name, for --effects.
std::vector<std::pair<std::string, bool*>> Effects(sim::RealismParams& r) {
  return {{"range_walk", &r.range_walk.enabled},
          {"faces", &r.faces.enabled},
          {"flaps_tape", &r.flaps_tape.enabled},
          {"film", &r.film.enabled},
          {"dust", &r.dust.enabled},
          {"multipath", &r.multipath.enabled},
          {"mixed_pixels", &r.mixed_pixels.enabled},
          {"sweep", &r.sweep.enabled}};
}

/// --effects LIST: exactly the named effects on, for every scene ("none": all off).
Status SelectEffects(const std::string& list, std::vector<sim::ScenePreset>& presets) {
  std::vector<std::string> names;
  std::stringstream in(list);
  for (std::string name; std::getline(in, name, ',');)
    if (name != "none") names.push_back(name);
  sim::RealismParams probe;
  for (const std::string& name : names) {
    const auto all = Effects(probe);
    if (std::none_of(all.begin(), all.end(), [&](const auto& e) { return e.first == name; }))
      return InvalidArgument(
          "--effects: unknown effect '" + name +
          "' (range_walk, faces, flaps_tape, film, dust, multipath, mixed_pixels, sweep, none)");
  }
  for (sim::ScenePreset& p : presets)
    for (auto& [name, on] : Effects(p.realism))
      *on = std::find(names.begin(), names.end(), name) != names.end();
  return Status::Ok();
}

/// The scan without its grid, as detection receives a PLY or an upload: "unorganised" (the
/// valid points in grid order) or "shuffled" (the same in an order drawn from `seed`).
Scan InputScan(const Scan& scan, const std::string& input, uint64_t seed) {
  return sim::Unorganise(scan, input == "shuffled"
                                   ? sim::ShuffledValidIndices(scan, seed ^ 0x5eed5eedull)
                                   : sim::ValidIndices(scan));
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return v[i];
}

/// Angle [deg] between the detected x axis, projected into the true face plane, and the true
/// x axis, sign-agnostic (x and -x are the same rectangle).
double InPlaneErrorDeg(const Eigen::Vector3d& x, const FaceRectangle& truth) {
  const Eigen::Vector3d p = (x - x.dot(truth.normal) * truth.normal).normalized();
  return std::acos(std::clamp(std::abs(p.dot(truth.x_axis)), 0.0, 1.0)) * 180 / M_PI;
}

PoseErrors MeasurePose(const Detection& det,
                       const std::vector<ReferenceBox>& refs,
                       const BoxEvalResult& e,
                       double iou_strict) {
  PoseErrors out;
  for (const BoxMatch& m : e.matches) {
    const ReferenceBox& ref = refs[static_cast<size_t>(m.reference)];
    if (m.iou < iou_strict || !ref.required) continue;
    const DetectedBox& b = det.boxes[static_cast<size_t>(m.detection)];
    const FaceRectangle& t = ref.face;
    const Eigen::Vector3d c[2] = {b.center, b.first_center}, n[2] = {b.normal, b.first_normal},
                          x[2] = {b.x_axis, b.first_x_axis};
    const double w[2] = {b.width, b.first_width}, h[2] = {b.height, b.first_height};
    if (ref.depth > 0 && (b.depth_source == "top_face" || b.depth_source == "side_face"))
      (b.depth_source == "top_face" ? out.depth_top_mm : out.depth_side_mm)
          .push_back((b.depth_m - ref.depth) * 1000);
    if (ref.depth > 0 && std::isfinite(b.depth_min_m))
      out.bound_mm.push_back((b.depth_min_m - ref.depth) * 1000);
    for (int k = 0; k < 2; ++k) {
      out.center_mm[k].push_back((c[k] - t.center).norm() * 1000);
      out.normal_deg[k].push_back(std::acos(std::clamp(n[k].dot(t.normal), -1.0, 1.0)) * 180 /
                                  M_PI);
      out.in_plane_deg[k].push_back(InPlaneErrorDeg(x[k], t));
      out.size_mm[k].push_back(std::abs(w[k] - t.width) * 1000);
      out.size_mm[k].push_back(std::abs(h[k] - t.height) * 1000);
    }
  }
  return out;
}

void PrintPoseRow(const std::string& name, const PoseErrors& p) {
  for (int k = 0; k < 2; ++k)
    std::printf("| %s | %s | %zu | %.1f | %.1f | %.2f | %.2f | %.2f | %.1f | %.1f |\n",
                name.c_str(), k == 0 ? "refined" : "unrefined", p.center_mm[k].size(),
                Quantile(p.center_mm[k], 0.5), Quantile(p.center_mm[k], 0.95),
                Quantile(p.normal_deg[k], 0.5), Quantile(p.normal_deg[k], 0.95),
                Quantile(p.in_plane_deg[k], 0.5), Quantile(p.size_mm[k], 0.5),
                Quantile(p.size_mm[k], 0.95));
}

/// Depth row: boxes (correct detections), measured depths by face, the signed error's median
/// (measured - true) and |error| median / p95 / max over both faces, how many are off by more
/// than 20 mm, and the lower bounds: how many, and how many exceed the true depth by more than
/// 20 mm (a bound that lies).
void PrintDepthRow(const std::string& name, const PoseErrors& p) {
  std::vector<double> abs_err;
  for (const auto* v : {&p.depth_top_mm, &p.depth_side_mm})
    for (double e : *v) abs_err.push_back(std::abs(e));
  size_t wrong = 0, bound_wrong = 0;
  for (double e : abs_err) wrong += e > 20;
  for (double e : p.bound_mm) bound_wrong += e > 20;
  const double mx =
      abs_err.empty() ? std::nan("") : *std::max_element(abs_err.begin(), abs_err.end());
  std::vector<double> signed_err = p.depth_top_mm;
  signed_err.insert(signed_err.end(), p.depth_side_mm.begin(), p.depth_side_mm.end());
  std::printf("| %s | %zu | %zu | %zu | %.1f | %.1f | %.1f | %.1f | %zu | %zu | %zu |\n",
              name.c_str(), p.center_mm[0].size(), p.depth_top_mm.size(), p.depth_side_mm.size(),
              Quantile(signed_err, 0.5), Quantile(abs_err, 0.5), Quantile(abs_err, 0.95), mx, wrong,
              p.bound_mm.size(), bound_wrong);
}

}  // namespace

int RunEval(int argc, char** argv) {
  const std::string cmd = "eval";
  Args args(argc, argv, {"help", "pose-table", "explain"});
  if (Status s =
          args.CheckKnown({"help", "scene", "seed", "seeds", "params", "profiles", "set", "method",
                           "pose-table", "catalogue", "explain", "input", "effects"});
      !s.ok())
    return Fail(cmd, s);
  if (args.Has("help")) {
    std::printf(
        "usage: stevedore eval [--scene NAME|all|realistic] [--seed N] [--seeds K] [--params "
        "default|thesis]\n"
        "       [--set STAGE.FIELD=VALUE ...]\n"
        "                      [--profiles N] [--method watershed|SEGMENTER] [--pose-table]\n"
        "                      [--catalogue FILE.json] [--explain]\n"
        "                      [--input organised|unorganised|shuffled] [--effects LIST]\n"
        "Simulates each scene, detects, and scores against the ground truth: precision,\n"
        "recall and F1 at IoU 0.8 and 0.5, over/under-segmentation, geometry errors.\n"
        "--pose-table: then the pose errors of the correctly detected boxes (IoU >= 0.8),\n"
        "refined against unrefined, per scene and over all, and the depth measured on top\n"
        "and side faces against the true depth (docs/pose-accuracy.md).\n"
        "--explain: after each scan, every required box without a detection at IoU >= 0.8\n"
        "and every detection without a box at IoU >= 0.8, with position and size.\n"
        "--scene all: the clean presets; realistic: the real_* presets (simulate --list).\n"
        "--input: the scan as detection gets it: the simulator's grid (default), its valid\n"
        "points without the grid, or those in a shuffled order. The ground truth is the same.\n"
        "--effects: exactly these realism effects on, in every scene (comma list of\n"
        "range_walk, faces, flaps_tape, film, dust, multipath, mixed_pixels, sweep; none).\n");
    return kExitOk;
  }
  auto params = DetectParamsFromArgs(args);
  if (!params) return Fail(cmd, params.status());
  const bool pose_table = args.Has("pose-table");
  const bool explain = args.Has("explain");
  std::vector<std::pair<std::string, PoseErrors>> pose_rows;
  // Per preset: boxes with confidence >= 0.5 / >= 0.8, and how many of them are correct (IoU
  // >= iou_strict with a box of the truth): the precision a robot acting on the confidence sees.
  struct ConfidenceRow {
    std::string scene;
    int n[2] = {0, 0}, correct[2] = {0, 0};
  };
  std::vector<ConfidenceRow> confidence_rows;
  auto seed0 = args.GetInt("seed", 1);
  auto seeds = args.GetInt("seeds", 1);
  auto profiles = args.GetInt("profiles", 0);
  if (!seed0) return Fail(cmd, seed0.status());
  if (!seeds) return Fail(cmd, seeds.status());
  if (!profiles) return Fail(cmd, profiles.status());
  if (*seeds < 1) return FailUsage(cmd, "--seeds must be >= 1");
  const std::string method = args.GetOr("method", "watershed");
#if STEVEDORE_WITH_SEGMENTERS
  if (method != "watershed")
    if (auto found = FindSegmenter(method); !found) return Fail(cmd, found.status());
#else
  if (method != "watershed") return RunInSegmentersBinary("eval", argc, argv);
#endif
  std::vector<sim::ScenePreset> presets;
  const std::string scene = args.GetOr("scene", "all");
  if (scene == "all") {
    presets = sim::ScenePresets();
  } else if (scene == "realistic") {
    presets = sim::RealisticPresets();
  } else {
    auto p = sim::FindPreset(scene);
    if (!p) return Fail(cmd, p.status());
    presets.push_back(*p);
  }
  if (auto list = args.Get("effects"))
    if (Status s = SelectEffects(*list, presets); !s.ok()) return FailUsage(cmd, s.message());
  const std::string input = args.GetOr("input", "organised");
  if (input != "organised" && input != "unorganised" && input != "shuffled")
    return FailUsage(cmd,
                     "--input must be organised, unorganised or shuffled, not '" + input + "'");
  std::printf(
      "| scene | seed | required | found | P@0.8 | R@0.8 | F1@0.8 | F1@0.5 | over | under | centre "
      "mm | normal deg | size mm | detect ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  double f1_sum = 0, f1_min = 1;
  int rows = 0;
  for (const auto& preset : presets) {
    PoseErrors preset_pose;
    ConfidenceRow conf_row;
    conf_row.scene = preset.name;
    for (long long k = 0; k < *seeds; ++k) {
      const uint64_t seed = static_cast<uint64_t>(*seed0 + k);
      sim::SimParams sp = sim::ParamsForPreset(preset);
      if (*profiles > 0) sp.sweep.profiles = static_cast<int>(*profiles);
      auto sim_result = sim::Simulate(sim::BuildScene(preset, seed), sp, seed);
      if (!sim_result) return Fail(cmd, sim_result.status());
      Scan reordered;  // the organised scan is used as it is, not copied
      if (input != "organised") reordered = InputScan(sim_result->scan, input, seed);
      const Scan& scan = input == "organised" ? sim_result->scan : reordered;
      const Detection det = DetectBoxes(scan, *params);
      const auto refs = sim::ReferencesFromTruth(sim_result->truth);
      const Eigen::Isometry3d T =
          det.status.ok() ? det.frame.T_sensor_pile : Eigen::Isometry3d::Identity();
      double ms = det.timing_ms.count("total") ? det.timing_ms.at("total") : 0.0;
      std::vector<FaceRectangle> faces = replay::Faces(det);
#if STEVEDORE_WITH_SEGMENTERS
      if (method != "watershed") {
        const PlaneSegmentation seg = RunSegmenter(method, scan);
        if (!seg.status.ok()) return Fail(cmd, seg.status);
        faces = SegmentFaces(seg, T);
        ms = seg.StageMs("total");
      }
#endif
      const BoxEvalResult e = EvaluateBoxes(faces, refs, T);
      if (pose_table && method == "watershed")
        preset_pose.Add(MeasurePose(det, refs, e, BoxEvalParams{}.iou_strict));
      if (method == "watershed") {
        std::vector<uint8_t> correct(det.boxes.size(), 0);
        for (const BoxMatch& m : e.matches)
          if (m.iou >= BoxEvalParams{}.iou_strict) correct[static_cast<size_t>(m.detection)] = 1;
        for (size_t d = 0; d < det.boxes.size(); ++d)
          for (int t = 0; t < 2; ++t)
            if (det.boxes[d].confidence >= (t == 0 ? 0.5 : 0.8))
              ++conf_row.n[t], conf_row.correct[t] += correct[d];
      }
      std::printf(
          "| %s | %llu | %d | %d | %.3f | %.3f | %.3f | %.3f | %d | %d | %.1f | %.2f | %.1f | %.0f "
          "|\n",
          preset.name.c_str(), static_cast<unsigned long long>(seed), e.required, e.detections,
          e.strict.precision, e.strict.recall, e.strict.f1, e.loose.f1, e.over_segmented,
          e.under_segmented, e.median_center_error_m * 1000, e.median_normal_error_deg,
          e.median_size_error_m * 1000, ms);
      if (explain) {
        PrintRangeWalk(det.range_walk);
        Explain(faces, refs, T, BoxEvalParams{}.iou_strict);
      }
      std::fflush(stdout);
      f1_sum += e.strict.f1;
      f1_min = std::min(f1_min, e.strict.f1);
      ++rows;
    }
    pose_rows.emplace_back(preset.name, std::move(preset_pose));
    confidence_rows.push_back(conf_row);
  }
  std::printf("\nmean F1@0.8 %.3f, min %.3f over %d scans\n", f1_sum / rows, f1_min, rows);
  if (method == "watershed") {
    std::printf(
        "\n| scene | boxes conf >= 0.5 | precision@0.8 | boxes conf >= 0.8 | precision@0.8 |\n"
        "|---|---|---|---|---|\n");
    for (const ConfidenceRow& c : confidence_rows) {
      auto share = [](int k, int n) { return n > 0 ? static_cast<double>(k) / n : std::nan(""); };
      std::printf("| %s | %d | %.3f | %d | %.3f |\n", c.scene.c_str(), c.n[0],
                  share(c.correct[0], c.n[0]), c.n[1], share(c.correct[1], c.n[1]));
    }
  }
  if (pose_table) {
    std::printf(
        "\n| scene | pose | boxes | centre median mm | centre p95 mm | normal median deg | normal "
        "p95 deg | in-plane median deg | size median mm | size p95 mm |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
    PoseErrors all;
    for (const auto& [name, p] : pose_rows) {
      PrintPoseRow(name, p);
      all.Add(p);
    }
    PrintPoseRow("**all**", all);
    std::printf(
        "\n| scene | boxes | depth top_face | depth side_face | signed error median mm | abs error "
        "median mm | p95 mm | max mm | error > 20 mm | lower bounds | bound > truth + 20 mm |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& [name, p] : pose_rows) PrintDepthRow(name, p);
    PrintDepthRow("**all**", all);
  }
  return kExitOk;
}

}  // namespace stevedore::cli
