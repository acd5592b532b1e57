// The whole detection pipeline on simulated scans: boxes found, order and organisation of the
// input do not matter, bad input gives a clear status.
#include "vision/detect/detect.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <random>

#include "sim/ground_truth.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/box_eval.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/pose/orientation.hpp"

namespace stevedore {
namespace {

sim::SimResult Simulated(const std::string& name, uint64_t seed) {
  auto preset = sim::FindPreset(name);
  EXPECT_TRUE(preset.ok());
  auto r = sim::Simulate(sim::BuildScene(*preset, seed), sim::ParamsForPreset(*preset), seed);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return std::move(r).value();
}

std::vector<FaceRectangle> Faces(const Detection& d) {
  std::vector<FaceRectangle> out;
  for (const auto& b : d.boxes)
    out.push_back({b.center, b.normal, b.x_axis, b.y_axis, b.width, b.height});
  return out;
}

Scan ShuffledUnorganised(const Scan& scan, uint32_t seed) {
  std::vector<size_t> idx;
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) idx.push_back(i);
  std::shuffle(idx.begin(), idx.end(), std::mt19937(seed));
  Scan out = Scan::Unorganised(idx.size());
  out.intensity.resize(idx.size());
  for (size_t k = 0; k < idx.size(); ++k) {
    (*out.points)[k] = (*scan.points)[idx[k]];
    out.intensity[k] = scan.intensity[idx[k]];
  }
  return out;
}

TEST(DetectParams, DefaultsAndThesisValidateAndNamesRoundTrip) {
  EXPECT_TRUE(DetectParams{}.Validate().ok());
  EXPECT_TRUE(ThesisParams().Validate().ok());
  DetectParams p;
  for (const DetectParamInfo& info : ListDetectParams(p))
    EXPECT_TRUE(SetDetectParam(p, info.name, info.value).ok()) << info.name;
  EXPECT_TRUE(p.Validate().ok());
  EXPECT_EQ(SetDetectParam(p, "projection.nope", "1").code(), StatusCode::kNotFound);
  const Status bad = ApplyDetectOverrides(p, {"projection.footprint_px=0"});
  EXPECT_NE(bad.message().find("projection.footprint_px = 0"), std::string::npos) << bad.message();
  EXPECT_FALSE(ApplyDetectOverrides(p, {"watershed.threshold=abc"}).ok());
  EXPECT_FALSE(ApplyDetectOverrides(p, {"no_equals_sign"}).ok());
}

TEST(DetectBoxes, FindsTheDefaultScenesBoxes) {
  const sim::SimResult sim = Simulated("standard", 21);
  const Detection det = DetectBoxes(sim.scan);
  ASSERT_TRUE(det.status.ok()) << det.status.ToString();
  const BoxEvalResult e =
      EvaluateBoxes(Faces(det), sim::ReferencesFromTruth(sim.truth), det.frame.T_sensor_pile);
  EXPECT_GE(e.strict.f1, 0.9) << "P " << e.strict.precision << " R " << e.strict.recall;
  EXPECT_LT(e.median_center_error_m, 0.01);
  for (const char* stage : {"normals", "pile_frame", "projection", "watershed", "postprocess",
                            "geometry", "refine", "depth", "picks", "total"})
    EXPECT_TRUE(det.timing_ms.count(stage)) << stage;
  EXPECT_TRUE(det.groove.status.ok()) << det.groove.status.ToString();
  EXPECT_GE(det.timing_ms.at("postprocess"), det.groove.elapsed_ms);
  for (const DetectedBox& b : det.boxes) {
    EXPECT_NEAR(b.normal.norm(), 1.0, 1e-9);
    EXPECT_NEAR(b.x_axis.dot(b.normal), 0.0, 1e-9);
    EXPECT_NEAR(b.x_axis.cross(b.y_axis).dot(b.normal), 1.0, 1e-9);
    EXPECT_LT(b.normal.dot(b.center), 0.0) << "normal towards the sensor";
    EXPECT_GE(b.confidence, 0.0);
    EXPECT_LE(b.confidence, 1.0);
  }
  // Every point label names a box.
  for (uint32_t l : det.point_labels) ASSERT_LE(l, det.boxes.size());
}

TEST(DetectBoxes, RefinedPosesCatalogueGatesAndPicks) {
  const sim::SimResult sim = Simulated("standard", 21);
  const Detection det = DetectBoxes(sim.scan);
  ASSERT_TRUE(det.status.ok()) << det.status.ToString();
  ASSERT_GT(det.boxes.size(), 20u);
  const auto refs = sim::ReferencesFromTruth(sim.truth);
  const double f1 = EvaluateBoxes(Faces(det), refs, det.frame.T_sensor_pile).strict.f1;
  const Eigen::Vector3d up = det.frame.T_sensor_pile.linear().col(1);
  double max_top = -1e9;
  for (const DetectedBox& b : det.boxes) {
    EXPECT_TRUE(b.refined);
    const Eigen::Matrix3d R = b.T_sensor_face().linear();
    const auto from_q = RotationFromQuaternionWxyz(b.quaternion_wxyz);
    ASSERT_TRUE(from_q.ok());
    EXPECT_TRUE(from_q->isApprox(R, 1e-9));
    EXPECT_GE(b.quaternion_wxyz(0), 0.0);
    EXPECT_GT(b.coverage, 0.5);
    EXPECT_GT(b.inlier_count, b.num_points / 2);
    EXPECT_LT((b.first_center - b.center).norm(), 0.01) << "refined and first estimate agree";
    EXPECT_TRUE(std::isnan(b.depth_m));
    EXPECT_EQ(b.depth_source, "unknown");
    EXPECT_NE(b.pick_rank > 0, !b.not_pickable_reason.empty()) << b.id;
    max_top = std::max(max_top, b.center.dot(up) + 0.5 * b.height);
  }
  // Picks: ranks 1..N, the order is their ids, the first is free and in the top row.
  ASSERT_FALSE(det.picks.empty());
  ASSERT_EQ(det.pick_order.size(), det.picks.size());
  for (size_t k = 0; k < det.picks.size(); ++k) {
    EXPECT_EQ(det.picks[k].rank, static_cast<int>(k) + 1);
    EXPECT_EQ(det.picks[k].box_id, det.pick_order[k]);
    EXPECT_FALSE(det.picks[k].has_base);
  }
  const DetectedBox& first = det.boxes[static_cast<size_t>(det.picks[0].box_id - 1)];
  EXPECT_TRUE(det.picks[0].free_now);
  EXPECT_GT(first.center.dot(up) + 0.5 * first.height, max_top - 0.06);

  // The scene's own catalogue: no correct box is gated away, every box gets entry and depth.
  std::vector<BoxCatalogueEntry> catalogue;
  const auto preset = sim::FindPreset("standard");
  ASSERT_TRUE(preset.ok());
  for (const auto& t : preset->wall.catalogue)
    catalogue.push_back(
        {"type" + std::to_string(catalogue.size()), t.width, t.height, t.depth, 0.02});
  DetectParams with;
  with.catalogue = catalogue;
  const Detection matched = DetectBoxes(sim.scan, with);
  ASSERT_TRUE(matched.status.ok());
  EXPECT_GE(EvaluateBoxes(Faces(matched), refs, matched.frame.T_sensor_pile).strict.f1, f1 - 0.02);
  for (const DetectedBox& b : matched.boxes) {
    EXPECT_FALSE(b.catalogue_entry.empty());
    EXPECT_EQ(b.depth_source, "catalogue");
    EXPECT_TRUE(std::isfinite(b.depth_m));
  }
  // Only the first type: the cartons of the other are rejected with the catalogue reason.
  with.catalogue.resize(1);
  const Detection one = DetectBoxes(sim.scan, with);
  ASSERT_TRUE(one.status.ok());
  EXPECT_LT(one.boxes.size(), matched.boxes.size());
  EXPECT_GT(one.boxes.size(), 0u);
  int catalogue_rejections = 0;
  for (const RejectedCandidate& r : one.rejected)
    catalogue_rejections += r.reason.find("no catalogue entry") != std::string::npos;
  EXPECT_EQ(static_cast<size_t>(catalogue_rejections), matched.boxes.size() - one.boxes.size());
  for (const DetectedBox& b : one.boxes) EXPECT_EQ(b.catalogue_entry, "type0");
}

TEST(DetectBoxes, UnorganisedShuffledInputGivesTheSameBoxes) {
  const sim::SimResult sim = Simulated("standard", 22);
  const Detection organised = DetectBoxes(sim.scan);
  const Detection shuffled = DetectBoxes(ShuffledUnorganised(sim.scan, 5));
  ASSERT_TRUE(organised.status.ok() && shuffled.status.ok());
  EXPECT_NEAR(static_cast<double>(shuffled.boxes.size()),
              static_cast<double>(organised.boxes.size()), 1.0);
  int matched = 0;
  for (const DetectedBox& a : organised.boxes) {
    for (const DetectedBox& b : shuffled.boxes) {
      if ((a.center - b.center).norm() > 0.03) continue;
      ++matched;
      EXPECT_LT((a.center - b.center).norm(), 0.01);
      EXPECT_NEAR(a.width, b.width, 0.015);
      EXPECT_NEAR(a.height, b.height, 0.015);
      EXPECT_LT(std::acos(std::min(1.0, a.normal.dot(b.normal))) * 180 / M_PI, 1.0);
    }
  }
  // Within tolerance: at least 95% of the boxes agree to a centimetre.
  EXPECT_GE(matched, static_cast<int>(0.95 * static_cast<double>(organised.boxes.size())));
}

TEST(DetectBoxes, SacksAreNotReportedAsBoxes) {
  const sim::SimResult sim = Simulated("sacks", 23);
  const Detection det = DetectBoxes(sim.scan);
  ASSERT_TRUE(det.status.ok());
  for (const auto& truth : sim.truth.boxes) {
    if (truth.kind != "sack" || truth.visible_fraction < 0.3) continue;
    FaceRectangle sack{truth.visible.center, truth.visible.normal, truth.visible.x_axis,
                       truth.visible.y_axis, truth.visible.width,  truth.visible.height};
    for (const FaceRectangle& f : Faces(det))
      EXPECT_LT(FaceIoU(f, sack, det.frame.T_sensor_pile), 0.3) << "a sack was reported";
  }
}

TEST(DetectBoxes, AStopRequestEndsTheDetectionAtTheNextCheck) {
  const sim::SimResult sim = Simulated("standard", 21);
  const Detection full = DetectBoxes(sim.scan);
  ASSERT_TRUE(full.status.ok()) << full.status.ToString();
  // Never asked to stop: the same boxes as without a stop hook, and every check was asked.
  std::atomic<int> asked{0};
  const Detection kept = DetectBoxes(sim.scan, {}, [&] { return ++asked, false; });
  ASSERT_TRUE(kept.status.ok());
  ASSERT_EQ(kept.boxes.size(), full.boxes.size());
  for (size_t k = 0; k < kept.boxes.size(); ++k)
    EXPECT_EQ(kept.boxes[k].center, full.boxes[k].center) << k;
  const int checks = asked.load();
  EXPECT_GE(checks, 14 + static_cast<int>(full.boxes.size())) << "14 stages, then per box";
  // Asked to stop at the n-th check: CANCELLED before the stage that would come next, no
  // boxes, no picks, and the times of the stages that ran.
  for (int n : {1, 4, 8, 13, checks}) {
    std::atomic<int> calls{0};
    const Detection d = DetectBoxes(sim.scan, {}, [&] { return ++calls >= n; });
    EXPECT_EQ(d.status.code(), StatusCode::kCancelled) << n << ": " << d.status.ToString();
    EXPECT_NE(d.status.message().find("stopped before the"), std::string::npos);
    EXPECT_TRUE(d.boxes.empty()) << n;
    EXPECT_TRUE(d.picks.empty()) << n;
    EXPECT_TRUE(d.timing_ms.count("total")) << n;
    EXPECT_EQ(d.timing_ms.count("picks"), 0u) << n;
  }
  std::atomic<int> first{0};
  const Detection at_once = DetectBoxes(sim.scan, {}, [&] { return ++first >= 1; });
  EXPECT_EQ(at_once.status.message(), "detection stopped before the regrid stage");
  EXPECT_EQ(first.load(), 1) << "nothing ran after the first check";
}

TEST(DetectBoxes, BadInputGivesAClearStatus) {
  // Empty scan.
  Detection empty = DetectBoxes(Scan::Unorganised(0));
  EXPECT_EQ(empty.status.code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(empty.boxes.empty());
  // All invalid.
  EXPECT_EQ(DetectBoxes(Scan::Organised(50, 50)).status.code(), StatusCode::kFailedPrecondition);
  // All points behind the sensor (nothing faces it).
  Scan behind = Scan::Unorganised(0);
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j)
      behind.points->push_back(pcl::PointXYZ(-2.0f, i * 0.005f, j * 0.005f));
  behind.points->width = static_cast<uint32_t>(behind.points->size());
  Detection d = DetectBoxes(behind);
  EXPECT_EQ(d.status.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(d.status.message().find("behind the sensor"), std::string::npos);
  EXPECT_TRUE(d.boxes.empty());
  EXPECT_TRUE(d.timing_ms.empty()) << "refused before any stage ran";
  // A scan with no pile: only a floor seen at a grazing angle.
  Scan floor = Scan::Unorganised(0);
  for (int i = 0; i < 300; ++i)
    for (int j = 0; j < 300; ++j)
      floor.points->push_back(pcl::PointXYZ(1.0f + i * 0.005f, -0.75f + j * 0.005f, -1.5f));
  floor.points->width = static_cast<uint32_t>(floor.points->size());
  Detection f = DetectBoxes(floor);
  EXPECT_TRUE(f.boxes.empty()) << "a floor is not a wall of cartons";
  // Bad parameters: rejected before any work.
  DetectParams p;
  p.watershed.gaussian_px = 2;
  const Detection bad = DetectBoxes(Simulated("standard", 1).scan, p);
  EXPECT_EQ(bad.status.code(), StatusCode::kOutOfRange);
  EXPECT_TRUE(bad.timing_ms.empty());
  // A stage that fails (the image would exceed max_image_side) ends the detection with its
  // status, the times of the stages before it and the total.
  DetectParams small;
  small.projection.max_image_side = 200;
  const Detection refused = DetectBoxes(Simulated("standard", 1).scan, small);
  EXPECT_EQ(refused.status.code(), StatusCode::kResourceExhausted) << refused.status.ToString();
  EXPECT_TRUE(refused.boxes.empty());
  EXPECT_TRUE(refused.timing_ms.count("pile_frame"));
  EXPECT_FALSE(refused.timing_ms.count("projection"));
  EXPECT_TRUE(refused.timing_ms.count("total"));
}

}  // namespace
}  // namespace stevedore
