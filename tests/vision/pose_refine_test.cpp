// Face refinement (robust plane -> rectangle in the plane -> pose), the box catalogue and the
// plausibility gates: synthetic faces with noise, veil outliers and rounded edges.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/select.hpp"
#include "tests/vision/pose_test_faces.hpp"
#include "vision/normals/normals.hpp"
#include "vision/pose/depth.hpp"
#include "vision/pose/orientation.hpp"
#include "vision/pose/refine.hpp"
#include "vision/pose/robust_extent.hpp"
#include "vision/scan.hpp"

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

// KthSmallest brackets the k-th value from a strided sample and falls back to nth_element when
// the bracket misses: the same value as nth_element for every k, on noise, ties, sorted and
// reversed input (strided samples of those are exact or far off), large and small n.
TEST(KthSmallest, EqualsNthElement) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.002);
  std::uniform_int_distribution<int> level(0, 5);
  std::vector<double> scratch;
  for (size_t n : {1u, 5u, 2047u, 2048u, 5000u, 20011u}) {
    std::vector<std::vector<double>> inputs(5, std::vector<double>(n));
    for (size_t i = 0; i < n; ++i) {
      inputs[0][i] = std::abs(noise(rng));
      inputs[1][i] = level(rng) * 0.001;  // ties
      inputs[2][i] = static_cast<double>(i);
      inputs[3][i] = -static_cast<double>(i);
      // A sample that misses the median: periodic values aligned with the sample stride.
      inputs[4][i] = (i % (n / 256 + 1) == 0) ? 1.0 : noise(rng);
    }
    for (const auto& v : inputs)
      for (size_t k : {size_t{0}, n / 10, n / 2, n - 1 - n / 10, n - 1}) {
        std::vector<double> ref = v;
        std::nth_element(ref.begin(), ref.begin() + static_cast<std::ptrdiff_t>(k), ref.end());
        EXPECT_EQ(KthSmallest(
                      n, k, [&](size_t i) { return v[i]; }, scratch),
                  ref[k])
            << "n " << n << " k " << k;
      }
  }
}

TEST(RobustExtent, DenseValuesGiveTheirSpanWithinABin) {
  std::vector<double> v;
  for (int i = 0; i <= 300; ++i) v.push_back(-0.15 + 0.001 * i);  // 1 mm spacing, 2 mm bins
  const auto [lo, hi] = RobustExtent(v, 0.002, 0.2);
  EXPECT_DOUBLE_EQ(lo, -0.15);
  EXPECT_GE(hi, 0.15 - 1e-9);
  EXPECT_LE(hi, 0.15 + 0.002 + 1e-9);
}

TEST(RobustExtent, StrayPointsBeyondTheFaceAreIgnored) {
  std::vector<double> v;
  for (int i = 0; i <= 300; ++i)
    for (int k = 0; k < 10; ++k) v.push_back(0.001 * i);      // a dense face, 10 points a mm
  v.push_back(-0.05), v.push_back(0.40), v.push_back(0.401);  // veil
  const Extent e = RobustExtent(v, 0.002, 0.2);
  EXPECT_NEAR(e.lo, 0.0, 0.0025);
  EXPECT_NEAR(e.hi, 0.30, 0.0025);
  // min_share 0: every non-empty bin counts, the strays too.
  const Extent all = RobustExtent(v, 0.002, 0.0);
  EXPECT_DOUBLE_EQ(all.lo, -0.05);
  EXPECT_GE(all.hi, 0.401);
}

TEST(RobustExtent, EmptyAndSingleValues) {
  const Extent e = RobustExtent({}, 0.002, 0.2);
  EXPECT_EQ(e.lo, 0.0);
  EXPECT_EQ(e.hi, 0.0);
  const Extent one = RobustExtent({0.5}, 0.002, 0.2);
  EXPECT_DOUBLE_EQ(one.lo, 0.5);
  EXPECT_DOUBLE_EQ(one.hi, 0.502);
}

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

// Depth from a visible top face (vision/pose/depth.hpp). A tilt-sweep scan, sensor at the
// origin looking along +x and down, cast against axis-aligned boxes and a wall, LMS4000-like:
// 0.04 deg between profiles, 0.0833 deg between beams, 0.8 mm range noise, 3.15 m range.
struct AxisBox {
  Eigen::Vector3d lo, hi;
};

