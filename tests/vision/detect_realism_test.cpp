// Detection on the simulator's realistic surfaces, one effect at a time (real_uniform seed 1,
// every other effect off): the label/print/tape range walk, dented and bulging faces, open
// flaps. Before the range-walk and face-merge stages and the hole-aware slit split these
// scored F1@0.8 0.63, 0.89 and 0.59 on this scan (docs/detection.md has the tables).
#include <gtest/gtest.h>

#include <string>

#include "replay/detect_output.hpp"
#include "sim/ground_truth.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/box_eval.hpp"
#include "vision/detect/detect.hpp"

namespace stevedore {
namespace {

/// Seed 1 of `preset`: the detection with default parameters and its score.
void DetectAndScore(const sim::ScenePreset& preset, Detection& det, BoxEvalResult& eval) {
  auto sim = sim::Simulate(sim::BuildScene(preset, 1), sim::ParamsForPreset(preset), 1);
  ASSERT_TRUE(sim.ok()) << sim.status().message();
  det = DetectBoxes(sim->scan);
  ASSERT_TRUE(det.status.ok()) << det.status.message();
  eval = EvaluateBoxes(replay::Faces(det), sim::ReferencesFromTruth(sim->truth),
                       det.frame.T_sensor_pile);
}

struct Case {
  std::string effect;
  double min_f1;
};

class DetectRealism : public ::testing::TestWithParam<Case> {};

TEST_P(DetectRealism, OneBoxPerCarton) {
  auto preset = sim::FindPreset("real_uniform");
  ASSERT_TRUE(preset.ok());
  sim::RealismParams& r = preset->realism;
  r = sim::RealismParams{};
  const std::string& e = GetParam().effect;
  r.range_walk.enabled = e == "range_walk";
  r.faces.enabled = e == "faces";
  r.flaps_tape.enabled = e == "flaps_tape";
  Detection det;
  BoxEvalResult eval;
  ASSERT_NO_FATAL_FAILURE(DetectAndScore(*preset, det, eval));
  EXPECT_GE(eval.strict.f1, GetParam().min_f1)
      << e << ": " << eval.detections << " boxes for " << eval.required << ", "
      << eval.over_segmented << " split";
  if (e == "range_walk") {
    EXPECT_TRUE(det.range_walk.applied);
  }
}

INSTANTIATE_TEST_SUITE_P(Effects,
                         DetectRealism,
                         ::testing::Values(Case{"range_walk", 0.95},
                                           Case{"faces", 0.95},
                                           Case{"flaps_tape", 0.85}),
                         [](const ::testing::TestParamInfo<Case>& p) { return p.param.effect; });

// Stretch film alone (real_film seed 1, film on, every other effect off): 0.42 before the front
// returns were taken out (docs/detection.md).
TEST(DetectRealism, FilmWrappedCartons) {
  auto preset = sim::FindPreset("real_film");
  ASSERT_TRUE(preset.ok());
  const sim::FilmParams film = preset->realism.film;
  preset->realism = sim::RealismParams{};
  preset->realism.film = film;
  Detection det;
  BoxEvalResult eval;
  ASSERT_NO_FATAL_FAILURE(DetectAndScore(*preset, det, eval));
  EXPECT_GE(eval.strict.f1, 0.75) << eval.detections << " boxes for " << eval.required;
  EXPECT_GT(det.front_returns.cells.size(), 100000u);
}

}  // namespace
}  // namespace stevedore
