#include "vision/detect/groove_split.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include "tests/vision/pixel_index.hpp"

namespace stevedore {
namespace {

constexpr double kPixel = 0.002;    // image pixel [m]
constexpr double kSpacing = 0.003;  // point spacing on the face [m], as the simulator's at ~2 m
constexpr double kWidth = 0.90, kHeight = 0.28;  // the merged face of uniform_medium seed 1
constexpr double kMargin = 0.01;                 // image border around the face [m]

/// One region of kWidth x kHeight as post-processing leaves it, and the points that painted
/// it: pile frame = sensor frame, height above the face plane z(u, v) plus seeded noise.
struct Scene {
  Scan scan;
  ZNormalImage image;
  PostProcessResult post;
};

Scene MakeFace(const std::function<double(double u, double v)>& z, double noise_m = 0.0007) {
  Scene s;
  const int cols = static_cast<int>(std::lround((kWidth + 2 * kMargin) / kPixel));
  const int rows = static_cast<int>(std::lround((kHeight + 2 * kMargin) / kPixel));
  ZNormalImage& img = s.image;
  img.pixel_size_m = kPixel;
  img.spacing_m = kSpacing;
  img.u_min = 0, img.v_max = kHeight + 2 * kMargin;
  img.znormal = cv::Mat1f(rows, cols, 0.0f);
  img.depth = cv::Mat1f(rows, cols, std::nanf(""));
  img.boundary = cv::Mat1b(rows, cols, uint8_t{0});
  img.edges = cv::Mat1b(rows, cols, uint8_t{0});
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, noise_m);
  std::vector<int32_t> pixel;
  for (double v = kMargin + 0.5 * kSpacing; v < kMargin + kHeight; v += kSpacing)
    for (double u = kMargin + 0.5 * kSpacing; u < kMargin + kWidth; u += kSpacing) {
      const double h = z(u - kMargin, v - kMargin) + n(rng);
      s.scan.points->push_back(
          pcl::PointXYZ(static_cast<float>(u), static_cast<float>(v), static_cast<float>(h)));
      const int c = static_cast<int>((u - img.u_min) / kPixel);
      const int r = static_cast<int>((img.v_max - v) / kPixel);
      pixel.push_back(r * cols + c);
      img.znormal(r, c) = 1.0f;
    }
  IndexPixels(img, pixel, rows, cols);
  // The region: every pixel of the face rectangle, as the watershed and merge leave it.
  s.post.labels = cv::Mat1i(rows, cols, 0);
  const int c0 = static_cast<int>(std::lround(kMargin / kPixel));
  s.post.labels(cv::Rect(c0, c0, cols - 2 * c0, rows - 2 * c0)).setTo(1);
  s.post.segments = DescribeSegments(s.post.labels);
  return s;
}

/// A carton face bulging a few mm (the simulator's front_bulge: 0.2-4 mm) and tilted.
double Face(double u, double v, double u0, double u1) {
  const double x = (u - 0.5 * (u0 + u1)) / (0.5 * (u1 - u0));
  return 0.003 * (1 - x * x) + 0.01 * u - 0.005 * v;
}

/// Two touching cartons side by side: their bulges, and the V of their rounded edges (radius
/// r) where they meet at u = kWidth / 2, over v in [v0, v1].
double TwoFaces(double u, double v, double r, double v0 = 0, double v1 = kHeight) {
  const double g = 0.5 * kWidth;
  double h = u < g ? Face(u, v, 0, g) : Face(u, v, g, kWidth);
  const double d = std::abs(u - g);
  if (d < r && v >= v0 && v <= v1) h -= r - std::sqrt(r * r - (r - d) * (r - d));
  return h;
}

int Widest(const PostProcessResult& post) {
  int w = 0;
  for (const ImageSegment& s : post.segments) w = std::max(w, s.bbox.width);
  return w;
}

TEST(GrooveSplit, DefaultsValidate) {
  EXPECT_TRUE(GrooveSplitParams{}.Validate().ok());
  GrooveSplitParams p;
  p.min_depth_m = 0;
  EXPECT_NE(p.Validate().message().find("groove.min_depth_m"), std::string::npos);
  p = {};
  p.inner_m = 0.05;  // beyond the window
  EXPECT_FALSE(p.Validate().ok());
}

TEST(GrooveSplit, TwoTouchingFacesWithAVGrooveGiveTwo) {
  Scene s = MakeFace([](double u, double v) { return TwoFaces(u, v, 0.008); });
  ASSERT_EQ(s.post.segments.size(), 1u);
  const GrooveSplitResult r =
      SplitAlongGrooves(s.scan, s.image, GrooveSplitParams{}, PostProcessParams{}, s.post);
  ASSERT_TRUE(r.status.ok());
  EXPECT_EQ(r.cuts, 1);
  ASSERT_EQ(s.post.segments.size(), 2u);
  // Cut at the groove: each part is half the face (+- 2 px).
  for (const ImageSegment& seg : s.post.segments)
    EXPECT_NEAR(seg.bbox.width, 0.5 * kWidth / kPixel, 2.0);
  EXPECT_GE(r.elapsed_ms, 0.0);
}

TEST(GrooveSplit, TwoFacesMeetingAtAWideCreaseGiveTwo) {
  // uniform_medium seed 1: two cartons yawed 3 deg against each other press their rounded
  // edges together, and no narrow V is left; the points of the merged face (detection 37)
  // fall 2-2.5 mm over the last 3-4 cm to the seam, on every strip of its height.
  Scene s = MakeFace([](double u, double v) {
    const double g = 0.5 * kWidth, d = std::abs(u - g);
    return (u < g ? Face(u, v, 0, g) : Face(u, v, g, kWidth)) -
           0.002 * std::max(0.0, 1 - d / 0.035);
  });
  const GrooveSplitResult r =
      SplitAlongGrooves(s.scan, s.image, GrooveSplitParams{}, PostProcessParams{}, s.post);
  ASSERT_TRUE(r.status.ok());
  EXPECT_EQ(r.cuts, 1);
  EXPECT_EQ(s.post.segments.size(), 2u);
}

TEST(GrooveSplit, OneFaceWithoutGrooveStaysOne) {
  // A genuine 90 cm carton, bulging and tilted: no cut (a size prior would cut it).
  Scene s = MakeFace([](double u, double v) { return Face(u, v, 0, kWidth); });
  const GrooveSplitResult r =
      SplitAlongGrooves(s.scan, s.image, GrooveSplitParams{}, PostProcessParams{}, s.post);
  ASSERT_TRUE(r.status.ok());
  EXPECT_EQ(r.cuts, 0);
  EXPECT_EQ(s.post.segments.size(), 1u);
  EXPECT_EQ(Widest(s.post), static_cast<int>(std::lround(kWidth / kPixel)));
}

TEST(GrooveSplit, GrooveOverAShortStretchIsNotCut) {
  // The V only over the top 30 % of the height (a dent, a fold, tape): not a seam.
  Scene s = MakeFace([](double u, double v) { return TwoFaces(u, v, 0.008, 0.7 * kHeight); });
  const GrooveSplitResult r =
      SplitAlongGrooves(s.scan, s.image, GrooveSplitParams{}, PostProcessParams{}, s.post);
  ASSERT_TRUE(r.status.ok());
  EXPECT_EQ(r.cuts, 0);
  EXPECT_EQ(s.post.segments.size(), 1u);
  // Over 90 % of it: cut.
  Scene t = MakeFace([](double u, double v) { return TwoFaces(u, v, 0.008, 0.1 * kHeight); });
  const GrooveSplitResult rt =
      SplitAlongGrooves(t.scan, t.image, GrooveSplitParams{}, PostProcessParams{}, t.post);
  ASSERT_TRUE(rt.status.ok());
  EXPECT_EQ(rt.cuts, 1);
}

TEST(GrooveSplit, SwitchOffAndThesisMethodDoNotCut) {
  Scene s = MakeFace([](double u, double v) { return TwoFaces(u, v, 0.008); });
  GrooveSplitParams off;
  off.enabled = false;
  const GrooveSplitResult r = SplitAlongGrooves(s.scan, s.image, off, PostProcessParams{}, s.post);
  ASSERT_TRUE(r.status.ok());
  EXPECT_EQ(r.cuts, 0);
  EXPECT_EQ(s.post.segments.size(), 1u);
  PostProcessParams thesis;
  thesis.method = PostProcessParams::Method::kThesis;
  const GrooveSplitResult rt =
      SplitAlongGrooves(s.scan, s.image, GrooveSplitParams{}, thesis, s.post);
  EXPECT_TRUE(rt.status.ok());
  EXPECT_EQ(rt.cuts, 0);
  EXPECT_EQ(rt.elapsed_ms, 0.0);
  EXPECT_EQ(s.post.segments.size(), 1u);
}

TEST(GrooveSplit, PartNarrowerThanMinSideIsNotCut) {
  // A groove 6 cm from the end: the part would be narrower than post.min_side_m (8 cm).
  Scene s = MakeFace([](double u, double v) {
    const double d = std::abs(u - 0.06), r = 0.008;
    return Face(u, v, 0, kWidth) - (d < r ? r - std::sqrt(r * r - (r - d) * (r - d)) : 0.0);
  });
  const GrooveSplitResult r =
      SplitAlongGrooves(s.scan, s.image, GrooveSplitParams{}, PostProcessParams{}, s.post);
  ASSERT_TRUE(r.status.ok());
  EXPECT_EQ(r.cuts, 0);
  EXPECT_EQ(s.post.segments.size(), 1u);
}

TEST(GrooveSplit, NoPixelIndexIsAnErrorNoRegionANoOp) {
  Scene s = MakeFace([](double u, double v) { return TwoFaces(u, v, 0.008); });
  s.image.pixel_offsets.clear();
  const GrooveSplitResult r =
      SplitAlongGrooves(s.scan, s.image, GrooveSplitParams{}, PostProcessParams{}, s.post);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument) << r.status.ToString();
  EXPECT_EQ(r.cuts, 0);
  EXPECT_EQ(s.post.segments.size(), 1u);
  PostProcessResult empty;
  const GrooveSplitResult re =
      SplitAlongGrooves(Scan{}, ZNormalImage{}, GrooveSplitParams{}, PostProcessParams{}, empty);
  EXPECT_TRUE(re.status.ok()) << re.status.ToString();
  EXPECT_EQ(re.cuts, 0);
}

TEST(GrooveSplit, BadParamsGiveTheirStatusAndCutNothing) {
  Scene s = MakeFace([](double u, double v) { return TwoFaces(u, v, 0.008); });
  GrooveSplitParams bad;
  bad.bin_m = 0;
  const GrooveSplitResult r = SplitAlongGrooves(s.scan, s.image, bad, PostProcessParams{}, s.post);
  EXPECT_FALSE(r.status.ok());
  EXPECT_NE(r.status.message().find("groove.bin_m"), std::string::npos) << r.status.ToString();
  EXPECT_EQ(s.post.segments.size(), 1u);
}

TEST(GrooveSplit, ResultDefaultsToNotRun) {
  const GrooveSplitResult r;
  EXPECT_EQ(r.status.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(r.cuts, 0);
}

}  // namespace
}  // namespace stevedore