Scan CastScan(const std::vector<AxisBox>& boxes, unsigned seed) {
  constexpr double kDeg = M_PI / 180.0;
  const int rows = 500, cols = 193;
  Scan scan = Scan::Organised(rows, cols);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.0008);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double el = (-10.0 - 0.04 * r) * kDeg, az = (-8.0 + 0.0833 * c) * kDeg;
      const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                              std::sin(el));
      double best = 2.9 / d.x();  // a wall 2.9 m ahead (the next carton wall, far behind)
      for (const AxisBox& b : boxes) {
        double t0 = 0, t1 = 1e9;
        for (int k = 0; k < 3; ++k) {
          double a = (b.lo[k] - 0) / d[k], e = (b.hi[k] - 0) / d[k];
          if (a > e) std::swap(a, e);
          t0 = std::max(t0, a), t1 = std::min(t1, e);
        }
        if (t0 <= t1 && t0 > 0) best = std::min(best, t0);
      }
      if (best > 3.15) continue;
      const Eigen::Vector3d p = (best + noise(rng)) * d;
      (*scan.points)[static_cast<size_t>(r) * cols + c] = pcl::PointXYZ(
          static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
      scan.status[static_cast<size_t>(r) * cols + c] = ReturnStatus::kValid;
    }
  return scan;
}

/// The front face of a box of AxisBox b, as RefineFace reports it (x right = -y, y up = z).
FaceRefineResult FrontOf(const AxisBox& b) {
  FaceRefineResult f;
  f.status = Status::Ok();
  f.normal = -Eigen::Vector3d::UnitX();
  f.x_axis = -Eigen::Vector3d::UnitY();
  f.y_axis = Eigen::Vector3d::UnitZ();
  f.center = Eigen::Vector3d(b.lo.x(), 0.5 * (b.lo.y() + b.hi.y()), 0.5 * (b.lo.z() + b.hi.z()));
  f.width = b.hi.y() - b.lo.y();
  f.height = b.hi.z() - b.lo.z();
  f.plane = {f.normal, -f.normal.dot(f.center)};
  return f;
}

