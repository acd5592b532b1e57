#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "tests/field_count.hpp"
#include "tests/vision/pose_test_faces.hpp"
#include "vision/pose/plane_fit.hpp"
#include "vision/pose/rectangle_fit.hpp"

namespace stevedore {
namespace {

using test::FaceSpec;
using test::MakeFace;
using test::SyntheticFace;

constexpr double kDeg = M_PI / 180.0;

/// Compares a fitted rectangle with the truth, modulo the 90 deg symmetry (at 45 deg either
/// axis is "horizontal-most"): angle error [deg] and size errors [m] of the matched sides.
struct Match {
  double angle_deg, width_err, height_err;
};
Match Compare(const RectangleFitResult& r, const SyntheticFace& f) {
  const double angle = std::atan2(r.x_axis.dot(f.y_axis), r.x_axis.dot(f.x_axis)) / kDeg;
  double d = std::remainder(angle, 180.0);  // x sign is a convention, not an error
  const bool swapped = std::abs(d) > 45.0;
  if (swapped) d = std::remainder(d - 90.0, 180.0);
  const double w = swapped ? f.height : f.width, h = swapped ? f.width : f.height;
  return {std::abs(d), std::abs(r.width - w), std::abs(r.height - h)};
}

TEST(RectangleFitTest, DefaultParamsValidate) { EXPECT_TRUE(RectangleFitParams{}.Validate().ok()); }

TEST(RectangleFitTest, BadParamsNameTheField) {
  auto expect_named = [](RectangleFitParams p, const char* field) {
    const Status s = p.Validate();
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find(field), std::string::npos) << s.message();
  };
  RectangleFitParams p;
  p.trim_fraction = 0.3;
  expect_named(p, "rectangle_fit.trim_fraction");
  p = {};
  p.coverage_cell_m = 0;
  expect_named(p, "rectangle_fit.coverage_cell_m");
  p = {};
  p.up = Eigen::Vector3d::Zero();
  expect_named(p, "rectangle_fit.up");
  p = {};
  p.x_reference = Eigen::Vector3d::Constant(NAN);
  expect_named(p, "rectangle_fit.x_reference");
  p = {};
  p.max_orientation_points = 5;
  expect_named(p, "rectangle_fit.max_orientation_points");
}

// up and x_reference are vectors (frame conventions), the other members have rows.
TEST(RectangleFitTest, EveryNumberHasARowWithItsDefaultInRange) {
  const RectangleFitParams defaults;
  std::set<std::string> members;
  for (const ParamRow<RectangleFitParams>& r : RectangleFitParamTable()) {
    SCOPED_TRACE(r.name);
    members.insert(r.member);
    EXPECT_FALSE(r.description.empty());
    EXPECT_FALSE(r.source.empty());
    EXPECT_TRUE(CheckRow(r, defaults, "").ok());
  }
  EXPECT_EQ(members.size() + 2, testing::FieldCount<RectangleFitParams>());
  RectangleFitParams p;
  p.max_orientation_points = 1000000;
  EXPECT_EQ(p.Validate().message(),
            "rectangle_fit.max_orientation_points = 1000000, must be in [100, 100000]");
}

TEST(RectangleFitTest, ResultDefaultsToFailed) { EXPECT_FALSE(RectangleFitResult{}.status.ok()); }

TEST(RectangleFitTest, DegenerateInputFails) {
  const Plane plane{-Eigen::Vector3d::UnitX(), 2.0};
  EXPECT_EQ(FitRectangle({}, plane).status.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(FitRectangle({{2, 0, 0}, {2, 1, 0}}, plane).status.code(),
            StatusCode::kFailedPrecondition);
  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 100; ++i) line.push_back({2.0, 0.01 * i, 0.02 * i});
  EXPECT_EQ(FitRectangle(line, plane).status.code(), StatusCode::kFailedPrecondition);
  std::vector<Eigen::Vector3d> same(10, Eigen::Vector3d(2, 0, 0));
  EXPECT_EQ(FitRectangle(same, plane).status.code(), StatusCode::kFailedPrecondition);
  auto face = MakeFace({});
  face.points[3].z() = NAN;
  EXPECT_EQ(FitRectangle(face.points, face.plane()).status.code(), StatusCode::kInvalidArgument);
  const Plane not_unit{Eigen::Vector3d(0, 0, 0), 1.0};
  EXPECT_EQ(FitRectangle(MakeFace({}).points, not_unit).status.code(),
            StatusCode::kInvalidArgument);
}

class RectangleRotationTest : public ::testing::TestWithParam<double> {};

TEST_P(RectangleRotationTest, RecoversAngleAndSize) {
  FaceSpec spec;
  spec.in_plane_deg = GetParam();
  spec.seed = 10 + static_cast<unsigned>(GetParam());
  const auto face = MakeFace(spec);
  for (double trim : {0.0, 0.01}) {
    RectangleFitParams p;
    p.trim_fraction = trim;
    const RectangleFitResult r = FitRectangle(face.points, face.plane(), p);
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    const Match m = Compare(r, face);
    EXPECT_LT(m.angle_deg, 0.5) << "trim " << trim;
    EXPECT_LT(m.width_err, 0.002) << "trim " << trim;
    EXPECT_LT(m.height_err, 0.002) << "trim " << trim;
    EXPECT_LT((r.center - face.center).norm(), 0.002) << "trim " << trim;
    EXPECT_NEAR(std::abs(face.plane().Distance(r.center)), 0.0, 1e-9);
    // Face frame invariants: orthonormal, right-handed with the plane normal, x along the
    // reference direction, x the horizontal-most axis.
    EXPECT_NEAR(r.x_axis.norm(), 1.0, 1e-12);
    EXPECT_NEAR(r.y_axis.norm(), 1.0, 1e-12);
    EXPECT_NEAR(r.x_axis.dot(r.y_axis), 0.0, 1e-12);
    EXPECT_TRUE(r.x_axis.cross(r.y_axis).isApprox(face.normal, 1e-9));
    EXPECT_GE(r.x_axis.dot(p.x_reference), 0.0);
    EXPECT_LE(std::abs(r.x_axis.dot(p.up)), std::abs(r.y_axis.dot(p.up)) + 1e-12);
    EXPECT_GT(r.coverage, 0.97);
    if (GetParam() < 44.0) {  // unambiguous: the truth width axis is the horizontal-most
      EXPECT_GT(r.x_axis.dot(face.x_axis), std::cos(0.5 * kDeg));
      EXPECT_NEAR(r.width, face.width, 0.002);
    }
    if (GetParam() > 46.0) {  // the truth height axis is now the horizontal-most: it becomes x
      EXPECT_GT(std::abs(r.x_axis.dot(face.y_axis)), std::cos(0.5 * kDeg));
      EXPECT_NEAR(r.width, face.height, 0.002);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(InPlaneAngles,
                         RectangleRotationTest,
                         ::testing::Values(0.0, 7.0, 30.0, 45.0, 60.0),
                         [](const auto& param_info) {
                           return "deg_" + std::to_string(static_cast<int>(param_info.param));
                         });

TEST(RectangleFitTest, RobustExtentsIgnoreStrayPoints) {
  FaceSpec spec;
  spec.in_plane_deg = 7;
  auto face = MakeFace(spec);
  // 20 stray points (0.13 %) 5-8 cm beyond the right side, in the plane.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 20; ++i)
    face.points.push_back(face.center + (0.5 * face.width + 0.05 + 0.03 * u(rng)) * face.x_axis +
                          (u(rng) - 0.5) * face.height * face.y_axis);
  const RectangleFitResult exact = FitRectangle(face.points, face.plane());
  ASSERT_TRUE(exact.status.ok());
  EXPECT_GT(Compare(exact, face).width_err, 0.02);  // the exact rectangle takes them in
  RectangleFitParams p;
  p.trim_fraction = 0.01;
  const RectangleFitResult r = FitRectangle(face.points, face.plane(), p);
  ASSERT_TRUE(r.status.ok());
  const Match m = Compare(r, face);
  EXPECT_LT(m.angle_deg, 0.5);
  EXPECT_LT(m.width_err, 0.002);
  EXPECT_LT(m.height_err, 0.002);
}

TEST(RectangleFitTest, CoverageOfAnLShapeIsLow) {
  FaceSpec spec;
  spec.l_shape = true;
  spec.in_plane_deg = 7;
  const auto l_face = MakeFace(spec);
  const RectangleFitResult r = FitRectangle(l_face.points, l_face.plane());
  ASSERT_TRUE(r.status.ok());
  EXPECT_NEAR(r.coverage, 0.75, 0.05);  // a quarter of the bounding rectangle is empty
  spec.l_shape = false;
  const auto full = MakeFace(spec);
  EXPECT_GT(FitRectangle(full.points, full.plane()).coverage, 0.97);
}

TEST(RectangleFitTest, WorksOnTheRobustPlaneOfAnOutlierFace) {
  FaceSpec spec;
  spec.in_plane_deg = 30;
  spec.edge_band_m = 0.01;
  const auto face = MakeFace(spec);
  const PlaneFitResult plane = FitPlaneRobust(face.points);
  ASSERT_TRUE(plane.status.ok());
  const RectangleFitResult r = FitRectangle(face.points, plane.plane);
  ASSERT_TRUE(r.status.ok());
  const Match m = Compare(r, face);
  EXPECT_LT(m.angle_deg, 0.5);
  EXPECT_LT(m.width_err, 0.002);
  EXPECT_LT(m.height_err, 0.002);
}

}  // namespace
}  // namespace stevedore
