#include "vision/normals/normals.hpp"

#include <gtest/gtest.h>
#include <pcl/features/normal_3d.h>
#include <pcl/search/kdtree.h>

#include <cmath>
#include <cstring>
#include <random>

namespace stevedore {
namespace {

double AngleDeg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0f, 1.0f)) * 180.0 / M_PI;
}

/// An organised grid on the plane through (2, 0, 0) with the given normal, as a line scanner
/// would see it: rows x cols cells 3 mm apart, Gaussian noise along the normal.
Scan PlaneScan(const Eigen::Vector3f& normal, int rows, int cols, float noise, uint32_t seed) {
  Scan scan = Scan::Organised(rows, cols);
  const Eigen::Vector3f n = normal.normalized();
  Eigen::Vector3f a = n.cross(Eigen::Vector3f::UnitZ());
  if (a.norm() < 1e-3f) a = n.cross(Eigen::Vector3f::UnitY());
  a.normalize();
  const Eigen::Vector3f b = n.cross(a);
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0, noise);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const Eigen::Vector3f p = Eigen::Vector3f(2, 0, 0) + (c - cols / 2) * 0.003f * a +
                                (r - rows / 2) * 0.003f * b + g(rng) * n;
      const size_t i = static_cast<size_t>(r) * cols + c;
      (*scan.points)[i] = pcl::PointXYZ(p.x(), p.y(), p.z());
      scan.status[i] = ReturnStatus::kValid;
    }
  return scan;
}

Scan Flatten(const Scan& organised) {
  Scan flat = Scan::Unorganised(organised.size());
  for (size_t i = 0; i < organised.size(); ++i) (*flat.points)[i] = (*organised.points)[i];
  return flat;
}

TEST(NormalParams, DefaultsValidateAndBadValuesNameTheField) {
  EXPECT_TRUE(NormalParams{}.Validate().ok());
  NormalParams p;
  p.radius_m = 0;
  EXPECT_NE(p.Validate().message().find("normals.radius_m = 0"), std::string::npos);
  p = {};
  p.samples_per_axis = 4;
  EXPECT_NE(p.Validate().message().find("normals.samples_per_axis = 4"), std::string::npos);
  EXPECT_FALSE(EstimateNormals(Scan::Organised(4, 4), p).status.ok());
}

TEST(Normals, OrganisedPlaneIsAccurateUnitAndFacesTheSensor) {
  const Eigen::Vector3f truth = Eigen::Vector3f(-1, 0.3, 0.2).normalized();  // towards origin
  const Scan scan = PlaneScan(truth, 60, 80, 0.0008f, 1);
  auto n = EstimateNormalsOrganised(scan);
  ASSERT_TRUE(n.status.ok()) << n.status.ToString();
  EXPECT_EQ(n.estimated, scan.size());
  // Interior points have their whole 2 cm neighbourhood; at the border of the grid only a
  // quarter of it, so noise tilts them more.
  double worst_inside = 0, worst_border = 0, sum_inside = 0;
  int n_inside = 0;
  for (int r = 0; r < 60; ++r)
    for (int c = 0; c < 80; ++c) {
      const size_t i = static_cast<size_t>(r) * 80 + c;
      ASSERT_NEAR(n.normal[i].norm(), 1.0f, 1e-4f);
      const bool inside = r >= 7 && r < 53 && c >= 7 && c < 73;
      (inside ? worst_inside : worst_border) =
          std::max(inside ? worst_inside : worst_border, AngleDeg(n.normal[i], truth));
      if (inside) {
        EXPECT_LT(n.curvature[i], 0.01f);
        sum_inside += AngleDeg(n.normal[i], truth);
        ++n_inside;
      }
    }
  // The stencil samples about 13 of the ~140 points within 2 cm (that is its speed), so a
  // normal is noisier than a full fit: measured mean 1.7 deg, worst 5.8 deg at 0.8 mm noise.
  EXPECT_LT(sum_inside / n_inside, 2.0);
  EXPECT_LT(worst_inside, 8.0);
  EXPECT_LT(worst_border, 15.0);
}

TEST(Normals, ThreadCountDoesNotChangeTheResult) {
  const Scan scan = PlaneScan(Eigen::Vector3f(-1, 0, 0), 40, 50, 0.001f, 2);
  NormalParams one, two;
  one.threads = 1;
  two.threads = 2;
  auto a = EstimateNormals(scan, one), b = EstimateNormals(scan, two);
  ASSERT_TRUE(a.status.ok() && b.status.ok());
  for (size_t i = 0; i < scan.size(); ++i) EXPECT_EQ(a.normal[i], b.normal[i]);
}