DepthResult Depth(const Scan& scan, const AxisBox& box, const DepthParams& params = {}) {
  auto normals = EstimateNormals(scan);
  EXPECT_TRUE(normals.status.ok()) << normals.status.ToString();
  std::vector<uint32_t> all(scan.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<uint32_t>(i);
  return MeasureDepth(scan, &normals, all, FrontOf(box), params);
}

// A 0.40 x 0.30 m face 2 m ahead, its top 0.6 m below the sensor (seen at 14-17 deg), 0.40 m
// deep, nothing behind it but a wall 0.5 m further: the top face gives the depth.
const AxisBox kBox{{2.0, -0.2, -0.9}, {2.4, 0.2, -0.6}};

TEST(Depth, DefaultsValidateAndBadValuesNameTheField) {
  EXPECT_TRUE(DepthParams{}.Validate().ok());
  DepthParams p;
  p.max_gap_m = 0;
  EXPECT_NE(p.Validate().message().find("depth.max_gap_m = 0"), std::string::npos);
  p = {};
  p.min_open_share = 1.5;
  EXPECT_NE(p.Validate().message().find("depth.min_open_share"), std::string::npos);
  const Scan scan = CastScan({kBox}, 1);
  EXPECT_EQ(MeasureDepth(scan, nullptr, {}, FrontOf(kBox), p).status.code(),
            StatusCode::kInvalidArgument);
  // No candidates: ok, nothing measured.
  const DepthResult none = MeasureDepth(scan, nullptr, {}, FrontOf(kBox));
  EXPECT_TRUE(none.status.ok());
  EXPECT_TRUE(std::isnan(none.depth_m));
  EXPECT_EQ(none.source, "unknown");
}

TEST(Depth, AVisibleTopFaceGivesTheDepth) {
  for (double depth : {0.30, 0.40, 0.55}) {
    AxisBox box = kBox;
    box.hi.x() = box.lo.x() + depth;
    const DepthResult r = Depth(CastScan({box}, 2), box);
    ASSERT_TRUE(r.status.ok());
    ASSERT_EQ(r.faces.size(), 3u);
    const FaceDepth& top = r.faces[0];
    EXPECT_TRUE(top.status.ok()) << top.status.message();
    EXPECT_TRUE(top.far_edge_seen) << top.reason;
    EXPECT_EQ(r.source, "top_face") << depth;
    EXPECT_NEAR(r.depth_m, depth, 0.010) << depth;
    EXPECT_LT(top.normal_error_deg, 1.0);
    // The sides face away from the sensor's line of sight or are not seen at all.
    EXPECT_FALSE(r.faces[1].far_edge_seen && r.faces[2].far_edge_seen);
  }
}

// A taller carton right behind (touching): the top face ends at a concave corner, as it would
// if it ran on under an occluder. The extent is only a lower bound: no depth is reported.
TEST(Depth, AnOccludedFarEdgeGivesNoDepthOnlyALowerBound) {
  const AxisBox behind{{2.4, -0.25, -0.9}, {2.8, 0.25, -0.3}};
  const DepthResult r = Depth(CastScan({kBox, behind}, 3), kBox);
  ASSERT_TRUE(r.status.ok());
  const FaceDepth& top = r.faces[0];
  EXPECT_TRUE(top.status.ok()) << top.status.message();
  EXPECT_FALSE(top.far_edge_seen);
  EXPECT_GT(top.occluded_rays + top.continued_rays, top.open_rays) << top.reason;
  EXPECT_TRUE(std::isnan(r.depth_m));
  EXPECT_EQ(r.source, "unknown");
  EXPECT_NEAR(r.depth_min_m, 0.40, 0.015);
  // An occluder hovering over the far half of the top face (as a carton nearer the sensor
  // would): the visible part ends where the occluder's shadow begins, far short of 0.40 m.
  const AxisBox shade{{1.2, -0.3, -0.33}, {1.3, 0.3, -0.1}};
  const DepthResult s = Depth(CastScan({kBox, shade}, 4), kBox);
  ASSERT_TRUE(s.status.ok());
  EXPECT_FALSE(s.faces[0].far_edge_seen) << s.faces[0].reason;
  EXPECT_TRUE(std::isnan(s.depth_m)) << s.depth_m;
  if (std::isfinite(s.depth_min_m)) {
    EXPECT_LT(s.depth_min_m, 0.35);
  }
}

// A second carton behind with its top flush, 1.5 cm back: the face ends at the gap and its far
// edge is seen through it; the extent must not run on over the second top.
TEST(Depth, AFlushCartonBehindAGapDoesNotLengthenTheDepth) {
  const AxisBox behind{{2.415, -0.2, -0.9}, {2.8, 0.2, -0.6}};
  const DepthResult r = Depth(CastScan({kBox, behind}, 5), kBox);
  ASSERT_TRUE(r.status.ok());
  ASSERT_TRUE(r.faces[0].status.ok()) << r.faces[0].status.message();
  EXPECT_NEAR(r.faces[0].extent_m, 0.40, 0.012);
  if (std::isfinite(r.depth_m)) {
    EXPECT_NEAR(r.depth_m, 0.40, 0.012);
  }
}

// The rays are the points themselves: an unorganised scan gives the same depth. A flat view
// (below min_view_deg) is not trusted.
TEST(Depth, UnorganisedScansWorkAndFlatViewsGiveNoDepth) {
  DepthParams p;
  const Scan scan = CastScan({kBox}, 6);
  Scan unorganised = Scan::Unorganised(scan.size());
  *unorganised.points = *scan.points;
  unorganised.points->width = static_cast<uint32_t>(scan.size());
  unorganised.points->height = 1;
  unorganised.status = scan.status;
  const DepthResult u = Depth(unorganised, kBox);
  ASSERT_TRUE(u.status.ok());
  EXPECT_EQ(u.source, "top_face") << u.faces[0].reason;
  EXPECT_NEAR(u.depth_m, 0.40, 0.010);
  p.min_view_deg = 30;  // the top face is seen at 14-17 deg
  const DepthResult f = Depth(scan, kBox, p);
  EXPECT_TRUE(std::isnan(f.depth_m));
  EXPECT_NE(f.faces[0].reason.find("seen at"), std::string::npos) << f.faces[0].reason;
}

}  // namespace
}  // namespace stevedore
