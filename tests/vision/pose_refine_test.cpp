// Face refinement (robust plane -> rectangle in the plane -> pose), the box catalogue and the
// plausibility gates: synthetic faces with noise, veil outliers and rounded edges.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/vision/pose_test_faces.hpp"
#include "vision/pose/orientation.hpp"
#include "vision/pose/refine.hpp"

namespace stevedore {
namespace {

using test::FaceSpec;
using test::MakeFace;
using test::SyntheticFace;

/// The sensor looks along +x: pile x = right (-y), y = up (z), z = towards the sensor (-x).
Eigen::Isometry3d PileFrame() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << -Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitX();
  T.translation() = Eigen::Vector3d(2.0, 0.0, 0.0);
  return T;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

/// PCA plane with the normal towards the sensor, the start RefineFace expects.
Plane Start(const std::vector<Eigen::Vector3d>& pts) {
  Plane p = *FitPlane(pts);
  if (p.normal.x() > 0) p.normal = -p.normal, p.d = -p.d;
  return p;
}

FaceRefineResult Refine(const SyntheticFace& f, const PoseRefineParams& params = {}) {
  return RefineFace(f.points, Start(f.points), PileFrame(), params);
}

double TiltDeg(const FaceRefineResult& r) {
  return AngleDeg(r.normal, PileFrame().linear().col(2));
}

const std::vector<BoxCatalogueEntry> kCatalogue = {{"A", 0.40, 0.30, 0.30, 0.02},
                                                   {"B", 0.60, 0.40, 0.40, 0.02}};

TEST(PoseRefine, DefaultsValidateAndBadValuesNameTheField) {
  EXPECT_TRUE(PoseRefineParams{}.Validate().ok());
  PoseRefineParams p;
  p.max_solve_points = 10;
  EXPECT_NE(p.Validate().message().find("refine.max_solve_points = 10"), std::string::npos);
  p = {};
  p.min_coverage = 2;
  EXPECT_NE(p.Validate().message().find("refine.min_coverage"), std::string::npos);
  EXPECT_FALSE(FaceRefineResult{}.status.ok());
  const auto r = RefineFace({}, Plane{}, PileFrame(), p);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
}

TEST(PoseRefine, TooFewOrDegeneratePointsFail) {
  EXPECT_FALSE(RefineFace({}, Plane{}, PileFrame()).status.ok());
  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 100; ++i) line.emplace_back(2.0, 0.01 * i, 0.0);
  const Plane plane{-Eigen::Vector3d::UnitX(), 2.0};
  EXPECT_EQ(RefineFace(line, plane, PileFrame()).status.code(), StatusCode::kFailedPrecondition);
}

TEST(Catalogue, ValidateNamesTheEntry) {
  EXPECT_TRUE(ValidateCatalogue(kCatalogue).ok());
  EXPECT_TRUE(ValidateCatalogue({}).ok());
  auto bad = kCatalogue;
  bad[1].depth_m = 0;
  EXPECT_NE(ValidateCatalogue(bad).message().find("catalogue[1].depth_m"), std::string::npos);
  bad = kCatalogue;
  bad[1].name = "A";
  EXPECT_NE(ValidateCatalogue(bad).message().find("not unique"), std::string::npos);
  bad = kCatalogue;
  bad[0].name = "";
  EXPECT_FALSE(ValidateCatalogue(bad).ok());
}

TEST(Catalogue, MatchesAnyTwoSidesInEitherOrder) {
  CatalogueMatch m = MatchCatalogue(kCatalogue, 0.405, 0.295);
  EXPECT_EQ(m.index, 0);
  EXPECT_NEAR(m.error_m, 0.005, 1e-12);
  EXPECT_DOUBLE_EQ(m.depth_m, 0.30);
  m = MatchCatalogue(kCatalogue, 0.40, 0.60);  // B turned, its 0.6 x 0.4 side on end
  EXPECT_EQ(m.index, 1);
  EXPECT_DOUBLE_EQ(m.depth_m, 0.40);
  EXPECT_EQ(MatchCatalogue(kCatalogue, 0.80, 0.30).index, -1);  // a merged pair of A
  EXPECT_EQ(MatchCatalogue(kCatalogue, 0.20, 0.30).index, -1);  // half an A
  EXPECT_EQ(MatchCatalogue({}, 0.40, 0.30).index, -1);
}

struct RefineCase {
  double in_plane_deg, outlier_share, edge_band_m;
};

class RefineAccuracy : public ::testing::TestWithParam<RefineCase> {};

TEST_P(RefineAccuracy, RecoversThePose) {
  FaceSpec spec;
  spec.in_plane_deg = GetParam().in_plane_deg;
  spec.outlier_share = GetParam().outlier_share;
  spec.edge_band_m = GetParam().edge_band_m;
  spec.seed = 7;
  const SyntheticFace f = MakeFace(spec);
  const FaceRefineResult r = Refine(f);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_LT((r.center - f.center).norm(), 0.003);
  EXPECT_LT(AngleDeg(r.normal, f.normal), 0.2);
  EXPECT_LT(AngleDeg(r.x_axis, f.x_axis), 0.5);
  EXPECT_NEAR(r.width, f.width, 0.005);
  EXPECT_NEAR(r.height, f.height, 0.005);
  EXPECT_GT(r.coverage, 0.9);
  EXPECT_GT(r.confidence, 0.5);
  EXPECT_LE(r.confidence, 1.0);
  EXPECT_LE(r.solve_points, PoseRefineParams{}.max_solve_points);
  // The face frame is right-handed and orthonormal, its quaternion round-trips.
  const Eigen::Isometry3d T = r.T_sensor_face();
  EXPECT_TRUE((T.linear().transpose() * T.linear()).isIdentity(1e-9));
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-9);
  const auto back = RotationFromQuaternionWxyz(QuaternionWxyzFromRotation(T.linear()));
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE(back->isApprox(T.linear(), 1e-9));
}

