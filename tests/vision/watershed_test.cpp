#include "vision/detect/watershed.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <opencv2/imgproc.hpp>
#include <random>

#include "vision/detect/distance_transform.hpp"
#include "vision/detect/flooding.hpp"
#include "vision/detect/postprocess.hpp"

namespace stevedore {
namespace {

/// A z-normal image with faces (value 1) on background 0, pixel 2 mm.
ZNormalImage Image(int rows, int cols, const std::vector<cv::Rect>& faces) {
  ZNormalImage img;
  img.znormal = cv::Mat1f(rows, cols, 0.0f);
  for (const cv::Rect& r : faces) img.znormal(r).setTo(1.0f);
  img.boundary = cv::Mat1b(rows, cols, uint8_t{0});
  img.edges = cv::Mat1b(rows, cols, uint8_t{0});
  img.depth = cv::Mat1f(rows, cols, 0.0f);
  img.pixel_size_m = 0.002;
  return img;
}

const ImageSegment* Covering(const std::vector<ImageSegment>& segs, cv::Point p) {
  for (const auto& s : segs)
    if (s.bbox.contains(p)) return &s;
  return nullptr;
}

TEST(WatershedParams, DefaultsValidate) {
  EXPECT_TRUE(WatershedParams{}.Validate().ok());
  WatershedParams p;
  p.gaussian_px = 4;
  EXPECT_NE(p.Validate().message().find("watershed.gaussian_px = 4"), std::string::npos);
  EXPECT_FALSE(SegmentWatershed(Image(10, 10, {}), p).status.ok());
  EXPECT_TRUE(PostProcessParams{}.Validate().ok());
}

TEST(Watershed, SeparatedFacesGiveOneSegmentEach) {
  // Three faces 2 px apart (a thin edge line), of different sizes.
  const std::vector<cv::Rect> faces = {{10, 10, 150, 100}, {162, 10, 60, 100}, {10, 112, 212, 80}};
  const WatershedResult ws = SegmentWatershed(Image(220, 240, faces));
  ASSERT_TRUE(ws.status.ok()) << ws.status.ToString();
  ASSERT_EQ(ws.segments.size(), 3u);
  for (const cv::Rect& f : faces) {
    const ImageSegment* s = Covering(ws.segments, {f.x + f.width / 2, f.y + f.height / 2});
    ASSERT_NE(s, nullptr);
    // The morphology and the 3 x 3 blur may move edges by a pixel or two.
    EXPECT_NEAR(s->bbox.x, f.x, 2);
    EXPECT_NEAR(s->bbox.y, f.y, 2);
    EXPECT_NEAR(s->bbox.width, f.width, 3);
    EXPECT_NEAR(s->bbox.height, f.height, 3);
    EXPECT_GT(s->fill, 0.95);
  }
}

TEST(Watershed, ThinBridgeDoesNotMergeTwoFaces) {
  ZNormalImage img = Image(120, 220, {{10, 10, 95, 100}, {115, 10, 95, 100}});
  img.znormal(cv::Rect(105, 55, 10, 6)).setTo(1.0f);  // a 6 px bridge between them
  const WatershedResult ws = SegmentWatershed(img);
  ASSERT_TRUE(ws.status.ok());
  EXPECT_EQ(ws.segments.size(), 2u);
}

TEST(Watershed, SmallFaceNextToLargeOneGetsItsOwnMarker) {
  // A global fraction of the largest distance (as in [Thesis]) would lose the small face.
  const WatershedResult ws =
      SegmentWatershed(Image(300, 420, {{5, 5, 290, 290}, {300, 120, 40, 40}}));
  ASSERT_TRUE(ws.status.ok());
  EXPECT_EQ(ws.segments.size(), 2u);
}

TEST(Watershed, OtsuThresholdNeverBelowTheMinimum) {
  ZNormalImage img = Image(100, 100, {{10, 10, 80, 80}});
  img.znormal(cv::Rect(10, 10, 80, 40)).setTo(0.5f);  // half the face only 0.5
  const WatershedResult ws = SegmentWatershed(img);
  ASSERT_TRUE(ws.status.ok());
  EXPECT_GE(ws.threshold_used, WatershedParams{}.min_threshold);
}

TEST(FloodFromMarkers, FloodsTheMaskFromEachMarker) {
  cv::Mat1b mask(5, 9, uint8_t{255});
  mask.col(4).setTo(0);
  cv::Mat1i markers(5, 9, 0);
  markers(2, 1) = 1;
  markers(2, 7) = 2;
  cv::Mat1f priority(5, 9, 1.0f);
  const cv::Mat1i labels = FloodFromMarkers(markers, mask, priority);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 4; ++c) EXPECT_EQ(labels(r, c), 1);
    EXPECT_EQ(labels(r, 4), 0);
    for (int c = 5; c < 9; ++c) EXPECT_EQ(labels(r, c), 2);
  }
}

