// Regridding an unorganised sweep: the simulator's grid comes back cell for cell from the
// points alone, in any order, for tilt and linear sweeps; clouds that are no single sweep are
// left as they are with the reason; detection on the regridded cloud finds the organised
// scan's boxes and labels the input's points.
#include "vision/detect/regrid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "sim/output.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/detect/detect.hpp"

namespace stevedore {
namespace {

Scan Simulated(const char* preset_name, int profiles, bool linear = false) {
  auto preset = sim::FindPreset(preset_name);
  EXPECT_TRUE(preset.ok());
  sim::SimParams sp = sim::ParamsForPreset(*preset);
  sp.sweep.profiles = profiles;
  if (linear) {
    sp.sweep.kind = sim::SweepParams::Kind::kLinear;
    sp.sweep.start = -0.9, sp.sweep.end = 0.5;
  }
  auto r = sim::Simulate(sim::BuildScene(*preset, 1), sp, 1);
  EXPECT_TRUE(r.ok()) << r.status().message();
  return r.ok() ? r->scan : Scan{};
}

Scan Shuffled(const Scan& grid, uint64_t seed) {
  return sim::Unorganise(grid, sim::ShuffledValidIndices(grid, seed));
}

/// The regridded cloud holds every valid cell of `grid` at its row and column (shifted by the
/// empty rows and columns at the border, which a cloud cannot know of), with its point and
/// intensity, and nothing else.
void ExpectSameGrid(const Scan& grid, const RegridResult& r) {
  ASSERT_TRUE(r.applied) << r.reason;
  int r0 = grid.rows(), c0 = grid.cols(), r1 = -1, c1 = -1;
  for (int row = 0; row < grid.rows(); ++row)
    for (int col = 0; col < grid.cols(); ++col)
      if (grid.IsValid(static_cast<size_t>(row) * grid.cols() + col))
        r0 = std::min(r0, row), r1 = std::max(r1, row), c0 = std::min(c0, col),
        c1 = std::max(c1, col);
  ASSERT_EQ(r.scan.rows(), r1 - r0 + 1);
  ASSERT_EQ(r.scan.cols(), c1 - c0 + 1);
  EXPECT_EQ(r.dropped, 0u);
  size_t mismatches = 0;
  for (int row = r0; row <= r1; ++row)
    for (int col = c0; col <= c1; ++col) {
      const size_t a = static_cast<size_t>(row) * grid.cols() + col;
      const size_t b = static_cast<size_t>(row - r0) * r.scan.cols() + (col - c0);
      if (grid.IsValid(a) != r.scan.IsValid(b)) {
        ++mismatches;
        continue;
      }
      if (!grid.IsValid(a)) continue;
      const auto& p = (*grid.points)[a];
      const auto& q = (*r.scan.points)[b];
      mismatches +=
          p.x != q.x || p.y != q.y || p.z != q.z || grid.intensity[a] != r.scan.intensity[b];
    }
  EXPECT_EQ(mismatches, 0u);
}

TEST(Regrid, TiltSweepComesBackCellForCellInAnyOrder) {
  const Scan grid = Simulated("real_uniform", 300);
  const RegridResult in_order = RegridScan(sim::Unorganise(grid, sim::ValidIndices(grid)));
  EXPECT_EQ(in_order.sweep, "tilt");
  ExpectSameGrid(grid, in_order);
  const RegridResult shuffled = RegridScan(Shuffled(grid, 7));
  ExpectSameGrid(grid, shuffled);
  ASSERT_EQ(shuffled.scan.profiles.size(), static_cast<size_t>(shuffled.scan.rows()));
  // Rows keep the sweep's order: the tilt grows from the first profile to the last.
  EXPECT_LT(shuffled.scan.profiles.front().sweep_angle_rad,
            shuffled.scan.profiles.back().sweep_angle_rad);
}

TEST(Regrid, LinearSweepComesBackWithItsPositions) {
  const Scan grid = Simulated("standard", 200, /*linear=*/true);
  const RegridResult r = RegridScan(Shuffled(grid, 3));
  EXPECT_EQ(r.sweep, "linear");
  ExpectSameGrid(grid, r);
  // The viewpoint of a linear sweep's row is its position (the normals orient towards it).
  for (const ProfileInfo& info : r.scan.profiles) EXPECT_TRUE(std::isfinite(info.sweep_position_m));
}

TEST(Regrid, AProfileWithoutAValidPointBecomesAnEmptyRow) {
  Scan grid = Simulated("standard", 200);
  const int row = 100;
  for (int col = 0; col < grid.cols(); ++col)
    grid.Invalidate(static_cast<size_t>(row) * grid.cols() + col, ReturnStatus::kNoEcho);
  const RegridResult r = RegridScan(Shuffled(grid, 5));
  EXPECT_EQ(r.empty_profiles, 1);
  ExpectSameGrid(grid, r);
}

TEST(Regrid, CloudsThatAreNoSingleSweepAreLeftAsTheyAre) {
  const Scan grid = Simulated("standard", 200);
  const Scan cloud = sim::Unorganise(grid, sim::ValidIndices(grid));
  // Moved into another frame: the rays no longer pass through the origin.
  Scan moved = cloud;
  for (auto& p : *moved.points) p.x += 0.1f, p.y += 0.05f;
  const RegridResult a = RegridScan(moved);
  EXPECT_FALSE(a.applied);
  EXPECT_NE(a.reason.find("beam lattice"), std::string::npos) << a.reason;
  // Coordinates rounded to 1 mm, as a text file might: off the lattice.
  Scan rounded = cloud;
  for (auto& p : *rounded.points)
    p.x = std::round(p.x * 1000) / 1000, p.y = std::round(p.y * 1000) / 1000,
    p.z = std::round(p.z * 1000) / 1000;
  const RegridResult b = RegridScan(rounded);
  EXPECT_FALSE(b.applied) << "rounded coordinates were regridded";
  // Two sweeps in one cloud: every cell claimed twice.
  Scan twice = sim::Unorganise(grid, [&] {
    std::vector<size_t> k = sim::ValidIndices(grid);
    const size_t n = k.size();
    for (size_t j = 0; j < n; ++j) k.push_back(k[j]);
    return k;
  }());
  const RegridResult c = RegridScan(twice);
  EXPECT_FALSE(c.applied);
  EXPECT_NE(c.reason.find("taken"), std::string::npos) << c.reason;
}

TEST(Regrid, NotForAGridNorWhenSwitchedOff) {
  EXPECT_EQ(RegridScan(Scan::Organised(4, 4)).reason, "the scan is organised");
  RegridParams p;
  p.enabled = false;
  const RegridResult r = RegridScan(Scan::Unorganised(10), p);
  EXPECT_TRUE(r.status.ok());
  EXPECT_FALSE(r.applied);
  EXPECT_EQ(r.reason, "disabled");
}

TEST(Regrid, BadParametersAreRefused) {
  RegridParams p;
  p.profile_tolerance = 0;
  const RegridResult r = RegridScan(Scan::Unorganised(10), p);
  EXPECT_FALSE(r.status.ok());
  EXPECT_NE(r.status.message().find("regrid.profile_tolerance"), std::string::npos);
}

// The point of regridding: a shuffled realistic sweep gives the organised scan's boxes (the
// range walk is estimated on the grid), and every input point carries its box's label.
TEST(Regrid, DetectionOnAShuffledSweepFindsTheOrganisedBoxes) {
  const Scan grid = Simulated("real_uniform", 700);
  const std::vector<size_t> keep = sim::ShuffledValidIndices(grid, 11);
  const Scan cloud = sim::Unorganise(grid, keep);
  const Detection a = DetectBoxes(grid);
  const Detection b = DetectBoxes(cloud);
  ASSERT_TRUE(a.status.ok()) << a.status.message();
  ASSERT_TRUE(b.status.ok()) << b.status.message();
  EXPECT_TRUE(b.regrid.applied) << b.regrid.reason;
  EXPECT_TRUE(b.regrid.scan.empty());  // released
  EXPECT_EQ(a.range_walk.applied, b.range_walk.applied);
  ASSERT_EQ(a.boxes.size(), b.boxes.size());
  ASSERT_GT(a.boxes.size(), 10u);
  for (size_t k = 0; k < a.boxes.size(); ++k)
    EXPECT_LT((a.boxes[k].center - b.boxes[k].center).norm(), 0.002) << "box " << a.boxes[k].id;
  ASSERT_EQ(b.point_labels.size(), cloud.size());
  size_t differ = 0;
  for (size_t j = 0; j < keep.size(); ++j) differ += a.point_labels[keep[j]] != b.point_labels[j];
  EXPECT_EQ(differ, 0u);
}

}  // namespace
}  // namespace stevedore
