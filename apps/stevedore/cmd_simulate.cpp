// stevedore simulate: LMS4000 container scans with exact ground truth.
#include <cstdio>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "sim/output.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"

namespace stevedore::cli {

namespace {

constexpr const char* kUsage =
    "usage: stevedore simulate [--scene NAME] [--seed N] [--out DIR] [--profiles N] [--colour]\n"
    "                          [--threads N] [--sensor-distance M] [--sensor-y M] [--sensor-z M]\n"
    "       stevedore simulate --list\n"
    "Simulates one LMS4000 sweep of a container scene and prints its summary; with --out writes\n"
    "scan.ply, scan_unorganised.ply, ground_truth.json, labels_*.bin and pictures to DIR.\n"
    "The same scene and seed always give identical files. Scenes marked [realistic] add\n"
    "surface and sensor effects (docs/ground-truth.md, \"Realism layer\").\n";

}  // namespace

int RunSimulate(int argc, char** argv) {
  const std::string cmd = "simulate";
  Args args(argc, argv, {"list", "colour", "help"});
  if (auto done = StartCommand(cmd, args,
                               {"list", "colour", "help", "scene", "seed", "out", "profiles",
                                "threads", "sensor-distance", "sensor-y", "sensor-z"},
                               kUsage))
    return *done;
  if (args.Has("list")) {
    std::vector<sim::ScenePreset> presets = sim::ScenePresets();
    for (const auto& p : sim::RealisticPresets()) presets.push_back(p);
    for (const auto& p : presets) {
      const sim::Scene scene = sim::BuildScene(p, 1);
      int front = 0, behind = 0, sacks = 0;
      for (const auto& o : scene.objects) {
        if (o.kind == sim::SceneObject::Kind::kSack)
          ++sacks;
        else
          (o.layer == 0 ? front : behind)++;
      }
      std::printf("%-18s %3d front + %3d behind%s  %s%s\n", p.name.c_str(), front, behind,
                  sacks ? (", " + std::to_string(sacks) + " sacks").c_str() : "",
                  p.description.c_str(),
                  p.name == sim::DefaultPreset().name ? " [default]"
                  : p.realism.AnyEnabled()            ? " [realistic]"
                                                      : "");
    }
    return kExitOk;
  }
  auto preset = sim::FindPreset(args.GetOr("scene", sim::DefaultPreset().name));
  if (!preset) return Fail(cmd, preset.status());
  auto seed = args.GetInt("seed", 1);
  if (!seed) return Fail(cmd, seed.status());
  if (*seed < 0) return FailUsage(cmd, "--seed must be >= 0");
  sim::SimParams params = sim::ParamsForPreset(*preset);
  auto profiles = args.GetInt("profiles", params.sweep.profiles);
  if (!profiles) return Fail(cmd, profiles.status());
  auto threads = args.GetInt("threads", 0);
  if (!threads) return Fail(cmd, threads.status());
  params.sweep.profiles = static_cast<int>(*profiles);
  params.threads = static_cast<int>(*threads);
  params.colour = args.Has("colour");

  // Sensor placement overrides (metres in the container frame, see docs/frames.md).
  for (const auto& [flag, field] :
       {std::pair<const char*, double*>{"sensor-distance", &preset->sensor.distance},
        {"sensor-y", &preset->sensor.y},
        {"sensor-z", &preset->sensor.z}}) {
    auto v = args.GetDouble(flag, *field);
    if (!v) return Fail(cmd, v.status());
    *field = *v;
  }
  if (!(preset->sensor.distance > 0.3 && preset->sensor.distance < 10))
    return FailUsage(cmd, "--sensor-distance must be in (0.3, 10) m");
  if (auto out = args.Get("out"))
    if (Status s = PrepareOutputDir("out", *out); !s.ok()) return Fail(cmd, s);
  const sim::Scene scene = sim::BuildScene(*preset, static_cast<uint64_t>(*seed));
  auto result = sim::Simulate(scene, params, static_cast<uint64_t>(*seed));
  if (!result) return Fail(cmd, result.status());
  result->truth.scene = preset->name;
  result->truth.seed = static_cast<uint64_t>(*seed);
  std::printf("%s", sim::Summary(*result).c_str());
  if (auto out = args.Get("out")) {
    if (Status s = sim::WriteSimulation(*result, *out); !s.ok()) return Fail(cmd, s);
    std::printf(
        "  written   %s/{scan.ply, scan_unorganised.ply, ground_truth.json, "
        "labels_instance.bin, labels_plane.bin, range.png, intensity.png, truth.png}\n",
        out->c_str());
  }
  return kExitOk;
}

}  // namespace stevedore::cli