TEST(GrowRegions, MeetHalfwayAndStopAtTheMask) {
  cv::Mat1i labels(1, 11, 0);
  labels(0, 0) = 1;
  labels(0, 10) = 2;
  cv::Mat1b mask(1, 11, uint8_t{255});
  const cv::Mat1i grown = GrowRegions(labels, mask, 3);
  EXPECT_EQ(grown(0, 3), 1);
  EXPECT_EQ(grown(0, 4), 0);
  EXPECT_EQ(grown(0, 7), 2);
  const cv::Mat1i all = GrowRegions(labels, mask, 100);
  EXPECT_EQ(all(0, 4), 1);
  EXPECT_EQ(all(0, 6), 2);
}

// The serial versions the parallel ones replaced (one queue over the whole image, one raster
// scan): the parallel ones must give the same labels and segments.
cv::Mat1i SerialFlood(const cv::Mat1i& markers, const cv::Mat1b& mask, const cv::Mat1f& priority) {
  cv::Mat1i labels = markers.clone();
  const int rows = labels.rows, cols = labels.cols;
  double max_p = 0;
  cv::minMaxLoc(priority, nullptr, &max_p);
  const int levels = static_cast<int>(std::ceil(std::max(0.0, max_p) * 8.0)) + 2;
  std::vector<std::vector<int>> queue(static_cast<size_t>(levels));
  auto level_of = [&](int r, int c) {
    const double p = std::max(0.0, static_cast<double>(priority(r, c)));
    return levels - 1 - std::min(levels - 1, static_cast<int>(p * 8.0));
  };
  cv::Mat1b queued(rows, cols, uint8_t{0});
  const int dr[] = {-1, 1, 0, 0}, dc[] = {0, 0, -1, 1};
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (labels(r, c) > 0)
        for (int k = 0; k < 4; ++k) {
          const int rr = r + dr[k], cc = c + dc[k];
          if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
          if (labels(rr, cc) != 0 || !mask(rr, cc) || queued(rr, cc)) continue;
          queued(rr, cc) = 1;
          queue[static_cast<size_t>(level_of(rr, cc))].push_back(rr * cols + cc);
        }
  for (int level = 0; level < levels; ++level) {
    auto& q = queue[static_cast<size_t>(level)];
    for (size_t k = 0; k < q.size(); ++k) {
      const int r = q[k] / cols, c = q[k] % cols;
      int best = 0;
      float best_p = -1e30f;
      for (int j = 0; j < 4; ++j) {
        const int rr = r + dr[j], cc = c + dc[j];
        if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
        if (labels(rr, cc) > 0 && priority(rr, cc) > best_p)
          best = labels(rr, cc), best_p = priority(rr, cc);
      }
      if (best == 0) continue;
      labels(r, c) = best;
      for (int j = 0; j < 4; ++j) {
        const int rr = r + dr[j], cc = c + dc[j];
        if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
        if (labels(rr, cc) != 0 || !mask(rr, cc) || queued(rr, cc)) continue;
        queued(rr, cc) = 1;
        queue[static_cast<size_t>(std::max(level, level_of(rr, cc)))].push_back(rr * cols + cc);
      }
    }
  }
  return labels;
}

