#include "vision/detect/range_walk.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace stevedore {
namespace {

constexpr double kWalk = 0.007;  // bias per unit of reflectivity below the board's [m]
constexpr double kBoard = 0.55;  // reflectivity of kraft board
constexpr double kLabel = 0.92, kPrint = 0.12;

/// Reflectivity at (y, z) on the wall: board, two white labels and two dark print blocks.
double Reflectivity(double y, double z) {
  for (double y0 : {0.15, -0.25})
    if (std::abs(y - y0) < 0.05 && std::abs(z - 0.12) < 0.075) return kLabel;
  for (double y0 : {-0.20, 0.05})
    if (std::abs(y - y0) < 0.10 && std::abs(z + 0.15) < 0.04) return kPrint;
  return kBoard;
}

/// An organised sweep of a flat wall 2 m ahead (x forward), 0.8 mm range noise; each range
/// biased by `walk` x (board - reflectivity), RSSI from reflectivity and range (r^-2).
Scan Wall(double walk, bool bend = false) {
  const int rows = 240, cols = 300;
  Scan scan = Scan::Organised(rows, cols);
  scan.intensity.assign(scan.size(), 0.0f);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.0008);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double yaw = (c - cols / 2) * 0.0015, pitch = (r - rows / 2) * 0.0015;
      const Eigen::Vector3d d =
          Eigen::Vector3d(std::cos(pitch) * std::cos(yaw), std::sin(yaw), std::sin(pitch))
              .normalized();
      double range = 2.0 / d.x();
      const Eigen::Vector3d p = range * d;
      double refl = Reflectivity(p.y(), p.z()), cos_i = d.x();
      if (bend && p.y() > 0.25) {
        // A rounded edge: the wall curves away (radius 10 mm), the echo weakens with incidence.
        const double s = std::min(p.y() - 0.25, 0.01);
        range += (0.01 - std::sqrt(0.01 * 0.01 - s * s)) / d.x();
        cos_i *= std::sqrt(std::max(0.05, 1 - (s / 0.01) * (s / 0.01)));
        if (p.y() > 0.26) continue;
      }
      range += walk * (kBoard - refl) + noise(rng);
      const size_t i = static_cast<size_t>(r) * cols + c;
      (*scan.points)[i].getVector3fMap() = (range * d).cast<float>();
      scan.intensity[i] =
          static_cast<float>(std::round(30000 * refl * cos_i * (2.5 / range) * (2.5 / range)));
      scan.status[i] = ReturnStatus::kValid;
    }
  return scan;
}

/// RMS distance [m] of the label's points from the plane x = 2.
double LabelRms(const Scan& scan) {
  double ss = 0;
  int n = 0;
  for (size_t i = 0; i < scan.size(); ++i) {
    if (!scan.IsValid(i)) continue;
    const auto& p = (*scan.points)[i];
    if (Reflectivity(p.y, p.z) != kLabel) continue;
    ss += (p.x - 2.0) * (p.x - 2.0), ++n;
  }
  return std::sqrt(ss / n);
}

TEST(RangeWalk, EstimatesTheBiasOfLabelAndPrintAndTakesItOut) {
  const Scan scan = Wall(kWalk);
  const RangeWalkResult walk = EstimateRangeWalk(scan);
  ASSERT_TRUE(walk.status.ok()) << walk.status.message();
  ASSERT_TRUE(walk.applied) << walk.pairs << " pairs";
  // Amplitudes at 2 m on the plane: the curve at the label and at the print, relative to the
  // board (the median echo).
  auto bias = [&](double refl) {
    return walk.BiasAt(std::log(30000 * refl * std::pow(2.5 / 2.0, 2) * 4.0));
  };
  EXPECT_NEAR(bias(kLabel) - bias(kBoard), kWalk * (kBoard - kLabel), 0.0006);
  EXPECT_NEAR(bias(kPrint) - bias(kBoard), kWalk * (kBoard - kPrint), 0.0008);
  EXPECT_NEAR(bias(kBoard), 0.0, 0.0003);
  EXPECT_GT(LabelRms(scan), 0.0025);                             // the label reads 2.6 mm nearer
  EXPECT_LT(LabelRms(CompensateRangeWalk(scan, walk)), 0.0012);  // back to the noise
}

// Without a bias the curve stays flat, within 0.7 mm where a rounded edge's fading echo is in
// view (0.4 mm without it): the edge's amplitude falls over a curved profile, which the flat-run
// test mostly, not wholly, keeps out.
TEST(RangeWalk, NoBiasGivesAFlatCurve) {
  const RangeWalkResult walk = EstimateRangeWalk(Wall(0.0, /*bend=*/true));
  ASSERT_TRUE(walk.status.ok());
  ASSERT_EQ(walk.knot_bias_m.size(), static_cast<size_t>(RangeWalkParams{}.knots));
  EXPECT_FALSE(walk.applied);  // within the noise: the scan is used as it is
  for (size_t k = 0; k < walk.knot_bias_m.size(); ++k)
    EXPECT_LT(std::abs(walk.knot_bias_m[k]), 0.0007)
        << "knot " << k << " of " << walk.knot_bias_m.size();
}

TEST(RangeWalk, WithoutIntensityOrGridNothingIsEstimated) {
  Scan plain = Wall(kWalk);
  plain.intensity.clear();
  EXPECT_FALSE(EstimateRangeWalk(plain).applied);
  const Scan wall = Wall(kWalk);
  Scan cloud = Scan::Unorganised(wall.size());
  cloud.intensity = wall.intensity;
  for (size_t i = 0; i < wall.size(); ++i) (*cloud.points)[i] = (*wall.points)[i];
  EXPECT_FALSE(EstimateRangeWalk(cloud).applied);
  RangeWalkParams off;
  off.enabled = false;
  EXPECT_FALSE(EstimateRangeWalk(wall, off).applied);
}

TEST(RangeWalk, BadParamsNameTheField) {
  RangeWalkParams p;
  p.knots = 1;
  const RangeWalkResult walk = EstimateRangeWalk(Wall(kWalk), p);
  EXPECT_FALSE(walk.status.ok());
  EXPECT_NE(walk.status.message().find("range_walk.knots"), std::string::npos)
      << walk.status.message();
}

}  // namespace
}  // namespace stevedore
