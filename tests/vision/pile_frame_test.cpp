#include "vision/detect/pile_frame.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace stevedore {
namespace {

constexpr double kDeg = M_PI / 180;

/// A container seen from the sensor at the origin: the pile face at distance 2 m turned by
/// `yaw` about the vertical and tilted back by `tilt` (a plane through (2, 0, 0)), a floor at
/// z = -1, the left wall at y = 1.2, all rotated about the sensor's x axis by `roll` (a sensor
/// mounted slightly rolled), with 1 mm noise on the face and an unrelated outlier cloud.
struct Container {
  Scan scan;
  Normals normals;
  Eigen::Vector3d face_normal;  ///< towards the sensor
  Eigen::Vector3d up;
  size_t face_points = 0;
};

Container MakeContainer(
    double yaw, double tilt, double roll, bool back_layer = false, uint64_t seed = 7) {
  Container c;
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::normal_distribution<double> noise(0.0, 0.001);
  std::uniform_real_distribution<double> any(-1.5, 3.0);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d n_face =
      (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(-tilt, Eigen::Vector3d::UnitY()) * Eigen::Vector3d(-1, 0, 0));
  // In-plane directions of the face: horizontal and up the face.
  const Eigen::Vector3d h = Eigen::Vector3d::UnitZ().cross(n_face).normalized();
  const Eigen::Vector3d v = n_face.cross(h).normalized();
  auto add = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    const Eigen::Vector3d q = R * p, m = R * n;
    c.scan.points->push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()),
                                           static_cast<float>(q.z())));
    c.normals.normal.push_back(m.cast<float>());
    c.normals.curvature.push_back(0.001f);
  };
  const Eigen::Vector3d centre(2, 0, 0);
  for (double a = -1.0; a <= 1.0; a += 0.01)
    for (double b = -0.9; b <= 0.9; b += 0.01, ++c.face_points)
      add(centre + a * h + b * v + noise(rng) * n_face, n_face);
  if (back_layer) {  // a smaller facing plane 0.4 m behind, turned 15 deg: a layer further in
    const Eigen::Vector3d nb =
        Eigen::AngleAxisd(15 * kDeg, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(-1, 0, 0);
    const Eigen::Vector3d hb = Eigen::Vector3d::UnitZ().cross(nb).normalized();
    for (double a = -0.9; a <= 0.9; a += 0.01)
      for (double b = -0.6; b <= 0.6; b += 0.01)
        add(Eigen::Vector3d(2.4, 0, 0) + a * hb + b * Eigen::Vector3d::UnitZ(), nb);
  }
  for (double x = 0.8; x <= 3.0; x += 0.02)
    for (double y = -1.1; y <= 1.1; y += 0.02) add({x, y, -1.0}, {0, 0, 1});
  for (double x = 0.8; x <= 3.0; x += 0.02)
    for (double z = -0.9; z <= 0.9; z += 0.02) add({x, 1.2, z}, {0, -1, 0});
  for (int k = 0; k < 2000; ++k) {  // clutter with random normals
    Eigen::Vector3d n(any(rng), any(rng), any(rng));
    add({any(rng), any(rng), any(rng)}, n.normalized());
  }
  c.scan.points->width = static_cast<uint32_t>(c.scan.points->size());
  c.scan.points->height = 1;
  c.face_normal = R * n_face;
  c.up = R * Eigen::Vector3d::UnitZ();
  return c;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

TEST(PileFrame, FindsAFaceTurnedAndTiltedAndTheContainersUpDirection) {
  const Container c = MakeContainer(8 * kDeg, 3 * kDeg, 4 * kDeg);
  auto frame = FindPileFrame(c.scan, c.normals);
  ASSERT_TRUE(frame.status.ok()) << frame.status.ToString();
  const Eigen::Matrix3d R = frame.T_sensor_pile.linear();
  EXPECT_LT(AngleDeg(R.col(2), c.face_normal), 0.1);
  EXPECT_LT(AngleDeg(frame.face.normal, c.face_normal), 0.1);
  EXPECT_TRUE(frame.axes_from_container) << frame.axis_votes << " votes";
  // y = the container's up (the floor's normal), within the face: the sensor's 4 deg roll
  // must not leak into it. x completes a right-handed frame, to the right as seen.
  const Eigen::Vector3d up_in_face = c.up - c.up.dot(c.face_normal) * c.face_normal;
  EXPECT_LT(AngleDeg(R.col(1), up_in_face), 0.5);
  EXPECT_NEAR(R.col(0).cross(R.col(1)).dot(R.col(2)), 1.0, 1e-9);
  // The origin lies on the face plane, among the face points.
  EXPECT_LT(std::abs(frame.face.Distance(frame.T_sensor_pile.translation())), 1e-9);
  EXPECT_LT(std::abs(c.face_normal.dot(frame.T_sensor_pile.translation() -
                                       Eigen::AngleAxisd(4 * kDeg, Eigen::Vector3d::UnitX()) *
                                           Eigen::Vector3d(2, 0, 0))),
            0.002);
  EXPECT_GE(frame.inliers, c.face_points / 2);  // the candidates are a subsample
}

TEST(PileFrame, SameScanSameSeedGivesTheSameFrameBitForBit) {
  const Container c = MakeContainer(-5 * kDeg, 0.0, 0.0);
  auto a = FindPileFrame(c.scan, c.normals), b = FindPileFrame(c.scan, c.normals);
  ASSERT_TRUE(a.status.ok() && b.status.ok());
  EXPECT_EQ(a.T_sensor_pile.matrix(), b.T_sensor_pile.matrix());
  EXPECT_EQ(a.inliers, b.inliers);
}

TEST(PileFrame, TheFaceWithTheMostPointsWinsOverALayerBehindIt) {
  // Two planes face the sensor: the 2 x 1.8 m face and a 1.8 x 1.2 m layer 0.4 m behind it,
  // turned 15 deg. The trial with the most inliers must win, with many trials or few.
  const Container c = MakeContainer(0.0, 0.0, 0.0, /*back_layer=*/true);
  for (int trials : {200, 20}) {
    PileFrameParams p;
    p.ransac_iterations = trials;
    auto frame = FindPileFrame(c.scan, c.normals, p);
    ASSERT_TRUE(frame.status.ok()) << frame.status.ToString();
    EXPECT_LT(AngleDeg(frame.face.normal, c.face_normal), 0.1) << trials << " trials";
    EXPECT_NEAR(frame.T_sensor_pile.translation().x(), 2.0, 0.002) << trials << " trials";
  }
}

TEST(PileFrame, ThreePointsGiveTheirPlane) {
  Container c = MakeContainer(0.0, 0.0, 0.0);
  PileFrameParams p;
  p.method = PileFrameParams::Method::kThreePoints;
  p.three_points = {Eigen::Vector3d(2, 1, 0), Eigen::Vector3d(2, -1, 0), Eigen::Vector3d(2, 0, 1)};
  auto frame = FindPileFrame(c.scan, c.normals, p);
  ASSERT_TRUE(frame.status.ok()) << frame.status.ToString();
  EXPECT_LT(AngleDeg(frame.face.normal, Eigen::Vector3d(-1, 0, 0)), 1e-9);
  p.three_points[2] = Eigen::Vector3d(2, 0, 0);  // on the line through the other two
  auto bad = FindPileFrame(c.scan, c.normals, p);
  ASSERT_FALSE(bad.status.ok());
  EXPECT_NE(bad.status.message().find("collinear"), std::string::npos);
}

TEST(PileFrame, NoFacingPointsIsAClearError) {
  Container c = MakeContainer(0.0, 0.0, 0.0);
  for (auto& n : c.normals.normal) n = Eigen::Vector3f(0, 0, 1);  // everything is floor
  auto frame = FindPileFrame(c.scan, c.normals);
  ASSERT_FALSE(frame.status.ok());
  EXPECT_NE(frame.status.message().find("no pile face"), std::string::npos)
      << frame.status.ToString();
}

TEST(PileFrame, NormalsOfAnotherScanAreRefused) {
  Container c = MakeContainer(0.0, 0.0, 0.0);
  c.normals.normal.pop_back();
  auto frame = FindPileFrame(c.scan, c.normals);
  ASSERT_FALSE(frame.status.ok());
  EXPECT_NE(frame.status.message().find("do not belong"), std::string::npos);
}

}  // namespace
}  // namespace stevedore