cv::Mat1i SerialGrow(const cv::Mat1i& labels, const cv::Mat1b& mask, int max_steps) {
  cv::Mat1i out = labels.clone();
  std::vector<cv::Point> frontier, next;
  const int dr[] = {-1, 1, 0, 0}, dc[] = {0, 0, -1, 1};
  for (int r = 0; r < out.rows; ++r)
    for (int c = 0; c < out.cols; ++c) {
      if (out(r, c) <= 0) continue;
      for (int k = 0; k < 4; ++k) {
        const int rr = r + dr[k], cc = c + dc[k];
        if (rr < 0 || rr >= out.rows || cc < 0 || cc >= out.cols) continue;
        if (out(rr, cc) == 0 && mask(rr, cc)) {
          frontier.push_back({c, r});
          break;
        }
      }
    }
  for (int step = 0; step < max_steps && !frontier.empty(); ++step) {
    next.clear();
    for (const cv::Point& p : frontier)
      for (int k = 0; k < 4; ++k) {
        const int rr = p.y + dr[k], cc = p.x + dc[k];
        if (rr < 0 || rr >= out.rows || cc < 0 || cc >= out.cols) continue;
        if (out(rr, cc) != 0 || !mask(rr, cc)) continue;
        out(rr, cc) = out(p.y, p.x);
        next.push_back({cc, rr});
      }
    frontier.swap(next);
  }
  return out;
}

std::vector<ImageSegment> SerialDescribe(const cv::Mat1i& labels) {
  double max_label = 0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  std::vector<std::vector<cv::Point>> pts(static_cast<size_t>(std::max(0.0, max_label)) + 1);
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (labels(r, c) > 0) pts[static_cast<size_t>(labels(r, c))].push_back({c, r});
  std::vector<ImageSegment> out;
  for (size_t l = 1; l < pts.size(); ++l) {
    if (pts[l].empty()) continue;
    ImageSegment s;
    s.label = static_cast<int>(l);
    s.area_px = static_cast<int>(pts[l].size());
    s.bbox = cv::boundingRect(pts[l]);
    std::vector<cv::Point> hull;
    cv::convexHull(pts[l], hull);
    s.rotated = cv::minAreaRect(hull);
    const double rect_area = (s.rotated.size.width + 1.0) * (s.rotated.size.height + 1.0);
    s.fill = std::min(1.0, s.area_px / rect_area);
    out.push_back(s);
  }
  return out;
}

void ExpectSameSegments(const std::vector<ImageSegment>& a, const std::vector<ImageSegment>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].label, b[k].label);
    EXPECT_EQ(a[k].area_px, b[k].area_px);
    EXPECT_EQ(a[k].bbox, b[k].bbox);
    EXPECT_EQ(a[k].rotated.center, b[k].rotated.center);
    EXPECT_EQ(a[k].rotated.size, b[k].rotated.size);
    EXPECT_EQ(a[k].rotated.angle, b[k].rotated.angle);
    EXPECT_EQ(a[k].fill, b[k].fill);
  }
}

bool SameImage(const cv::Mat1i& a, const cv::Mat1i& b) {
  return a.size() == b.size() && cv::countNonZero(a != b) == 0;
}

/// A pile-like scene: rotated and touching rectangles (faces, some bridged into one component),
/// a few touching the image border, seeded holes; the binary image, its distance transform and
/// the watershed's markers.
struct Scene {
  cv::Mat1b binary;
  cv::Mat1f distance;
  cv::Mat1i markers;
};

