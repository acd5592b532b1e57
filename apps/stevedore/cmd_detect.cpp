// stevedore detect: find the visible cartons of a scan.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "apps/stevedore/detect_common.hpp"
#include "proto/convert.hpp"
#include "record/recording.hpp"
#include "vision/detect/detect.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/io/png.hpp"
#include "vision/io/scan_io.hpp"
#include "vision/pictures.hpp"

namespace stevedore::cli {

Expected<DetectParams> ParamsByName(const std::string& name) {
  if (name == "default") return DetectParams{};
  if (name == "thesis") return ThesisParams();
  return InvalidArgument("--params '" + name + "' is not one of: default, thesis");
}

Expected<DetectParams> DetectParamsFromArgs(const Args& args) {
  auto params = ParamsByName(args.GetOr("params", "default"));
  if (!params) return params.status();
  if (Status s = ApplyDetectOverrides(*params, args.GetAll("set")); !s.ok()) return s;
  if (auto file = args.Get("catalogue")) {
    auto catalogue = ReadCatalogueFile(*file);
    if (!catalogue) return catalogue.status();
    params->catalogue = *catalogue;
    if (Status s = params->Validate(); !s.ok()) return s;
  }
  return params;
}

Expected<std::vector<BoxCatalogueEntry>> ReadCatalogueFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path + ": cannot open");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) return InvalidArgument(path + ": not JSON");
  const nlohmann::json& list = j.is_object() && j.contains("catalogue") ? j["catalogue"] : j;
  if (!list.is_array()) return InvalidArgument(path + ": expected a list of catalogue entries");
  std::vector<BoxCatalogueEntry> out;
  for (size_t i = 0; i < list.size(); ++i) {
    const nlohmann::json& e = list[i];
    const std::string where = path + ": catalogue[" + std::to_string(i) + "]";
    if (!e.is_object()) return InvalidArgument(where + " is not an object");
    BoxCatalogueEntry b;
    if (!e.contains("name") || !e["name"].is_string())
      return InvalidArgument(where + ".name missing or not a string");
    b.name = e["name"].get<std::string>();
    for (auto [key, field] : {std::pair{"width_m", &b.width_m},
                              {"height_m", &b.height_m},
                              {"depth_m", &b.depth_m},
                              {"tolerance_m", &b.tolerance_m}}) {
      if (!e.contains(key)) {
        if (std::string(key) == "tolerance_m") continue;
        return InvalidArgument(where + "." + key + " missing");
      }
      if (!e[key].is_number()) return InvalidArgument(where + "." + key + " is not a number");
      *field = e[key].get<double>();
    }
    out.push_back(b);
  }
  if (Status s = ValidateCatalogue(out); !s.ok()) return InvalidArgument(path + ": " + s.message());
  return out;
}

void PrintTable(const Detection& det, const std::string& frame_name) {
  std::printf("boxes of %s (sensor frame [m]; pick: the robot's order, - = not offered)\n",
              frame_name.c_str());
  std::printf(" id  pick   center x      y      z [m]   width  height [m]   tilt  points  conf\n");
  for (const DetectedBox& b : det.boxes) {
    const std::string pick = b.pick_rank > 0 ? std::to_string(b.pick_rank) : "-";
    std::printf("%3d  %4s  %6.3f %6.3f %6.3f      %5.3f  %5.3f       %4.1f  %6d  %.2f%s%s\n", b.id,
                pick.c_str(), b.center.x(), b.center.y(), b.center.z(), b.width, b.height,
                b.alpha_deg, b.num_points, b.confidence, b.pick_rank > 0 ? "" : "  ",
                b.not_pickable_reason.c_str());
  }
  std::printf("pick order (box ids):");
  for (int id : det.pick_order) std::printf(" %d", id);
  std::printf("%s\n", det.pick_order.empty() ? " none" : "");
  std::printf("%zu boxes, %zu rejected candidates; timing [ms]:", det.boxes.size(),
              det.rejected.size());
  for (const auto& [stage, ms] : det.timing_ms) std::printf(" %s %.1f", stage.c_str(), ms);
  std::printf("\n");
  const RegridResult& g = det.regrid;
  if (g.applied)
    std::printf("unorganised %s sweep put back on its %d x %d grid (%zu points off it)\n",
                g.sweep.c_str(), g.rows, g.cols, g.dropped);
  else if (!g.reason.empty() && g.reason != "the scan is organised")
    std::printf("unorganised cloud used as it is: %s\n", g.reason.c_str());
  if (!det.front_returns.cells.empty())
    std::printf("%zu front returns (film, dust) taken out\n", det.front_returns.cells.size());
  PrintRangeWalk(det.range_walk);
}

