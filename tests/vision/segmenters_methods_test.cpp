// Every registered plane segmenter: known planes of a synthetic scene are recovered, empty and
// all-NaN input, colour-less input to colour methods, thread-count independence, and runs on
// the simulator and on the real recordings.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <string>

#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "tests/support/test_paths.hpp"
#include "tests/vision/segmenters_synthetic.hpp"
#include "vision/io/scan_io.hpp"
#include "vision/segmenters/metrics.hpp"
#include "vision/segmenters/registry.hpp"

namespace stevedore {
namespace {

/// What each method must achieve on the synthetic scene. A method in the registry without an
/// entry here fails the suite, so new methods cannot skip these tests.
struct Expectation {
  std::set<uint32_t> planes;      ///< synthetic plane ids it must recover (all 5 unless noted)
  ParamOverrides overrides;       ///< for the small synthetic scene
  bool unorganised = true;        ///< also run on the unorganised copy
  double sim_min_accuracy = 0.3;  ///< floor of the 001 point-wise accuracy on the simulator
  double min_coverage = 0.85;     ///< share of each plane's points its segment must hold
  ParamOverrides mosd_overrides;  ///< for the (subsampled) mOSD scan
};

std::map<std::string, Expectation> MakeExpectations() {
  const std::set<uint32_t> all = {1, 2, 3, 4, 5};
  std::map<std::string, Expectation> e;
  // 1 cm: box fronts 10 cm apart must not share a plane; the scene is small, so planes of
  // under 5 % of it (the default stop) must still be searched.
  e["ransac"].planes = all;
  e["ransac"].overrides = {{"distance_threshold", "0.01"}, {"min_remaining_fraction", "0.01"}};
  e["region_growing"].planes = all;
  // 001's 3000-point minimum is larger than the box faces of this small scene, and its
  // 1.5 cm radius is below the row spacing on the grazing box top (1.4-2 cm).
  e["conditional_euclidean"].planes = all;
  e["conditional_euclidean"].overrides = {{"min_cluster_size", "500"}, {"radius_m", "0.025"}};
  e["conditional_euclidean"].sim_min_accuracy = 0.1;
  // DoN removes a band of about r_l along every edge by design: the 20 cm box front keeps
  // a third of its points. 0.1 keeps the sharp box edge itself (both scales tilt alike
  // there) and so joins front and top; 0.05 cuts them.
  e["difference_of_normals"].planes = all;
  e["difference_of_normals"].overrides = {{"threshold", "0.05"}};
  e["difference_of_normals"].sim_min_accuracy = 0.1;
  e["difference_of_normals"].min_coverage = 0.3;
  // 001's R_seed = 5 m makes one supervoxel of the whole scene (001: unsuited to planes);
  // on the small mOSD crop PCL even drops that seed (too few voxels around it).
  e["supervoxel"].planes = all;
  e["supervoxel"].overrides = {{"seed_resolution_m", "0.1"}};
  e["supervoxel"].sim_min_accuracy = 0.2;
  e["supervoxel"].mosd_overrides = {{"seed_resolution_m", "0.1"}};
  // Same-coloured box front and top with a smooth normal transition at the edge join
  // through the hybrid case (3) at the default epsilon_2; 0.01 keeps them apart. On the
  // simulator (one carton colour) case (1) joins touching cartons.
  e["color_region_growing"].planes = all;
  e["color_region_growing"].overrides = {{"colour_loose", "0.01"}};
  e["color_region_growing"].sim_min_accuracy = 0.1;
  e["graph_segmentation"].planes = all;
  // With the simulator's colour noise and shading (sim::SimParams) the colour term cuts
  // cartons into pieces: 26 % on this 150-profile scan (64 % on clean colour at 300 profiles).
  e["graph_segmentation"].sim_min_accuracy = 0.2;
  e["grg"].planes = all;
  e["grg"].unorganised = false;
  // The thesis's method finds the surfaces that face along its axis only: the wall and the
  // two box fronts (box B is turned 20 deg: |cos| = 0.94 >= 0.90). On the simulator its
  // z-normal criterion alone cannot cut between touching cartons (a 2 cm normal barely tilts
  // across the groove), so it merges the wall: no accuracy floor.
  e["segment_growing"].planes = {1, 3, 5};
  e["segment_growing"].overrides = {{"axis", "0"}, {"majority_filter", "false"}};
  e["segment_growing"].sim_min_accuracy = 0.0;
  return e;
}

const std::map<std::string, Expectation>& Expectations() {
  static const std::map<std::string, Expectation> e = MakeExpectations();
  return e;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(std::abs(a.normalized().dot(b.normalized())), 0.0, 1.0)) * 180.0 /
         M_PI;
}

/// Checks that every plane in `want` has a segment with >= min_coverage of its points, >= 85 %
/// of the segment on it, a normal within 2 deg and the true centre within 5 mm of the fitted plane.
void ExpectPlanesRecovered(const std::string& name,
                           const testing::SyntheticScene& scene,
                           const PlaneSegmentation& r,
                           const std::set<uint32_t>& want,
                           double min_coverage) {
  ASSERT_TRUE(r.status.ok()) << name << ": " << r.status.ToString();
  ASSERT_EQ(r.labels.size(), scene.scan.size());
  for (size_t k = 0; k < r.segments.size(); ++k) {
    const auto& s = r.segments[k];
    EXPECT_EQ(s.label, k + 1);
    EXPECT_NEAR(s.plane.normal.norm(), 1.0, 1e-9);
    EXPECT_GT(s.inliers, 0u);
  }
  std::map<std::pair<uint32_t, uint32_t>, size_t> overlap;
  std::map<uint32_t, size_t> truth_size;
  for (size_t i = 0; i < r.labels.size(); ++i) {
    if (scene.truth[i] == 0) {
      EXPECT_EQ(r.labels[i], 0u) << name << ": invalid point " << i << " got a label";
      continue;
    }
    ++truth_size[scene.truth[i]];
    if (r.labels[i] > 0) ++overlap[{scene.truth[i], r.labels[i]}];
  }
  for (uint32_t g : want) {
    uint32_t best = 0;
    size_t best_n = 0;
    for (const auto& [key, n] : overlap)
      if (key.first == g && n > best_n) best = key.second, best_n = n;
    ASSERT_GT(best, 0u) << name << ": plane " << g << " not found";
    const PlaneSegment& s = r.segments[best - 1];
    const auto& rect = scene.rects[g - 1];
    EXPECT_GE(static_cast<double>(best_n) / truth_size[g], min_coverage)
        << name << ": plane " << g << " only " << best_n << " of " << truth_size[g];
    EXPECT_GE(static_cast<double>(best_n) / s.inliers, 0.85)
        << name << ": segment of plane " << g << " has " << s.inliers << " points, " << best_n
        << " on it";
    EXPECT_LT(AngleDeg(s.plane.normal, rect.normal), 2.0) << name << ": plane " << g;
    EXPECT_LT(std::abs(s.plane.Distance(rect.centre)), 0.005) << name << ": plane " << g;
    EXPECT_GT(s.plane.normal.dot(-s.centroid), 0) << name << ": normal not towards the sensor";
    EXPECT_LT(s.rmse_m, 0.003) << name << ": plane " << g;
    EXPECT_GE(s.hull.size(), 3u) << name << ": plane " << g;
    for (const auto& h : s.hull) EXPECT_LT(std::abs(s.plane.Distance(h)), 1e-6);
  }
  EXPECT_GT(r.StageMs("total"), 0.0);
  EXPECT_EQ(r.timing_ms.back().stage, "total");
}

TEST(Segmenters, EveryMethodHasExpectations) {
  for (const auto& m : ListSegmenters())
    EXPECT_TRUE(Expectations().count(m.name)) << m.name << " has no synthetic-scene test";
}

// The upper bounds of each method's cost parameters (docs/segmenters.md, "Cost bounds"), all
// at once, and one value past a bound.
struct CostBound {
  ParamOverrides worst;
  std::pair<std::string, std::string> past;
};

std::map<std::string, CostBound> CostBounds() {
  std::map<std::string, CostBound> b;
  b["ransac"] = {{{"max_planes", "200"},
                  {"max_iterations", "10000"},
                  {"score_sample", "1000"},
                  {"min_inliers", "3"},
                  {"min_remaining_fraction", "0"},
                  {"probability", "0.999999"}},
                 {"max_iterations", "10001"}};
  b["region_growing"] = {{{"neighbours", "100"}, {"normal_radius_m", "0.05"}, {"threads", "256"}},
                         {"neighbours", "101"}};
  b["conditional_euclidean"] = {
      {{"radius_m", "0.025"}, {"normal_radius_m", "0.05"}, {"min_cluster_size", "1"}},
      {"radius_m", "0.026"}};
  b["difference_of_normals"] = {{{"small_radius_m", "0.05"},
                                 {"large_radius_m", "0.15"},
                                 {"cluster_tolerance_m", "0.025"},
                                 {"threshold", "1"},
                                 {"min_cluster_size", "1"}},
                                {"large_radius_m", "0.16"}};
  b["supervoxel"] = {{{"voxel_resolution_m", "0.008"}, {"seed_resolution_m", "4"}},
                     {"voxel_resolution_m", "0.007"}};
  b["color_region_growing"] = {{{"neighbours", "100"}, {"radius_m", "0.05"}}, {"radius_m", "0.06"}};
  b["grg"] = {{{"mask_radius", "12"}, {"mask_frame_step", "1"}, {"mask_point_step", "2"}},
              {"mask_radius", "33"}};
  b["graph_segmentation"] = {{{"normal_radius_m", "0.05"}, {"edge_cut_m", "10"}},
                             {"normal_radius_m", "0.06"}};
  b["segment_growing"] = {
      {{"neighbours", "100"}, {"majority_radius_m", "0.2"}, {"normal_radius_m", "0.05"}},
      {"majority_radius_m", "0.3"}};
  return b;
}

TEST(Segmenters, AtTheirCostBoundsFinishWithAValidResult) {
  const auto scene = testing::MakeSyntheticScene();
  const auto bounds = CostBounds();
  for (const auto& m : ListSegmenters()) {
    SCOPED_TRACE(m.name);
    ASSERT_TRUE(bounds.count(m.name)) << "no cost bounds tested";
    const CostBound& b = bounds.at(m.name);
    const PlaneSegmentation r = RunSegmenter(m.name, scene.scan, b.worst);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    ASSERT_EQ(r.labels.size(), scene.scan.size());
    EXPECT_GT(r.labelled_points, 0u);
    for (uint32_t l : r.labels) ASSERT_LE(l, r.segments.size());
    const Status past = CheckSegmenterParams(m.name, {b.past});
    EXPECT_EQ(past.code(), StatusCode::kOutOfRange);
    EXPECT_EQ(past.message().rfind(m.name + "." + b.past.first + " = " + b.past.second, 0), 0u)
        << past.message();
  }
}

TEST(Segmenters, JointCostBoundsNameTheirFields) {
  EXPECT_EQ(CheckSegmenterParams("ransac", {{"max_iterations", "10000"}}).message(),
            "ransac.max_iterations = 10000 with max_planes = 100 and score_sample = 20000 scores "
            "2e+10 points, must be <= 2e+09");
  EXPECT_EQ(
      CheckSegmenterParams("grg", {{"mask_radius", "16"}, {"mask_frame_step", "1"}}).message(),
      "grg.mask_radius = 16 with mask_frame_step = 1 and mask_point_step = 2 makes a mask of "
      "544 points, must be <= 320");
  EXPECT_EQ(CheckSegmenterParams("supervoxel", {{"voxel_resolution_m", "0.008"}}).message(),
            "supervoxel.seed_resolution_m = 5, must be <= 500 x voxel_resolution_m (0.008)");
}

TEST(Segmenters, RecoverTheKnownPlanesOfASyntheticOrganisedScene) {
  const auto scene = testing::MakeSyntheticScene();
  for (const auto& m : ListSegmenters()) {
    SCOPED_TRACE(m.name);
    const auto& e = Expectations().at(m.name);
    const PlaneSegmentation r = RunSegmenter(m.name, scene.scan, e.overrides);
    EXPECT_EQ(r.method, m.name);
    ExpectPlanesRecovered(m.name, scene, r, e.planes, e.min_coverage);
  }
}

TEST(Segmenters, RecoverTheKnownPlanesOfTheSameSceneUnorganised) {
  const auto scene = testing::Unorganised(testing::MakeSyntheticScene());
  ASSERT_FALSE(scene.scan.IsOrganised());
  for (const auto& m : ListSegmenters()) {
    const auto& e = Expectations().at(m.name);
    if (!e.unorganised) continue;
    SCOPED_TRACE(m.name);
    ExpectPlanesRecovered(m.name, scene, RunSegmenter(m.name, scene.scan, e.overrides), e.planes,
                          e.min_coverage);
  }
}

TEST(Segmenters, OrganisedOnlyMethodsSaySoOnUnorganisedInput) {
  const auto scene = testing::Unorganised(testing::MakeSyntheticScene(60, 80));
  int organised_only = 0;
  for (const auto& m : ListSegmenters()) {
    if (!m.needs_organised) continue;
    ++organised_only;
    const PlaneSegmentation r = RunSegmenter(m.name, scene.scan);
    EXPECT_EQ(r.status.code(), StatusCode::kFailedPrecondition) << m.name;
    EXPECT_NE(r.status.message().find("organised"), std::string::npos) << r.status.message();
    EXPECT_TRUE(r.labels.empty()) << m.name;
  }
  EXPECT_GE(organised_only, 1);
}

TEST(Segmenters, EmptyAndAllNaNInputGiveNoSegments) {
  Scan empty;
  Scan nan_organised = Scan::Organised(20, 30);
  nan_organised.rgb.assign(nan_organised.size(), Rgb{});
  Scan nan_unorganised = Scan::Unorganised(50);
  nan_unorganised.rgb.assign(50, Rgb{});
  for (const auto& m : ListSegmenters()) {
    for (const Scan* s : {&empty, &nan_organised, &nan_unorganised}) {
      const PlaneSegmentation r = RunSegmenter(m.name, *s);
      ASSERT_TRUE(r.status.ok()) << m.name << ": " << r.status.ToString();
      EXPECT_EQ(r.labels.size(), s->size()) << m.name;
      EXPECT_TRUE(r.segments.empty()) << m.name;
      EXPECT_EQ(r.labelled_points, 0u) << m.name;
      EXPECT_EQ(r.valid_points, 0u) << m.name;
      for (uint32_t l : r.labels) EXPECT_EQ(l, 0u);
    }
  }
}

TEST(Segmenters, ColourMethodsRefuseColourlessInputClearly) {
  auto scene = testing::MakeSyntheticScene(60, 80);
  scene.scan.rgb.clear();
  int colour_methods = 0;
  for (const auto& m : ListSegmenters()) {
    const PlaneSegmentation r = RunSegmenter(m.name, scene.scan);
    if (m.needs_colour) {
      ++colour_methods;
      EXPECT_EQ(r.status.code(), StatusCode::kFailedPrecondition) << m.name;
      EXPECT_NE(r.status.message().find("needs colour"), std::string::npos) << r.status.message();
      EXPECT_TRUE(r.labels.empty());
    } else {
      EXPECT_TRUE(r.status.ok()) << m.name << ": " << r.status.ToString();
    }
  }
  EXPECT_GE(colour_methods, 1);
}

TEST(Segmenters, ResultsDoNotDependOnTheThreadCount) {
  const auto scene = testing::MakeSyntheticScene(80, 100);
  for (const auto& m : ListSegmenters()) {
    bool has_threads = false;
    for (const auto& p : m.params) has_threads |= p.name == "threads";
    if (!has_threads) continue;
    const auto a = RunSegmenter(m.name, scene.scan, {{"threads", "1"}});
    const auto b = RunSegmenter(m.name, scene.scan, {{"threads", "2"}});
    ASSERT_TRUE(a.status.ok() && b.status.ok()) << m.name;
    EXPECT_EQ(a.labels, b.labels) << m.name;
  }
}

TEST(Segmenters, RunOnTheSimulatorAndScoreAgainstItsPlaneLabels) {
  const auto& preset = sim::DefaultPreset();
  sim::SimParams sp = sim::ParamsForPreset(preset);
  sp.sweep.profiles = 150;
  sp.colour = true;
  auto sim = sim::Simulate(sim::BuildScene(preset, 3), sp, 3);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  for (const auto& m : ListSegmenters()) {
    const PlaneSegmentation r = RunSegmenter(m.name, sim->scan);
    ASSERT_TRUE(r.status.ok()) << m.name << ": " << r.status.ToString();
    EXPECT_GE(r.segments.size(), 1u) << m.name;
    const auto metrics = EvaluateSegmentation(r.labels, sim->truth.plane_label);
    ASSERT_TRUE(metrics.status.ok());
    // Loose floors: this guards against breakage; docs/segmenters.md has the measured figures.
    EXPECT_GE(metrics.pointwise_accuracy, Expectations().at(m.name).sim_min_accuracy) << m.name;
  }
}

TEST(Segmenters, RunOnTheRealLms400TableScene) {
  auto scan = ReadScan(testing::RealDataFile("table_scene_lms400_downsampled.pcd"));
  ASSERT_TRUE(scan.ok()) << scan.status().ToString();
  ASSERT_FALSE(scan->HasRgb());
  for (const auto& m : ListSegmenters()) {
    const PlaneSegmentation r = RunSegmenter(m.name, *scan);
    if (m.needs_colour || m.needs_organised) {  // the file is unorganised and colour-less
      EXPECT_EQ(r.status.code(), StatusCode::kFailedPrecondition) << m.name;
      continue;
    }
    ASSERT_TRUE(r.status.ok()) << m.name << ": " << r.status.ToString();
    ASSERT_FALSE(r.segments.empty()) << m.name;
    // The largest segment is the floor: normal (0, 0.88, 0.48) in this file's frame (RANSAC and
    // region growing agree to 0.5 deg); segment_growing's majority filter adds the clutter
    // standing on it, hence the loose RMSE bound.
    EXPECT_LT(AngleDeg(r.segments[0].plane.normal, {0.0, 0.876, 0.482}), 5.0) << m.name;
    EXPECT_LT(r.segments[0].rmse_m, 0.025) << m.name;
    EXPECT_GT(r.segments[0].inliers, 10000u) << m.name;
  }
}

/// Every second row and column of an organised scan, attributes kept.
Scan Subsample2(const Scan& in) {
  const int rows = in.rows() / 2, cols = in.cols() / 2;
  Scan out = Scan::Organised(rows, cols);
  if (in.HasRgb()) out.rgb.resize(out.size());
  if (in.HasLabel()) out.label.resize(out.size());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(2 * r) * in.cols() + 2 * c;
      const size_t o = static_cast<size_t>(r) * cols + c;
      if (in.HasRgb()) out.rgb[o] = in.rgb[i];
      if (in.HasLabel()) out.label[o] = in.label[i];
      if (!in.IsValid(i)) continue;
      (*out.points)[o] = (*in.points)[i];
      out.status[o] = ReturnStatus::kValid;
    }
  return out;
}