Scene RandomScene(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pos(-20, 300), size(15, 90), angle(0, 89), hole(0, 319);
  Scene s;
  s.binary = cv::Mat1b(280, 320, uint8_t{0});
  for (int k = 0; k < 14; ++k) {
    const cv::RotatedRect rr(cv::Point2f(pos(rng), pos(rng) * 0.85f),
                             cv::Size2f(size(rng), size(rng)), angle(rng) < 60 ? 0 : angle(rng));
    cv::Point2f q[4];
    rr.points(q);
    std::vector<cv::Point> poly(q, q + 4);
    cv::fillConvexPoly(s.binary, poly, cv::Scalar(255));
  }
  for (int k = 0; k < 60; ++k) s.binary(hole(rng) % 280, hole(rng)) = 0;
  cv::distanceTransform(s.binary, s.distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::connectedComponents(s.distance > 6.0f, s.markers, 4, CV_32S);
  return s;
}

bool SameImage(const cv::Mat1f& a, const cv::Mat1f& b) {
  return a.size() == b.size() && std::memcmp(a.data, b.data, a.total() * sizeof(float)) == 0;
}

cv::Mat1f OpenCvDistance(const cv::Mat1b& binary) {
  cv::Mat1f d;
  cv::distanceTransform(binary, d, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  return d;
}

TEST(DistanceToBackground, EqualsOpenCvsPreciseTransform) {
  for (uint32_t seed = 1; seed <= 12; ++seed) {
    const cv::Mat1b binary = RandomScene(seed).binary;
    EXPECT_TRUE(SameImage(DistanceToBackground(binary), OpenCvDistance(binary))) << seed;
  }
  // Sparse zeros (long parabola envelopes), columns and rows without a zero, thin images, a
  // single zero, all zeros, no zero at all.
  std::mt19937 rng(7);
  for (int density : {2, 50, 400}) {
    cv::Mat1b noise(97, 211);
    for (int r = 0; r < noise.rows; ++r)
      for (int c = 0; c < noise.cols; ++c)
        noise(r, c) = std::uniform_int_distribution<int>(0, density)(rng) == 0 ? 0 : 255;
    noise.col(5).setTo(255), noise.col(100).setTo(255), noise.row(40).setTo(255);
    EXPECT_TRUE(SameImage(DistanceToBackground(noise), OpenCvDistance(noise))) << density;
  }
  cv::Mat1b one_zero(60, 90, uint8_t{255});
  one_zero(59, 0) = 0;
  cv::Mat1b column(300, 1, uint8_t{255});
  column(120, 0) = 0;
  cv::Mat1b row(1, 300, uint8_t{255});
  row(0, 7) = 0;
  for (const cv::Mat1b& m :
       {one_zero, column, row, cv::Mat1b(20, 30, uint8_t{0}), cv::Mat1b(20, 30, uint8_t{255})})
    EXPECT_TRUE(SameImage(DistanceToBackground(m), OpenCvDistance(m))) << m.size();
}

TEST(FloodFromMarkers, EqualsOneQueueOverTheWholeImage) {
  for (uint32_t seed = 1; seed <= 12; ++seed) {
    Scene s = RandomScene(seed);
    // Markers outside the mask flood it too (a source beside a component).
    if (seed % 3 == 0) s.markers(0, 0) = 99, s.markers(140, 0) = 98;
    const cv::Mat1i want = SerialFlood(s.markers, s.binary, s.distance);
    EXPECT_TRUE(SameImage(FloodFromMarkers(s.markers, s.binary, s.distance), want))
        << "seed " << seed;
    // Flat priorities: every tie is decided by the queue order alone.
    const cv::Mat1f flat(s.distance.size(), 1.0f);
    EXPECT_TRUE(SameImage(FloodFromMarkers(s.markers, s.binary, flat),
                          SerialFlood(s.markers, s.binary, flat)))
        << "seed " << seed;
  }
}

TEST(DescribeSegments, EqualsOneRasterScan) {
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    Scene s = RandomScene(seed);
    const cv::Mat1i labels = SerialFlood(s.markers, s.binary, s.distance);
    ExpectSameSegments(DescribeSegments(labels), SerialDescribe(labels));
    // Interleaved labels: several runs of one label in a row.
    cv::Mat1i stripes = labels.clone();
    for (int r = 0; r < stripes.rows; ++r)
      for (int c = 0; c < stripes.cols; ++c)
        if (stripes(r, c) > 0 && (c / 3 + r / 50) % 2) stripes(r, c) = 200 + (c / 40) % 3;
    ExpectSameSegments(DescribeSegments(stripes), SerialDescribe(stripes));
  }
}

TEST(DescribeRegion, EqualsTheEntryOfDescribeSegments) {
  const Scene s = RandomScene(4);
  const cv::Mat1i labels = SerialFlood(s.markers, s.binary, s.distance);
  for (const ImageSegment& seg : DescribeSegments(labels)) {
    std::vector<cv::Point> pts;
    for (int r = 0; r < labels.rows; ++r)
      for (int c = 0; c < labels.cols; ++c)
        if (labels(r, c) == seg.label) pts.push_back({c, r});
    ExpectSameSegments({DescribeRegion(seg.label, pts)}, {seg});
  }
}

TEST(GrowRegions, EqualsTheSerialGrowth) {
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    const Scene s = RandomScene(seed);
    cv::Mat1i labels = SerialFlood(s.markers, s.binary, s.distance);
    cv::Mat1b mask;
    cv::dilate(s.binary, mask, cv::Mat(), cv::Point(-1, -1), 4);
    // Shrink the regions so that they compete for the band between them.
    cv::Mat1b inner;
    cv::erode(s.binary, inner, cv::Mat(), cv::Point(-1, -1), 3);
    labels.setTo(0, inner == 0);
    for (int steps : {1, 5, 40})
      EXPECT_TRUE(SameImage(GrowRegions(labels, mask, steps), SerialGrow(labels, mask, steps)))
          << "seed " << seed << ", " << steps << " steps";
  }
}