void PrintRangeWalk(const RangeWalkResult& walk) {
  if (walk.knot_bias_m.empty()) {
    std::printf("range walk: not estimated (%zu informative neighbour pairs)\n", walk.pairs);
    return;
  }
  std::printf("range walk %s, from %zu neighbour pairs; bias [mm] at amplitude x median:",
              walk.applied ? "taken out" : "within the noise, left in", walk.pairs);
  const auto& k = walk.knot_log_amplitude;
  const double mid = k[k.size() / 2];
  for (size_t j = 0; j < k.size(); ++j)
    std::printf(" %.2f:%+.2f", std::exp(k[j] - mid), walk.knot_bias_m[j] * 1000);
  std::printf("\n");
}

/// The scan, parameters and result as a recording (docs/recording-format.md), with the
/// simulator's ground_truth.json when one lies beside the scan.
Status WriteDetectRecording(const std::string& out,
                            const std::string& input,
                            const Scan& scan,
                            const DetectParams& params,
                            const Detection& det) {
  v1::DetectResult result;
  wire::DetectionToProto(det, scan, {}, &result);
  result.set_source("cli:detect " + input);
  record::CycleRecord cycle =
      record::MakeCycle(std::make_shared<const Scan>(scan), params, std::move(result));
  const auto truth = std::filesystem::path(input).parent_path() / "ground_truth.json";
  if (std::filesystem::exists(truth)) {
    std::ifstream in(truth, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    cycle.ground_truth_json = text.str();
  }
  return record::WriteRecording(out, cycle);
}

int RunDetect(int argc, char** argv) {
  const std::string cmd = "detect";
  Args args(argc, argv, {"help"});
  if (Status s = args.CheckKnown(
          {"help", "json", "debug-dir", "params", "threads", "set", "record", "catalogue"});
      !s.ok())
    return Fail(cmd, s);
  if (args.Has("help")) {
    std::printf(
        "usage: stevedore detect SCAN [--json OUT|-] [--debug-dir DIR] [--params default|thesis]\n"
        "       [--set STAGE.FIELD=VALUE ...] [--record FILE.stvrec]\n"
        "                        [--threads N] [--catalogue FILE.json]\n"
        "Pick order and poses: --set picks.policy=top_down|highest_first|nearest_first|"
        "left_to_right,\n"
        "picks.* (workspace, gripper), calibration.* (T_base_sensor, picks in the base frame).\n");
    return kExitOk;
  }
  if (args.positionals().size() != 1) return FailUsage(cmd, "expects exactly one scan file");
  auto params = DetectParamsFromArgs(args);
  if (!params) return Fail(cmd, params.status());
  auto threads = args.GetInt("threads", 0);
  if (!threads) return Fail(cmd, threads.status());
  params->normals.threads = static_cast<int>(*threads);
  const std::string path = args.positionals()[0];
  for (const char* flag : {"json", "record"})
    if (auto file = args.Get(flag))
      if (Status s = PrepareOutputFile(flag, *file); !s.ok()) return Fail(cmd, s);
  if (auto dir = args.Get("debug-dir"))
    if (Status s = PrepareOutputDir("debug-dir", *dir); !s.ok()) return Fail(cmd, s);
  const auto t_read = std::chrono::steady_clock::now();
  auto scan = ReadScan(path);
  if (!scan) return Fail(cmd, scan.status());
  const double read_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_read).count();
  const Detection det = DetectBoxes(*scan, *params);
  if (!det.status.ok() && det.status.code() != StatusCode::kFailedPrecondition)
    return Fail(cmd, det.status);
  const auto json_out = args.Get("json");
  if (json_out) {
    const std::string text = replay::DetectionToJson(det, path, scan->size());
    if (*json_out == "-") {
      std::fwrite(text.data(), 1, text.size(), stdout);
    } else {
      std::ofstream out(*json_out, std::ios::binary);
      out << text;
      if (!out) return Fail(cmd, DataLoss(*json_out + ": cannot write"));
    }
  }
  if (!json_out || *json_out != "-") {
    if (!det.status.ok()) std::printf("no boxes: %s\n", det.status.message().c_str());
    PrintTable(det, path);
    std::printf("read %s (%zu cells) in %.1f ms\n", path.c_str(), scan->size(), read_ms);
  }
  if (auto dir = args.Get("debug-dir"))
    if (Status s = replay::WriteDebug(*scan, det, *dir, path); !s.ok()) return Fail(cmd, s);
  if (auto rec = args.Get("record"))
    if (Status s = WriteDetectRecording(*rec, path, *scan, *params, det); !s.ok())
      return Fail(cmd, s);
  return kExitOk;
}

}  // namespace stevedore::cli
