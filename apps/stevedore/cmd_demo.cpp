// stevedore demo: the main job on the built-in default scene. Simulates it, detects the
// cartons, prints them and the score against the exact ground truth, writes the pictures.
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "apps/stevedore/detect_common.hpp"
#include "sim/ground_truth.hpp"
#include "sim/output.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"

namespace stevedore::cli {

int RunDemo(int argc, char** argv) {
  const std::string cmd = "demo";
  Args args(argc, argv, {"help"});
  if (Status s = args.CheckKnown({"help", "out", "scene", "seed"}); !s.ok()) return Fail(cmd, s);
  if (args.Has("help")) {
    std::printf(
        "usage: stevedore demo [--out DIR] [--scene NAME] [--seed N]\n"
        "Simulates the default scene (or NAME), detects its cartons, prints them and the\n"
        "score against the ground truth, and writes scan, truth and pictures to DIR\n"
        "(default out/demo).\n");
    return kExitOk;
  }
  if (!args.positionals().empty())
    return FailUsage(cmd, "unexpected argument '" + args.positionals()[0] + "'");
  auto preset = sim::FindPreset(args.GetOr("scene", sim::DefaultPreset().name));
  if (!preset) return Fail(cmd, preset.status());
  auto seed = args.GetInt("seed", 1);
  if (!seed) return Fail(cmd, seed.status());
  if (*seed < 0) return FailUsage(cmd, "--seed must be >= 0");
  const std::string out = args.GetOr("out", "out/demo");
  if (Status s = PrepareOutputDir("out", out); !s.ok()) return Fail(cmd, s);

  auto sim_result = sim::Simulate(sim::BuildScene(*preset, static_cast<uint64_t>(*seed)),
                                  sim::ParamsForPreset(*preset), static_cast<uint64_t>(*seed));
  if (!sim_result) return Fail(cmd, sim_result.status());
  sim_result->truth.scene = preset->name;
  sim_result->truth.seed = static_cast<uint64_t>(*seed);
  std::printf("%s", sim::Summary(*sim_result).c_str());
  if (Status s = sim::WriteSimulation(*sim_result, out + "/scene"); !s.ok()) return Fail(cmd, s);

  const Detection det = DetectBoxes(sim_result->scan);
  if (!det.status.ok()) return Fail(cmd, det.status);
  // The frame's name, as the table and boxes.png give it: what reproduces it.
  const std::string frame = "scene " + preset->name + ", seed " + std::to_string(*seed);
  std::printf("\n");
  PrintTable(det, frame);
  const BoxEvalResult e = EvaluateBoxes(
      replay::Faces(det), sim::ReferencesFromTruth(sim_result->truth), det.frame.T_sensor_pile);
  std::printf(
      "against the ground truth: %d of %d cartons found at IoU >= 0.8 (precision %.3f, "
      "recall %.3f, F1 %.3f); median centre error %.1f mm, size error %.1f mm\n",
      e.strict.tp, e.required, e.strict.precision, e.strict.recall, e.strict.f1,
      e.median_center_error_m * 1000, e.median_size_error_m * 1000);
  if (Status s = replay::WriteDebug(sim_result->scan, det, out + "/detection", frame); !s.ok())
    return Fail(cmd, s);
  std::printf("pictures: %s/detection/boxes.png (and every stage beside it), scene: %s/scene/\n",
              out.c_str(), out.c_str());
  return kExitOk;
}

}  // namespace stevedore::cli