TEST(PostProcess, SegmentsDescribeTheLabels) {
  // The post-processing builds its segments from the regions' pixels without a scan of the
  // final image: they must be what a scan gives, for merges, splits and drops alike.
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    const Scene s = RandomScene(seed);
    WatershedResult ws;
    ws.binary = s.binary;
    ws.labels = SerialFlood(s.markers, s.binary, s.distance);
    ws.segments = DescribeSegments(ws.labels);
    PostProcessParams p;
    p.min_side_m = 0.04;  // 20 px at 2 mm
    const PostProcessResult pp = PostProcess(ws, Image(ws.labels.rows, ws.labels.cols, {}), p);
    ExpectSameSegments(pp.segments, SerialDescribe(pp.labels));
    EXPECT_GT(pp.segments.size(), 0u) << "seed " << seed;
  }
}

TEST(PostProcess, EvidenceMergesAFaceSplitWithoutAnEdgeAndKeepsRealEdges) {
  // Watershed output faked: face A split into regions 1 and 2 with no edge in the binary
  // image; region 3 next to region 2 behind a real edge (background line).
  WatershedResult ws;
  ws.labels = cv::Mat1i(120, 300, 0);
  ws.binary = cv::Mat1b(120, 300, uint8_t{0});
  ws.labels(cv::Rect(10, 10, 60, 100)).setTo(1);
  ws.labels(cv::Rect(70, 10, 60, 100)).setTo(2);
  ws.labels(cv::Rect(134, 10, 100, 100)).setTo(3);
  ws.binary(cv::Rect(10, 10, 120, 100)).setTo(255);
  ws.binary(cv::Rect(134, 10, 100, 100)).setTo(255);
  ws.labels(cv::Rect(130, 10, 4, 100)).setTo(2);  // flooded across the edge line
  ws.segments = DescribeSegments(ws.labels);
  ZNormalImage img = Image(120, 300, {});
  const PostProcessResult pp = PostProcess(ws, img);
  EXPECT_EQ(pp.merged, 1);
  ASSERT_EQ(pp.segments.size(), 2u);
}