TEST(Normals, UnorganisedAgreesWithOrganisedAndWithPcl) {
  const Eigen::Vector3f truth = Eigen::Vector3f(-1, -0.2, 0.4).normalized();
  const Scan scan = PlaneScan(truth, 40, 40, 0.0008f, 3);
  auto organised = EstimateNormalsOrganised(scan);
  auto flat = EstimateNormalsUnorganised(Flatten(scan));
  ASSERT_TRUE(organised.status.ok() && flat.status.ok());
  // PCL's NormalEstimation with the same radius is the reference.
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(scan.points);
  ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  ne.setRadiusSearch(NormalParams{}.radius_m);
  ne.setViewPoint(0, 0, 0);
  pcl::PointCloud<pcl::Normal> reference;
  ne.compute(reference);
  for (int r = 0; r < 40; ++r)
    for (int c = 0; c < 40; ++c) {
      const size_t i = static_cast<size_t>(r) * 40 + c;
      const Eigen::Vector3f ref = reference[i].getNormalVector3fMap();
      // Same neighbourhood, same plane fit: equal up to float rounding.
      EXPECT_LT(AngleDeg(flat.normal[i], ref), 0.05);
      // The organised stencil samples the neighbourhood (see above).
      if (r >= 7 && r < 33 && c >= 7 && c < 33) {
        EXPECT_LT(AngleDeg(organised.normal[i], ref), 8.0);
      }
    }
}

// Two faces meeting at a 90 deg edge rounded with r = 8 mm, seen from the origin.
TEST(Normals, RoundedEdgeFlatPartsStayAccurateAndTheEdgeBends) {
  const int rows = 40, cols = 120;
  Scan scan = Scan::Organised(rows, cols);
  const float r = 0.008f;
  std::vector<float> s_of(cols);
  for (int c = 0; c < cols; ++c) {
    // Arc length along the profile, the edge's rounding in the middle.
    const float s = (c - cols / 2) * 0.002f;
    s_of[static_cast<size_t>(c)] = s;
    const float arc = r * static_cast<float>(M_PI) / 2;
    Eigen::Vector2f q;  // (x, y) in the profile plane; front face x = 2, side face y = 0
    if (s < 0)
      q = {2.0f, -s + r};  // front face, normal -x
    else if (s < arc)
      q = {2.0f + r - r * std::cos(s / r), r - r * std::sin(s / r)};
    else
      q = {2.0f + r + (s - arc), 0.0f};  // side face, normal -y
    for (int row = 0; row < rows; ++row) {
      const size_t i = static_cast<size_t>(row) * cols + c;
      (*scan.points)[i] = pcl::PointXYZ(q.x(), q.y() - 0.05f, (row - rows / 2) * 0.002f);
      scan.status[i] = ReturnStatus::kValid;
    }
  }
  auto n = EstimateNormals(scan);
  ASSERT_TRUE(n.status.ok());
  const int row = rows / 2;
  for (int c = 0; c < cols; ++c) {
    const size_t i = static_cast<size_t>(row) * cols + c;
    const float s = s_of[static_cast<size_t>(c)];
    if (s < -0.03f) {
      EXPECT_LT(AngleDeg(n.normal[i], {-1, 0, 0}), 1.0) << "front, s = " << s;
    }
    if (s > 0.045f) {
      EXPECT_LT(AngleDeg(n.normal[i], {0, 1, 0}), 1.0) << "side, s = " << s;
    }
  }
  const size_t apex = static_cast<size_t>(row) * cols + cols / 2 + 3;  // middle of the arc
  EXPECT_GT(AngleDeg(n.normal[apex], {-1, 0, 0}), 20.0);
  EXPECT_GT(AngleDeg(n.normal[apex], {0, 1, 0}), 20.0);
  EXPECT_GT(n.curvature[apex], 0.01f) << "the rounded edge is not flat";
}

TEST(Normals, EmptyAndAllNanGiveNoNormals) {
  auto empty = EstimateNormals(Scan::Unorganised(0));
  ASSERT_TRUE(empty.status.ok());
  EXPECT_EQ(empty.estimated, 0u);
  auto nan = EstimateNormals(Scan::Organised(10, 10));
  ASSERT_TRUE(nan.status.ok());
  EXPECT_EQ(nan.estimated, 0u);
  for (const auto& v : nan.normal) EXPECT_TRUE(std::isnan(v.x()));
  auto nan_flat = EstimateNormals(Scan::Unorganised(50));
  ASSERT_TRUE(nan_flat.status.ok());
  EXPECT_EQ(nan_flat.estimated, 0u);
}

