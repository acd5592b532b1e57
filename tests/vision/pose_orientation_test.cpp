#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "vision/geometry.hpp"
#include "vision/pose/orientation.hpp"

namespace stevedore {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Matrix3d RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  return q.toRotationMatrix();
}

Eigen::Vector4d Wxyz(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

TEST(OrientationTest, ConventionNamesRoundTrip) {
  for (EulerConvention c :
       {EulerConvention::kZyxKukaAbc, EulerConvention::kXyzFixed, EulerConvention::kQuaternion}) {
    const auto parsed = ParseEulerConvention(EulerConventionName(c));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, c);
  }
  EXPECT_STREQ(EulerConventionName(EulerConvention::kZyxKukaAbc), "zyx_kuka_abc");
  EXPECT_STREQ(EulerConventionName(EulerConvention::kXyzFixed), "xyz_fixed");
  EXPECT_STREQ(EulerConventionName(EulerConvention::kQuaternion), "quaternion");
  const auto bad = ParseEulerConvention("rpy");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("zyx_kuka_abc"), std::string::npos);
}

TEST(OrientationTest, KnownValues) {
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(),
                        z = Eigen::Vector3d::UnitZ();
  EXPECT_TRUE((RotationFromZyx(90 * kDeg, 0, 0) * x).isApprox(y, 1e-12));   // A alone: x -> y
  EXPECT_TRUE((RotationFromZyx(0, 90 * kDeg, 0) * x).isApprox(-z, 1e-12));  // B alone: x -> -z
  EXPECT_TRUE((RotationFromZyx(0, 0, 90 * kDeg) * y).isApprox(z, 1e-12));   // C alone: y -> z
  // Intrinsic order: A about Z first, then B about the new Y' (= old y after A: -x).
  const Eigen::Matrix3d ab = RotationFromZyx(90 * kDeg, 90 * kDeg, 0);
  EXPECT_TRUE((ab * z).isApprox(y, 1e-12));
  EXPECT_TRUE((ab * x).isApprox(-z, 1e-12));
  // Fixed axes: roll about X first, then yaw about the fixed Z: y -> z -> z.
  EXPECT_TRUE((RotationFromXyzFixed(90 * kDeg, 0, 90 * kDeg) * y).isApprox(z, 1e-12));
  EXPECT_TRUE((RotationFromXyzFixed(90 * kDeg, 0, 90 * kDeg) * x).isApprox(y, 1e-12));

  const Eigen::Vector4d q = QuaternionWxyzFromRotation(RotationFromZyx(90 * kDeg, 0, 0));
  EXPECT_TRUE(q.isApprox(Eigen::Vector4d(std::sqrt(0.5), 0, 0, std::sqrt(0.5)), 1e-12));
  // 180 deg about x: w = 0, tie rule makes x positive.
  const Eigen::Vector4d q180 =
      QuaternionWxyzFromRotation(Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix());
  EXPECT_NEAR(q180(0), 0, 1e-12);
  EXPECT_NEAR(q180(1), 1, 1e-12);

  const Eigen::Vector3d abc = ZyxFromRotation(RotationFromZyx(0.3, -0.2, 1.1));
  EXPECT_TRUE(abc.isApprox(Eigen::Vector3d(0.3, -0.2, 1.1), 1e-12));
  const Eigen::Vector3d rpy = XyzFixedFromRotation(RotationFromZyx(0.3, -0.2, 1.1));
  EXPECT_TRUE(rpy.isApprox(Eigen::Vector3d(1.1, -0.2, 0.3), 1e-12));
}

