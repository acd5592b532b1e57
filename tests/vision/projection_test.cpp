#include "vision/detect/projection.hpp"

#include <gtest/gtest.h>

#include <random>

namespace stevedore {
namespace {

/// Pile frame facing the sensor at the origin from x = 2: u = -y, v = z.
PileFrame Frame() {
  PileFrame f;
  f.T_sensor_pile.linear().col(0) = Eigen::Vector3d(0, -1, 0);
  f.T_sensor_pile.linear().col(1) = Eigen::Vector3d(0, 0, 1);
  f.T_sensor_pile.linear().col(2) = Eigen::Vector3d(-1, 0, 0);
  f.T_sensor_pile.translation() = Eigen::Vector3d(2, 0, 0);
  f.face.normal = Eigen::Vector3d(-1, 0, 0);
  f.face.d = 2;
  f.status = {};
  return f;
}

/// Points on x = depth over y, z in [lo, hi), spacing s, normals -x.
void AddWall(
    Scan& scan, Normals& n, double depth, double y0, double y1, double z0, double z1, double s) {
  for (double y = y0; y < y1; y += s)
    for (double z = z0; z < z1; z += s) {
      scan.points->push_back(
          pcl::PointXYZ(static_cast<float>(depth), static_cast<float>(y), static_cast<float>(z)));
      n.normal.emplace_back(-1.0f, 0.0f, 0.0f);
      n.curvature.push_back(0.001f);
    }
  scan.points->width = static_cast<uint32_t>(scan.points->size());
  scan.points->height = 1;
}

TEST(ProjectionParams, DefaultsValidate) {
  EXPECT_TRUE(ProjectionParams{}.Validate().ok());
  ProjectionParams p;
  p.footprint_px = 4;
  EXPECT_NE(p.Validate().message().find("projection.footprint_px = 4"), std::string::npos);
}

TEST(Projection, PixelsMapBackToTheirPointsWithinHalfAPixel) {
  Scan scan;
  Normals n;
  AddWall(scan, n, 2.0, -0.3, 0.3, -0.2, 0.2, 0.004);
  auto img = ProjectZNormals(scan, n, Frame());
  ASSERT_TRUE(img.status.ok()) << img.status.ToString();
  EXPECT_NEAR(img.spacing_m, 0.004, 0.0005);
  EXPECT_NEAR(img.pixel_size_m, 0.003, 0.0004) << "0.75 x the measured spacing";
  const Eigen::Isometry3d T_ps = img.T_sensor_pile.inverse();
  const int cols = img.znormal.cols;
  for (size_t i = 0; i < scan.size(); ++i) {
    const int p = img.point_pixel[i];
    ASSERT_GE(p, 0);
    const Eigen::Vector3d q = T_ps * (*scan.points)[i].getVector3fMap().cast<double>();
    const Eigen::Vector2d centre = img.PixelCentre(p / cols, p % cols);
    EXPECT_LE(std::abs(centre.x() - q.x()), 0.5 * img.pixel_size_m + 1e-9);
    EXPECT_LE(std::abs(centre.y() - q.y()), 0.5 * img.pixel_size_m + 1e-9);
    const Eigen::Vector2d back = img.ToPixel(q.head<2>());
    EXPECT_NEAR(back.x(), p % cols, 0.5 + 1e-9);
    EXPECT_NEAR(back.y(), p / cols, 0.5 + 1e-9);
  }
  // The pixel -> points index lists every projected point exactly once.
  EXPECT_EQ(img.pixel_points.size(), scan.size());
  EXPECT_EQ(img.pixel_offsets.back(), scan.size());
}

TEST(Projection, FootprintKeepsTheMaximumZNormal) {
  Scan scan;
  Normals n;
  AddWall(scan, n, 2.0, -0.1, 0.1, -0.1, 0.1, 0.01);
  // One point tilted 60 deg (z-normal 0.5) next to an upright one in the same pixel.
  scan.points->push_back(pcl::PointXYZ(2.0f, 0.0f, 0.0f));
  n.normal.emplace_back(-0.5f, 0.0f, 0.866f);
  n.curvature.push_back(0.001f);
  scan.points->width = static_cast<uint32_t>(scan.points->size());
  ProjectionParams p;
  p.pixel_size_m = 0.002;
  p.edge_share = 1.0;  // no edge vote here
  p.edge_znormal = 0;
  auto img = ProjectZNormals(scan, n, Frame(), p);
  ASSERT_TRUE(img.status.ok());
  const int px = img.point_pixel.back();
  const int cols = img.znormal.cols;
  EXPECT_FLOAT_EQ(img.znormal(px / cols, px % cols), 1.0f);
  // Points 1 cm (5 px) apart with 5 x 5 px footprints cover (nearly: float rounding may put
  // two neighbours 6 px apart) the whole image; 1 x 1 footprints cover a 25th of it.
  const double painted = cv::countNonZero(img.znormal > 0.5f);
  const double total = img.znormal.rows * img.znormal.cols;
  EXPECT_GT(painted / total, 0.8);
  p.footprint_px = 1;
  auto single = ProjectZNormals(scan, n, Frame(), p);
  ASSERT_TRUE(single.status.ok());
  EXPECT_LT(cv::countNonZero(single.znormal > 0.5f) / total, 0.06);
}

TEST(Projection, TheWallBehindAGapPaintsOnlyTheGapAndDepthEdgesBoundIt) {
  Scan scan;
  Normals n;
  AddWall(scan, n, 2.0, -0.3, -0.02, -0.2, 0.2, 0.004);  // left face
  AddWall(scan, n, 2.0, 0.02, 0.3, -0.2, 0.2, 0.004);    // right face: a 4 cm gap
  const size_t front = scan.size();
  AddWall(scan, n, 2.4, -0.3, 0.3, -0.2, 0.2, 0.004);  // the wall behind, everywhere
  auto img = ProjectZNormals(scan, n, Frame());
  ASSERT_TRUE(img.status.ok());
  size_t back_front = 0, back_hidden = 0;
  for (size_t i = front; i < scan.size(); ++i) {
    const float y = (*scan.points)[i].y;
    if (img.point_front[i]) {
      ++back_front;
      EXPECT_LT(std::abs(y), 0.025f) << "a hidden back point painted at y = " << y;
    } else {
      ++back_hidden;
    }
  }
  EXPECT_GT(back_front, 0u);
  EXPECT_GT(back_hidden, back_front * 5);
  for (size_t i = 0; i < front; ++i) EXPECT_TRUE(img.point_front[i]);
  // A depth edge runs down each side of the gap: the column at y = 0 (u = 0) stays 0 where
  // the boundary is, and the faces left and right are separated.
  const int cols = img.znormal.cols;
  const int row = img.znormal.rows / 2;
  int boundary_cols = 0;
  for (int c = 0; c < cols; ++c) boundary_cols += img.boundary(row, c) ? 1 : 0;
  EXPECT_GE(boundary_cols, 4);
}

TEST(Projection, EdgePointsWinTheVote) {
  Scan scan;
  Normals n;
  AddWall(scan, n, 2.0, -0.2, 0.2, -0.2, 0.2, 0.004);
  // A 1.2 cm band of high-curvature points down the middle (a groove).
  for (size_t i = 0; i < scan.size(); ++i)
    if (std::abs((*scan.points)[i].y) < 0.006f) n.curvature[i] = 0.05f;
  auto img = ProjectZNormals(scan, n, Frame());
  ASSERT_TRUE(img.status.ok());
  const int row = img.znormal.rows / 2;
  int edge_cols = 0;
  for (int c = 0; c < img.znormal.cols; ++c) edge_cols += img.znormal(row, c) == 0.0f ? 1 : 0;
  EXPECT_GE(edge_cols, 3) << "the groove must survive the max-footprint dilation";
  // Without the vote (the thesis's max rule alone) the footprints paint it over.
  ProjectionParams thesis;
  thesis.edge_curvature = 1.0;
  thesis.edge_share = 1.0;
  auto flat = ProjectZNormals(scan, n, Frame(), thesis);
  ASSERT_TRUE(flat.status.ok());
  int flat_edge_cols = 0;
  for (int c = 0; c < flat.znormal.cols; ++c)
    flat_edge_cols += flat.znormal(row, c) == 0.0f ? 1 : 0;
  EXPECT_EQ(flat_edge_cols, 0);
}

TEST(Projection, DensityEqualisationThinsDenseFacesIndependentOfPointOrder) {
  Scan scan;
  Normals n;
  AddWall(scan, n, 2.0, -0.2, 0.2, -0.2, 0.2, 0.002);  // 2 mm spacing
  ProjectionParams p;
  p.pixel_size_m = 0.002;
  p.equalise_spacing_m = 0.004;  // keep about a quarter of the points for painting
  auto a = ProjectZNormals(scan, n, Frame(), p);
  ASSERT_TRUE(a.status.ok());
  // The same points in reverse order give the same image.
  Scan reversed;
  Normals nr;
  for (size_t i = scan.size(); i-- > 0;) {
    reversed.points->push_back((*scan.points)[i]);
    nr.normal.push_back(n.normal[i]);
    nr.curvature.push_back(n.curvature[i]);
  }
  reversed.points->width = static_cast<uint32_t>(reversed.size());
  auto b = ProjectZNormals(reversed, nr, Frame(), p);
  ASSERT_TRUE(b.status.ok());
  ASSERT_EQ(a.znormal.size(), b.znormal.size());
  EXPECT_EQ(cv::countNonZero(a.znormal != b.znormal), 0);
  // Thinned, with 1 x 1 footprints, fewer pixels are painted than without equalisation.
  p.footprint_px = 1;
  auto thin = ProjectZNormals(scan, n, Frame(), p);
  p.equalise_spacing_m = 0;
  auto full = ProjectZNormals(scan, n, Frame(), p);
  ASSERT_TRUE(thin.status.ok() && full.status.ok());
  const double ratio = static_cast<double>(cv::countNonZero(thin.znormal > 0.5f)) /
                       cv::countNonZero(full.znormal > 0.5f);
  EXPECT_GT(ratio, 0.15);
  EXPECT_LT(ratio, 0.40);
  // Every point still gets its pixel (labels go back to all of them).
  for (size_t i = 0; i < scan.size(); ++i) EXPECT_GE(thin.point_pixel[i], 0);
}

TEST(Projection, NothingNearThePileIsAClearError) {
  Scan scan;
  Normals n;
  AddWall(scan, n, 5.0, -0.2, 0.2, -0.2, 0.2, 0.01);  // 3 m behind the face
  auto img = ProjectZNormals(scan, n, Frame());
  EXPECT_FALSE(img.status.ok());
  EXPECT_EQ(img.status.code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace stevedore