TEST(Normals, NeighboursAcrossADepthJumpAreRejected) {
  // Left half at x = 2.0, right half at x = 2.1: a step, both halves planar facing -x.
  Scan scan = PlaneScan(Eigen::Vector3f(-1, 0, 0), 30, 60, 0.0f, 4);
  for (int r = 0; r < 30; ++r)
    for (int c = 30; c < 60; ++c) (*scan.points)[static_cast<size_t>(r) * 60 + c].x += 0.1f;
  auto n = EstimateNormals(scan);
  ASSERT_TRUE(n.status.ok());
  for (size_t i = 0; i < scan.size(); ++i)
    EXPECT_LT(AngleDeg(n.normal[i], {-1, 0, 0}), 0.5) << "point " << i << " mixed the two sides";
}

}  // namespace
}  // namespace stevedore

namespace stevedore {
namespace {

// A plane with a 2 cm step (less than both radii, so the stencil's spacing sees it), a tilted
// half and holes: the grid radius search must find exactly the neighbours of a radius search.
TEST(Normals, RadiusOrganisedEqualsTheRadiusSearch) {
  const int rows = 60, cols = 80;
  Scan scan = PlaneScan(Eigen::Vector3f(-1, 0.1f, 0.05f), rows, cols, 0.0005f, 9);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      auto& p = (*scan.points)[static_cast<size_t>(r) * cols + c];
      if (c >= 40) p.x += 0.02f;
      if (r >= 45) p.x += 0.004f * static_cast<float>(r - 45);  // a second face, bent 53 deg
      if ((r * 7 + c * 3) % 23 == 0)
        scan.Invalidate(static_cast<size_t>(r) * cols + c, ReturnStatus::kNoEcho);
    }
  for (const double radius : {0.015, 0.075}) {
    SCOPED_TRACE(radius);
    NormalParams p;
    p.radius_m = radius;
    p.max_stencil_half = 64;
    auto grid = EstimateRadiusNormalsOrganised(scan, p);
    auto search = EstimateNormalsUnorganised(scan, p);
    auto stencil = EstimateNormalsOrganised(scan, p);
    ASSERT_TRUE(grid.status.ok() && search.status.ok() && stencil.status.ok());
    EXPECT_TRUE(grid.organised_path);
    EXPECT_EQ(grid.estimated, search.estimated);
    double worst = 0, worst_stencil = 0;
    for (size_t i = 0; i < scan.size(); ++i) {
      ASSERT_EQ(std::isfinite(grid.normal[i].x()), std::isfinite(search.normal[i].x())) << i;
      if (!std::isfinite(search.normal[i].x())) continue;
      EXPECT_NEAR(grid.normal[i].norm(), 1.0f, 1e-5f);
      worst = std::max(worst, AngleDeg(grid.normal[i], search.normal[i]));
      EXPECT_NEAR(grid.curvature[i], search.curvature[i], 1e-4f) << i;
      if (std::isfinite(stencil.normal[i].x()))
        worst_stencil = std::max(worst_stencil, AngleDeg(stencil.normal[i], search.normal[i]));
    }
    EXPECT_LT(worst, 0.05);  // same neighbourhood, same fit: float rounding only
    // The scene does exercise the case: beside the 2 cm step the sampled stencil shrinks to a
    // few cells, far from a 7.5 cm radius search.
    if (radius > 0.05) {
      EXPECT_GT(worst_stencil, 1.0);
    }
  }
}

TEST(Normals, RadiusOrganisedNeedsAnOrganisedScanAndValidParams) {
  EXPECT_EQ(EstimateRadiusNormalsOrganised(Scan::Unorganised(10)).status.code(),
            StatusCode::kFailedPrecondition);
  NormalParams p;
  p.radius_m = 0;
  EXPECT_EQ(EstimateRadiusNormalsOrganised(Scan::Organised(4, 4), p).status.code(),
            StatusCode::kOutOfRange);
  auto nan = EstimateRadiusNormalsOrganised(Scan::Organised(4, 4));
  ASSERT_TRUE(nan.status.ok());
  EXPECT_EQ(nan.estimated, 0u);
  for (const auto& n : nan.normal) EXPECT_TRUE(std::isnan(n.x()));
}

}  // namespace
}  // namespace stevedore