TEST(PostProcess, DropsThinAndNonRectangularRegions) {
  WatershedResult ws;
  ws.labels = cv::Mat1i(200, 200, 0);
  ws.binary = cv::Mat1b(200, 200, uint8_t{255});
  ws.labels(cv::Rect(10, 10, 100, 100)).setTo(1);  // a face
  ws.labels(cv::Rect(120, 10, 10, 150)).setTo(2);  // 2 cm wide strip (a gap): too thin
  // An L shape: fills half its rectangle.
  ws.labels(cv::Rect(10, 120, 100, 20)).setTo(3);
  ws.labels(cv::Rect(10, 120, 20, 70)).setTo(3);
  ws.segments = DescribeSegments(ws.labels);
  const PostProcessResult pp = PostProcess(ws, Image(200, 200, {}));
  EXPECT_EQ(pp.dropped, 2);
  ASSERT_EQ(pp.segments.size(), 1u);
  EXPECT_EQ(pp.segments[0].area_px, 100 * 100);
}

/// Post-processing of a faked watershed whose regions are `labels` (binary = labels > 0).
PostProcessResult PostProcessLabels(const cv::Mat1i& labels, const PostProcessParams& params = {}) {
  WatershedResult ws;
  ws.labels = labels;
  ws.binary = labels > 0;
  ws.segments = DescribeSegments(ws.labels);
  return PostProcess(ws, Image(labels.rows, labels.cols, {}), params);
}

TEST(PostProcess, SplitsTwoFacesAlongAPartlyVisibleGroove) {
  // Two 20 x 20 cm faces side by side flooded into one region; the groove between them is
  // seen over 60 % of its length (from the top), 3 px wide.
  cv::Mat1i labels(140, 240, 0);
  labels(cv::Rect(20, 20, 200, 100)).setTo(1);
  labels(cv::Rect(119, 20, 3, 60)).setTo(0);
  const PostProcessResult pp = PostProcessLabels(labels);
  EXPECT_EQ(pp.split, 1);
  ASSERT_EQ(pp.segments.size(), 2u);
  // Where the groove is not seen, the cut may sit anywhere within +-band (5 mm = 2.5 px) of it.
  for (const ImageSegment& s : pp.segments) EXPECT_NEAR(s.bbox.width, 100, 5);
}

TEST(PostProcess, SplitsAnLOfThreeFacesTwice) {
  // Top-left and top-right 20 x 20 cm faces, a third below the top-right one but 6 cm further
  // right, all in one region that fills 65 % of its rectangle (it would be dropped); each
  // groove is seen over half its length.
  cv::Mat1i labels(240, 280, 0);
  labels(cv::Rect(20, 20, 200, 100)).setTo(1);
  labels(cv::Rect(150, 120, 100, 100)).setTo(1);
  labels(cv::Rect(119, 20, 3, 50)).setTo(0);   // TL | TR, upper half
  labels(cv::Rect(185, 119, 35, 3)).setTo(0);  // TR / BR, half of where they meet
  const PostProcessResult pp = PostProcessLabels(labels);
  EXPECT_EQ(pp.split, 2);
  ASSERT_EQ(pp.segments.size(), 3u);
  // Each part is one face (the cut may take a row of pixels from the neighbour).
  for (const ImageSegment& s : pp.segments) EXPECT_NEAR(s.area_px, 100 * 100, 400);
}

TEST(PostProcess, DoesNotSplitAFaceWithAnOcclusionNotchOrAShortScratch) {
  // A 30 x 30 cm face whose corner (8 x 8 cm) is hidden, and a 20 %-long scratch: one face.
  cv::Mat1i labels(200, 200, 0);
  labels(cv::Rect(20, 20, 150, 150)).setTo(1);
  labels(cv::Rect(20, 20, 40, 40)).setTo(0);
  labels(cv::Rect(95, 140, 3, 30)).setTo(0);
  const PostProcessResult pp = PostProcessLabels(labels);
  EXPECT_EQ(pp.split, 0);
  EXPECT_EQ(pp.segments.size(), 1u);
  // The split can be switched off: the two faces of the groove test stay one region.
  cv::Mat1i pair(140, 240, 0);
  pair(cv::Rect(20, 20, 200, 100)).setTo(1);
  pair(cv::Rect(119, 20, 3, 60)).setTo(0);
  PostProcessParams off;
  off.split_min_gap = 1.0;
  EXPECT_EQ(PostProcessLabels(pair, off).segments.size(), 1u);
}