TEST(Segmenters, RunOnTheRealMosdScanWithItsLabels) {
  auto full = ReadScan(testing::RealDataFile("mOSD_learn21_stacked_boxes.pcd"));
  ASSERT_TRUE(full.ok()) << full.status().ToString();
  ASSERT_TRUE(full->IsOrganised() && full->HasRgb() && full->HasLabel());
  const Scan scan = Subsample2(*full);
  for (const auto& m : ListSegmenters()) {
    const PlaneSegmentation r =
        RunSegmenter(m.name, scan, Expectations().at(m.name).mosd_overrides);
    ASSERT_TRUE(r.status.ok()) << m.name << ": " << r.status.ToString();
    EXPECT_FALSE(r.segments.empty()) << m.name;
    const auto metrics = EvaluateSegmentation(r.labels, scan.label);
    ASSERT_TRUE(metrics.status.ok()) << m.name;
    // mOSD labels objects, not planes: a box is one truth label but 2-3 planes, so
    // over-segmentation is expected; the table (the largest truth region) must be found.
    EXPECT_GT(metrics.pointwise_accuracy, 0.3) << m.name;
  }
}

}  // namespace
}  // namespace stevedore

namespace stevedore {
namespace {

// DoN takes radius normals at both scales (001 eq. 4) and clusters over a radius graph on
// organised and unorganised scans alike, through the grid or a k-d tree: the same points must
// give the same partition either way.
TEST(Segmenters, DifferenceOfNormalsIsTheSameOnTheGridAndOnTheUnorganisedCopy) {
  const auto organised = testing::MakeSyntheticScene();
  const auto flat = testing::Unorganised(organised);
  const auto& e = Expectations().at("difference_of_normals");
  const PlaneSegmentation a = RunSegmenter("difference_of_normals", organised.scan, e.overrides);
  const PlaneSegmentation b = RunSegmenter("difference_of_normals", flat.scan, e.overrides);
  ASSERT_TRUE(a.status.ok() && b.status.ok());
  std::vector<uint32_t> a_flat;  // organised labels in the unorganised copy's point order
  for (size_t i = 0; i < organised.scan.size(); ++i)
    if (organised.scan.IsValid(i)) a_flat.push_back(a.labels[i]);
  ASSERT_EQ(a_flat.size(), b.labels.size());
  EXPECT_EQ(a.segments.size(), b.segments.size());
  EXPECT_EQ(a.labelled_points, b.labelled_points);
  const auto ab = EvaluateSegmentation(a_flat, b.labels),
             ba = EvaluateSegmentation(b.labels, a_flat);
  ASSERT_TRUE(ab.status.ok() && ba.status.ok());
  EXPECT_GE(ab.pointwise_accuracy, 0.999);
  EXPECT_GE(ba.pointwise_accuracy, 0.999);
}

}  // namespace
}  // namespace stevedore