namespace stevedore {
namespace {

/// Bit patterns: NaN == NaN, and -0 != +0.
bool SameBits(float a, float b) { return std::memcmp(&a, &b, sizeof(float)) == 0; }

/// EstimateNormalsOrganised equals the point-by-point reference, bit for bit at every point.
void ExpectSameAsPointwise(const Scan& scan, const NormalParams& params) {
  auto fast = EstimateNormalsOrganised(scan, params);
  auto reference = EstimateNormalsOrganisedPointwise(scan, params);
  ASSERT_TRUE(fast.status.ok() && reference.status.ok());
  EXPECT_EQ(fast.estimated, reference.estimated);
  size_t differ = 0;
  for (size_t i = 0; i < scan.size(); ++i) {
    bool same = SameBits(fast.curvature[i], reference.curvature[i]);
    for (int k = 0; k < 3; ++k) same = same && SameBits(fast.normal[i][k], reference.normal[i][k]);
    if (!same && ++differ <= 5)
      ADD_FAILURE() << "point " << i << ": " << fast.normal[i].transpose() << " "
                    << fast.curvature[i] << " vs " << reference.normal[i].transpose() << " "
                    << reference.curvature[i];
  }
  EXPECT_EQ(differ, 0u);
}

// A surface whose point spacing grows across the grid (1.5 -> 9 mm along the columns, 1.5 ->
// 7.5 mm along the rows: stencil steps 4 down to 1) with 0.8 mm range noise, so neighbouring
// points often get different steps; a 3 cm depth jump, a hole, scattered invalid cells, an
// isolated point, a noise-free flat strip and a column count that is not a multiple of the
// four points the organised stencil takes side by side. Its result must be the point-by-point
// reference's, bit for bit, for every point.
TEST(Normals, OrganisedEqualsThePointwiseReferenceBitForBit) {
  const int rows = 70, cols = 83;
  Scan scan = Scan::Organised(rows, cols);
  std::mt19937 rng(11);
  std::normal_distribution<float> noise(0, 0.0008f);
  std::uniform_real_distribution<float> u(0, 1);
  float z = 0;
  for (int r = 0; r < rows; ++r) {
    z += 0.0015f + 0.006f * static_cast<float>(r) / rows;
    float y = 0;
    for (int c = 0; c < cols; ++c) {
      y += 0.0015f + 0.0075f * static_cast<float>(c) / cols;
      const size_t i = static_cast<size_t>(r) * cols + c;
      float x = 2.0f + 0.3f * y * y + 0.1f * z;  // curved, tilted
      if (r < 60) x += noise(rng);               // rows 60.. noise-free
      if (c >= 50 && r >= 30) x += 0.03f;        // depth jump
      (*scan.points)[i] = pcl::PointXYZ(x, y, z);
      const bool hole = r >= 10 && r < 16 && c >= 20 && c < 31;
      const bool isolated = r >= 40 && r < 47 && c >= 5 && c < 12 && !(r == 43 && c == 8);
      if (hole || isolated || u(rng) < 0.07f)
        scan.Invalidate(i, ReturnStatus::kNoEcho);
      else
        scan.status[i] = ReturnStatus::kValid;
    }
  }
  std::vector<NormalParams> variants(6);
  variants[1].samples_per_axis = 3, variants[1].max_stencil_half = 12;
  variants[2].samples_per_axis = 7;
  variants[3].max_stencil_half = 1;  // step 1, samples beyond max_stencil_half
  variants[4].radius_m = 0.035, variants[4].min_neighbours = 9;
  variants[5].threads = 1;
  for (size_t v = 0; v < variants.size(); ++v) {
    SCOPED_TRACE(v);
    auto reference = EstimateNormalsOrganisedPointwise(scan, variants[v]);
    ASSERT_TRUE(reference.status.ok());
    EXPECT_GT(reference.estimated, scan.size() / 10);
    EXPECT_LT(reference.estimated, scan.CountValid());  // some points have too few neighbours
    ExpectSameAsPointwise(scan, variants[v]);
  }
  // A single valid row: every neighbourhood is a line, where the Newton iteration on the
  // characteristic cubic stops at once and the closed form takes over.
  Scan line = Scan::Organised(3, 37);
  for (int c = 0; c < 37; ++c) {
    const size_t i = 37 + static_cast<size_t>(c);
    (*line.points)[i] = pcl::PointXYZ(2.0f, 0.003f * c, 0.0f);
    line.status[i] = ReturnStatus::kValid;
  }
  auto reference = EstimateNormalsOrganisedPointwise(line);
  ASSERT_TRUE(reference.status.ok());
  EXPECT_GT(reference.estimated, 0u);
  ExpectSameAsPointwise(line, {});
}

}  // namespace
}  // namespace stevedore