TEST(PostProcess, ThesisMergesSmallFragmentsAndPrunesOverlapsHalfHalf) {
  WatershedResult ws;
  ws.labels = cv::Mat1i(300, 400, 0);
  ws.binary = cv::Mat1b(300, 400, uint8_t{255});
  int l = 1;
  for (int k = 0; k < 4; ++k) ws.labels(cv::Rect(10 + k * 90, 10, 80, 80)).setTo(l++);
  for (int k = 0; k < 4; ++k) ws.labels(cv::Rect(10 + k * 90, 190, 80, 80)).setTo(l++);
  ws.labels(cv::Rect(10, 100, 38, 80)).setTo(l++);  // two halves of one face
  ws.labels(cv::Rect(50, 100, 38, 80)).setTo(l++);
  ws.labels(cv::Rect(370, 285, 8, 8)).setTo(l++);  // a lone crumb: discarded
  ws.segments = DescribeSegments(ws.labels);
  PostProcessParams p;
  p.method = PostProcessParams::Method::kThesis;
  const PostProcessResult pp = PostProcess(ws, Image(300, 400, {}), p);
  // Areas: 8 x 6400, 2 x 3040, 64: mean - sigma = 3140, so the halves and the crumb are small;
  // the halves are 40 px apart (< half their mean distance to the other small ones): merged.
  EXPECT_EQ(pp.merged, 1);
  EXPECT_EQ(pp.dropped, 1);
  EXPECT_EQ(pp.segments.size(), 9u);
  // Overlap pruning never grows a rectangle and leaves no overlap.
  ASSERT_EQ(pp.thesis_rects.size(), pp.segments.size());
  for (size_t i = 0; i < pp.thesis_rects.size(); ++i) {
    EXPECT_LE(pp.thesis_rects[i].area(), pp.segments[i].bbox.area());
    for (size_t j = i + 1; j < pp.thesis_rects.size(); ++j)
      EXPECT_EQ((pp.thesis_rects[i] & pp.thesis_rects[j]).area(), 0);
  }
}

TEST(PostProcess, ResultSaysWhetherItRan) {
  EXPECT_EQ(PostProcessResult{}.status.code(), StatusCode::kFailedPrecondition);
  cv::Mat1i labels(140, 240, 0);
  labels(cv::Rect(20, 20, 100, 100)).setTo(1);
  for (PostProcessParams::Method method :
       {PostProcessParams::Method::kEvidence, PostProcessParams::Method::kThesis}) {
    PostProcessParams p;
    p.method = method;
    const PostProcessResult pp = PostProcessLabels(labels, p);
    EXPECT_TRUE(pp.status.ok()) << pp.status.ToString();
    EXPECT_EQ(pp.segments.size(), 1u);
  }
}

TEST(PostProcess, InvalidParamsGiveTheStatusAndNoRegions) {
  cv::Mat1i labels(140, 240, 0);
  labels(cv::Rect(20, 20, 100, 100)).setTo(1);
  PostProcessParams p;
  p.min_fill = 1.5;
  const PostProcessResult pp = PostProcessLabels(labels, p);
  EXPECT_EQ(pp.status.code(), StatusCode::kOutOfRange);
  EXPECT_NE(pp.status.message().find("min_fill"), std::string::npos) << pp.status.message();
  EXPECT_TRUE(pp.labels.empty());
  EXPECT_TRUE(pp.segments.empty());
  // The evidence method measures in metres: an image without a pixel size is refused.
  WatershedResult ws;
  ws.labels = labels;
  ws.binary = labels > 0;
  ws.segments = DescribeSegments(ws.labels);
  ZNormalImage no_size = Image(140, 240, {});
  no_size.pixel_size_m = 0;
  EXPECT_EQ(PostProcess(ws, no_size).status.code(), StatusCode::kInvalidArgument);
  PostProcessParams thesis;  // the thesis method works in pixels only
  thesis.method = PostProcessParams::Method::kThesis;
  EXPECT_TRUE(PostProcess(ws, no_size, thesis).status.ok());
}

}  // namespace
}  // namespace stevedore