TEST(OrientationTest, RandomRotationsRoundTripAgainstQuaternions) {
  std::mt19937 rng(42);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Matrix3d R = RandomRotation(rng);
    const Eigen::Vector3d abc = ZyxFromRotation(R);
    EXPECT_LE(std::abs(abc(1)), M_PI / 2 + 1e-12);
    EXPECT_TRUE(RotationFromZyx(abc(0), abc(1), abc(2)).isApprox(R, 1e-12));
    // Against quaternion composition qz(A) qy(B) qx(C) (Eigen, not our code).
    const Eigen::Quaterniond q_ref = Eigen::AngleAxisd(abc(0), Eigen::Vector3d::UnitZ()) *
                                     Eigen::AngleAxisd(abc(1), Eigen::Vector3d::UnitY()) *
                                     Eigen::AngleAxisd(abc(2), Eigen::Vector3d::UnitX());
    const Eigen::Vector4d q = QuaternionWxyzFromRotation(R);
    EXPECT_GE(q(0), 0.0);
    EXPECT_NEAR(q.norm(), 1.0, 1e-12);
    EXPECT_TRUE(q.isApprox(CanonicalQuaternionWxyz(Wxyz(q_ref)), 1e-10));
    const auto R_q = RotationFromQuaternionWxyz(q);
    ASSERT_TRUE(R_q.ok());
    EXPECT_TRUE(R_q->isApprox(R, 1e-12));

    const Eigen::Vector3d rpy = XyzFixedFromRotation(R);
    EXPECT_TRUE(RotationFromXyzFixed(rpy(0), rpy(1), rpy(2)).isApprox(R, 1e-12));
    EXPECT_TRUE(rpy.isApprox(RollPitchYaw(R), 1e-7));  // thesis convention (asin-based)

    for (EulerConvention c :
         {EulerConvention::kZyxKukaAbc, EulerConvention::kXyzFixed, EulerConvention::kQuaternion}) {
      const auto back = RotationFromValues(RotationToValues(R, c), c);
      ASSERT_TRUE(back.ok()) << EulerConventionName(c);
      EXPECT_TRUE(back->isApprox(R, 1e-12)) << EulerConventionName(c);
    }
  }
}

TEST(OrientationTest, NearGimbalLockMatrixRoundTrips) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  for (double b0 : {90 * kDeg, -90 * kDeg})
    for (double db : {-1e-6, 0.0, 1e-6})
      for (int i = 0; i < 200; ++i) {
        const double a = angle(rng), c = angle(rng), b = b0 + db;
        const Eigen::Matrix3d R = RotationFromZyx(a, b, c);
        const Eigen::Vector3d abc = ZyxFromRotation(R);
        ASSERT_TRUE(abc.allFinite());
        const Eigen::Matrix3d R2 = RotationFromZyx(abc(0), abc(1), abc(2));
        EXPECT_LT((R2 - R).cwiseAbs().maxCoeff(), 1e-9) << "b - b0 = " << db;
        EXPECT_TRUE(QuaternionWxyzFromRotation(R2).isApprox(QuaternionWxyzFromRotation(R), 1e-9));
        const Eigen::Vector3d rpy = XyzFixedFromRotation(R);
        EXPECT_LT((RotationFromXyzFixed(rpy(0), rpy(1), rpy(2)) - R).cwiseAbs().maxCoeff(), 1e-9);
        if (db == 0.0) {
          EXPECT_EQ(abc(0), 0.0);  // documented: A (yaw) = 0 at the lock
        }
        if (db != 0.0) {  // away from the lock B is unique (|B| <= 90 deg: 90 + e -> 90 - e)
          EXPECT_NEAR(std::abs(abc(1)), M_PI / 2 - 1e-6, 1e-9);
        }
      }
}

TEST(OrientationTest, BadValuesFail) {
  EXPECT_FALSE(RotationFromValues({0.1, 0.2}, EulerConvention::kZyxKukaAbc).ok());
  EXPECT_FALSE(RotationFromValues({1, 0, 0}, EulerConvention::kQuaternion).ok());
  EXPECT_FALSE(RotationFromValues({0, NAN, 0}, EulerConvention::kXyzFixed).ok());
  EXPECT_FALSE(RotationFromValues({0, 0, 0, 0}, EulerConvention::kQuaternion).ok());
  EXPECT_FALSE(RotationFromQuaternionWxyz(Eigen::Vector4d(NAN, 0, 0, 1)).ok());
  const auto q = RotationFromValues({2, 0, 0, 0}, EulerConvention::kQuaternion);  // normalised
  ASSERT_TRUE(q.ok());
  EXPECT_TRUE(q->isApprox(Eigen::Matrix3d::Identity(), 1e-12));
}

}  // namespace
}  // namespace stevedore
