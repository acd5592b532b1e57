#include "vision/detect/face_merge.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <set>

#include "tests/vision/pixel_index.hpp"
#include "vision/detect/watershed.hpp"

namespace stevedore {
namespace {

constexpr double kPixel = 0.002;    // image pixel [m]
constexpr double kSpacing = 0.003;  // point spacing on the face [m], as the simulator's at ~2 m

struct Rect {
  double u0, u1, v0, v1;  // pile frame [m]
};

struct Scene {
  Scan scan;
  ZNormalImage image;
  PostProcessResult post;
};

/// Points on a grid over [0, width] x [0, height] at height z(u, v) plus 0.7 mm noise (pile
/// frame = sensor frame), and the regions `parts` labelled 1, 2, ... as post-processing leaves
/// them: each part's rectangle, the edge bands between them unlabelled.
Scene Make(double width,
           double height,
           const std::function<double(double, double)>& z,
           const std::vector<Rect>& parts) {
  Scene s;
  const int cols = static_cast<int>(std::lround(width / kPixel)) + 1;
  const int rows = static_cast<int>(std::lround(height / kPixel)) + 1;
  ZNormalImage& img = s.image;
  img.pixel_size_m = kPixel;
  img.spacing_m = kSpacing;
  img.u_min = 0, img.v_max = height;
  img.znormal = cv::Mat1f(rows, cols, 1.0f);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.0007);
  std::vector<int32_t> pixel;
  for (double v = 0.5 * kSpacing; v < height; v += kSpacing)
    for (double u = 0.5 * kSpacing; u < width; u += kSpacing) {
      s.scan.points->push_back(pcl::PointXYZ(static_cast<float>(u), static_cast<float>(v),
                                             static_cast<float>(z(u, v) + noise(rng))));
      const int c = static_cast<int>(u / kPixel), r = static_cast<int>((height - v) / kPixel);
      pixel.push_back(r * cols + c);
    }
  IndexPixels(img, pixel, rows, cols);
  s.post.labels = cv::Mat1i(rows, cols, 0);
  for (size_t k = 0; k < parts.size(); ++k) {
    const Rect& p = parts[k];
    const cv::Point a(static_cast<int>(p.u0 / kPixel), static_cast<int>((height - p.v1) / kPixel));
    const cv::Point b(static_cast<int>(p.u1 / kPixel), static_cast<int>((height - p.v0) / kPixel));
    s.post.labels(cv::Rect(a, b)).setTo(static_cast<int>(k) + 1);
  }
  s.post.segments = DescribeSegments(s.post.labels);
  return s;
}

/// Regions left after the merge.
size_t Regions(const Scene& s) {
  std::set<int> labels;
  for (int r = 0; r < s.post.labels.rows; ++r)
    for (int c = 0; c < s.post.labels.cols; ++c)
      if (s.post.labels(r, c) > 0) labels.insert(s.post.labels(r, c));
  EXPECT_EQ(labels.size(), s.post.segments.size());
  return labels.size();
}

size_t Merge(Scene& s) {
  const FaceMergeResult r = MergeSplitFaces(s.scan, s.image, {}, s.post);
  EXPECT_TRUE(r.status.ok()) << r.status.message();
  return Regions(s);
}

// A 0.455 x 0.285 m carton face at u, v in [0.02, 0.475] x [0.02, 0.305], tilted, with a
// bulge; its flap seam at mid-height cut it into two regions with a 4 cm edge band between.
constexpr double kW = 0.455, kH = 0.285, kM = 0.02;
const std::vector<Rect> kHalves = {{kM, kM + kW, kM + kH / 2 + 0.02, kM + kH},
                                   {kM, kM + kW, kM, kM + kH / 2 - 0.02}};

double Board(double u, double v) {
  const double x = (u - kM - kW / 2) / (kW / 2), y = (v - kM - kH / 2) / (kH / 2);
  return 0.004 * (1 - x * x) * (1 - y * y) + 0.01 * u - 0.004 * v;
}

TEST(FaceMerge, TheTwoFlapsOfOneFaceBecomeOne) {
  // The upper flap stands open: a 6 mm groove, lifted 3 mm at the seam, falling to 0 at the top.
  const double seam = kM + kH / 2;
  Scene s = Make(
      kW + 2 * kM, kH + 2 * kM,
      [&](double u, double v) {
        double h = Board(u, v);
        if (std::abs(v - seam) < 0.003) h -= 0.005;
        if (v > seam) h += 0.003 * (kM + kH - v) / (kH / 2);
        return h;
      },
      kHalves);
  ASSERT_EQ(Regions(s), 2u);
  EXPECT_EQ(Merge(s), 1u);
  // The seam between them joined the face.
  const int mid_row = static_cast<int>((kH + 2 * kM - seam) / kPixel);
  const int mid_col = static_cast<int>((kM + kW / 2) / kPixel);
  EXPECT_GT(s.post.labels(mid_row, mid_col), 0);
}

TEST(FaceMerge, AHalfThatADentCutInTwoStillJoinsItsFace) {
  // The lower flap of the face above is two regions side by side (a dent's ring cut it).
  const double seam = kM + kH / 2, cut = kM + 0.18;
  const std::vector<Rect> parts = {
      kHalves[0], {kM, cut - 0.02, kM, seam - 0.02}, {cut + 0.02, kM + kW, kM, seam - 0.02}};
  Scene s = Make(
      kW + 2 * kM, kH + 2 * kM,
      [&](double u, double v) {
        return Board(u, v) + (v > seam ? 0.002 * (kM + kH - v) / (kH / 2) : 0.0);
      },
      parts);
  ASSERT_EQ(Regions(s), 3u);
  EXPECT_EQ(Merge(s), 1u);
}

TEST(FaceMerge, TwoFlatCartonsAtTheirOwnDepthOrYawStayTwo) {
  // Two 0.6 x 0.2 m cartons stacked: their union (0.6 x 0.4) is longer than high, as a flap
  // face is; what tells them apart is the carton: 8 mm of depth, or 1 deg of yaw.
  const double w = 0.6, h = 0.2;
  const std::vector<Rect> parts = {{kM, kM + w, kM + h + 0.02, kM + 2 * h},
                                   {kM, kM + w, kM, kM + h - 0.02}};
  Scene depth = Make(
      w + 2 * kM, 2 * h + 2 * kM,
      [&](double u, double v) { return (v > kM + h ? 0.008 : 0.0) + 0.002 * u; }, parts);
  EXPECT_EQ(Merge(depth), 2u);
  const double yaw = std::tan(1.0 * M_PI / 180);
  Scene turned = Make(
      w + 2 * kM, 2 * h + 2 * kM,
      [&](double u, double v) { return v > kM + h ? yaw * (u - 0.3) : 0.0; }, parts);
  EXPECT_EQ(Merge(turned), 2u);
  // The same two, exactly coplanar, do merge: the test is the carton, not the size.
  Scene coplanar = Make(
      w + 2 * kM, 2 * h + 2 * kM, [](double u, double) { return 0.002 * u; }, parts);
  EXPECT_EQ(Merge(coplanar), 1u);
}

TEST(FaceMerge, StackedOrSideBySideCartonsOfOnePlaneStayTwo) {
  // Two 0.455 x 0.285 faces on one plane: stacked, their seam runs along the union's short
  // side (0.455 < 0.57); side by side likewise (0.285 < 0.91).
  const auto flat = [](double u, double v) { return 0.01 * u - 0.004 * v; };
  Scene stacked =
      Make(kW + 2 * kM, 2 * kH + 2 * kM, flat,
           {{kM, kM + kW, kM + kH + 0.02, kM + 2 * kH}, {kM, kM + kW, kM, kM + kH - 0.02}});
  EXPECT_EQ(Merge(stacked), 2u);
  Scene side =
      Make(2 * kW + 2 * kM, kH + 2 * kM, flat,
           {{kM, kM + kW - 0.02, kM, kM + kH}, {kM + kW + 0.02, kM + 2 * kW, kM, kM + kH}});
  EXPECT_EQ(Merge(side), 2u);
}

TEST(FaceMerge, TheHalvesOfTwoStackedFlapFacesMakeTwoFacesNotOne) {
  // Four regions: two flap faces stacked, each split at its seam. Each face has one seam, so
  // the upper face's lower half never joins the lower face's upper half.
  const double H = 2 * kH;
  std::vector<Rect> parts;
  for (double base : {kM, kM + kH})
    for (const Rect& r : kHalves) parts.push_back({r.u0, r.u1, r.v0 - kM + base, r.v1 - kM + base});
  Scene s = Make(
      kW + 2 * kM, H + 2 * kM, [](double u, double v) { return 0.01 * u + 0 * v; }, parts);
  ASSERT_EQ(Regions(s), 4u);
  EXPECT_EQ(Merge(s), 2u);
}

TEST(FaceMerge, OffOrBadParams) {
  Scene s = Make(kW + 2 * kM, kH + 2 * kM, Board, kHalves);
  FaceMergeParams off;
  off.enabled = false;
  EXPECT_TRUE(MergeSplitFaces(s.scan, s.image, off, s.post).status.ok());
  EXPECT_EQ(Regions(s), 2u);
  FaceMergeParams bad;
  bad.max_step_m = -1;
  const FaceMergeResult r = MergeSplitFaces(s.scan, s.image, bad, s.post);
  EXPECT_FALSE(r.status.ok());
  EXPECT_NE(r.status.message().find("face_merge.max_step_m"), std::string::npos);
}

}  // namespace
}  // namespace stevedore