INSTANTIATE_TEST_SUITE_P(Faces,
                         RefineAccuracy,
                         ::testing::Values(RefineCase{0, 0, 0},
                                           RefineCase{4, 0.05, 0.01},
                                           RefineCase{-7, 0.10, 0.015},
                                           RefineCase{2, 0.2, 0.01}),
                         [](const ::testing::TestParamInfo<RefineCase>& i) {
                           return "case" + std::to_string(i.index);
                         });

TEST(RefineAccuracy, ThePlaneIgnoresVeilThatTiltsTheLeastSquaresPlane) {
  FaceSpec spec;
  spec.outlier_share = 0.2;
  spec.edge_band_m = 0.015;
  const SyntheticFace f = MakeFace(spec);
  const Plane pca = *FitPlane(f.points);
  const FaceRefineResult r = Refine(f);
  ASSERT_TRUE(r.status.ok());
  // The veil is on the right half: least squares tilts, the robust plane does not.
  EXPECT_GT(test::NormalErrorDeg(pca, f.plane()), 1.0);
  EXPECT_LT(AngleDeg(r.normal, f.normal), 0.2);
}

TEST(Gates, APlausibleFacePassesAndIsMatched) {
  const FaceRefineResult r = Refine(MakeFace(FaceSpec{}));
  ASSERT_TRUE(r.status.ok());
  CatalogueMatch m;
  EXPECT_EQ(ImplausibleReason(r, TiltDeg(r), kCatalogue, 0.08, 1.5, {}, &m), "");
  EXPECT_EQ(m.index, 0);
  EXPECT_EQ(ImplausibleReason(r, TiltDeg(r), {}, 0.08, 1.5, {}), "");
}

TEST(Gates, AMergedPairIsRejected) {
  // Two A faces side by side, as a watershed that missed the groove returns them.
  FaceSpec spec;
  spec.yaw_deg = 0, spec.pitch_deg = 0;
  SyntheticFace left = MakeFace(spec);
  spec.seed = 2;
  const SyntheticFace right = MakeFace(spec);
  for (const auto& p : right.points) left.points.push_back(p + 0.40 * right.x_axis);
  const FaceRefineResult flush = Refine(left);
  ASSERT_TRUE(flush.status.ok());
  EXPECT_NEAR(flush.width, 0.80, 0.01);
  const std::string why = ImplausibleReason(flush, TiltDeg(flush), kCatalogue, 0.08, 1.5, {});
  EXPECT_NE(why.find("no catalogue entry matches"), std::string::npos) << why;
  // The same pair with the right box 28 cm lower (touching at a corner): the minimum-area
  // rectangle of the union turns by ~34 deg, which a carton in a wall does not; rejected even
  // without a catalogue. Along the pile axes it would be half empty: the coverage gate.
  spec.seed = 3;
  SyntheticFace step = MakeFace(spec);
  for (const auto& p : right.points)
    step.points.push_back(p + 0.40 * right.x_axis - 0.28 * right.y_axis);
  const FaceRefineResult l = Refine(step);
  ASSERT_TRUE(l.status.ok());
  const std::string why_l = ImplausibleReason(l, TiltDeg(l), {}, 0.08, 1.5, {});
  EXPECT_NE(why_l.find("rotated"), std::string::npos) << why_l;
  EXPECT_GT(l.in_plane_deg, 20);
  EXPECT_LT(flush.in_plane_deg, 1);
  PoseRefineParams loose;
  loose.max_in_plane_deg = 45;
  loose.min_coverage = 0.7;
  const std::string why_c = ImplausibleReason(l, TiltDeg(l), {}, 0.08, 1.5, loose);
  EXPECT_NE(why_c.find("covered by points"), std::string::npos) << why_c << " " << l.coverage;
}

TEST(Gates, AHalfBoxIsRejected) {
  FaceSpec spec;
  spec.width = 0.20;  // half of A's 0.40
  const FaceRefineResult r = Refine(MakeFace(spec));
  ASSERT_TRUE(r.status.ok());
  EXPECT_NEAR(r.width, 0.20, 0.005);
  const std::string why = ImplausibleReason(r, TiltDeg(r), kCatalogue, 0.08, 1.5, {});
  EXPECT_NE(why.find("no catalogue entry matches the 0.2"), std::string::npos) << why;
  // Without a catalogue the geometry limits are the fallback: a 20 cm face is a carton.
  EXPECT_EQ(ImplausibleReason(r, TiltDeg(r), {}, 0.08, 1.5, {}), "");
  EXPECT_NE(ImplausibleReason(r, TiltDeg(r), {}, 0.25, 1.5, {}).find("outside [0.25"),
            std::string::npos);
}

TEST(Gates, ALeaningFaceIsRejected) {
  FaceSpec spec;
  spec.yaw_deg = 40, spec.pitch_deg = 0;
  const FaceRefineResult r = Refine(MakeFace(spec));
  ASSERT_TRUE(r.status.ok());
  EXPECT_NEAR(TiltDeg(r), 40, 0.5);
  EXPECT_NE(ImplausibleReason(r, TiltDeg(r), {}, 0.08, 1.5, {}).find("tilted 40"),
            std::string::npos);
}

}  // namespace
}  // namespace stevedore
