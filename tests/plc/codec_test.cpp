// Register packing of 32-bit values and poses: the exact register values (wire bytes are pinned
// against the running server in modbus_server_test.cpp).
#include "plc/codec.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace stevedore::plc {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(Codec, U32WordOrders) {
  uint16_t r[2];
  PutU32(0x12345678u, WordOrder::kAbcd, r);
  EXPECT_EQ(r[0], 0x1234);
  EXPECT_EQ(r[1], 0x5678);
  EXPECT_EQ(GetU32(r, WordOrder::kAbcd), 0x12345678u);
  PutU32(0x12345678u, WordOrder::kCdab, r);
  EXPECT_EQ(r[0], 0x5678);
  EXPECT_EQ(r[1], 0x1234);
  EXPECT_EQ(GetU32(r, WordOrder::kCdab), 0x12345678u);
}

TEST(Codec, NegativeI32IsTwosComplement) {
  uint16_t r[2];
  PutI32(-2, WordOrder::kAbcd, r);
  EXPECT_EQ(r[0], 0xFFFF);
  EXPECT_EQ(r[1], 0xFFFE);
  EXPECT_EQ(GetI32(r, WordOrder::kAbcd), -2);
  PutI32(-1234567, WordOrder::kCdab, r);  // -1234567 = 0xFFED2979
  EXPECT_EQ(r[0], 0x2979);
  EXPECT_EQ(r[1], 0xFFED);
  EXPECT_EQ(GetI32(r, WordOrder::kCdab), -1234567);
  for (int32_t v : {std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max(), 0})
    for (WordOrder o : {WordOrder::kAbcd, WordOrder::kCdab}) {
      PutI32(v, o, r);
      EXPECT_EQ(GetI32(r, o), v);
    }
}

TEST(Codec, RoundingIsHalfAwayFromZeroAndSaturates) {
  EXPECT_EQ(ScaleToInt32(0.0000005, 1e6), 1);  // 0.5 um -> 1
  EXPECT_EQ(ScaleToInt32(-0.0000005, 1e6), -1);
  EXPECT_EQ(ScaleToInt32(0.00000049, 1e6), 0);
  EXPECT_EQ(ScaleToInt32(1.2345674, 1e6), 1234567);
  bool clamped = false;
  EXPECT_EQ(ScaleToInt32(1.0, 1e6, &clamped), 1000000);
  EXPECT_FALSE(clamped);
  EXPECT_EQ(ScaleToInt32(3000.0, 1e6, &clamped), std::numeric_limits<int32_t>::max());
  EXPECT_TRUE(clamped);
  clamped = false;
  EXPECT_EQ(ScaleToInt32(-3000.0, 1e6, &clamped), std::numeric_limits<int32_t>::min());
  EXPECT_TRUE(clamped);
  clamped = false;
  EXPECT_EQ(ScaleToInt32(std::nan(""), 1e6, &clamped), 0);
  EXPECT_TRUE(clamped);
  clamped = false;
  EXPECT_EQ(ScaleToInt32(-INFINITY, 1e6, &clamped), std::numeric_limits<int32_t>::min());
  EXPECT_TRUE(clamped);
}

TEST(Codec, PoseSlotsPerConvention) {
  // 90 deg about z, at (1.5 m, -0.25 m, 0.000001 m).
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(1.5, -0.25, 0.000001);
  const PoseSlots zyx = EncodePose(T, EulerConvention::kZyxKukaAbc);
  EXPECT_EQ(zyx, (PoseSlots{1500000, -250000, 1, 90000, 0, 0, 0}));
  const PoseSlots xyz = EncodePose(T, EulerConvention::kXyzFixed);
  EXPECT_EQ(xyz, (PoseSlots{1500000, -250000, 1, 0, 0, 90000, 0}));
  const PoseSlots q = EncodePose(T, EulerConvention::kQuaternion);
  const int32_t c = static_cast<int32_t>(std::lround(std::sqrt(0.5) * 1e6));  // 707107
  EXPECT_EQ(q, (PoseSlots{1500000, -250000, 1, c, 0, 0, c}));
}

TEST(Codec, PoseRegistersAbcdAndCdab) {
  const PoseSlots s{1, -1, 0x12345678, 0, 0, 0, -2};
  uint16_t r[14];
  PutPose(s, WordOrder::kAbcd, r);
  EXPECT_EQ(r[0], 0x0000);
  EXPECT_EQ(r[1], 0x0001);
  EXPECT_EQ(r[2], 0xFFFF);
  EXPECT_EQ(r[3], 0xFFFF);
  EXPECT_EQ(r[4], 0x1234);
  EXPECT_EQ(r[5], 0x5678);
  EXPECT_EQ(GetPose(r, WordOrder::kAbcd), s);
  PutPose(s, WordOrder::kCdab, r);
  EXPECT_EQ(r[4], 0x5678);
  EXPECT_EQ(r[5], 0x1234);
  EXPECT_EQ(r[12], 0xFFFE);
  EXPECT_EQ(GetPose(r, WordOrder::kCdab), s);
}

TEST(Codec, RandomPosesRoundTripWithinResolution) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pos(-5.0, 5.0), ang(-kPi, kPi);
  for (EulerConvention conv :
       {EulerConvention::kZyxKukaAbc, EulerConvention::kXyzFixed, EulerConvention::kQuaternion}) {
    for (int i = 0; i < 500; ++i) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = RotationFromZyx(ang(rng), ang(rng) / 2, ang(rng));
      T.translation() = Eigen::Vector3d(pos(rng), pos(rng), pos(rng));
      const auto back = DecodePose(EncodePose(T, conv), conv);
      ASSERT_TRUE(back.ok());
      EXPECT_LE((back->translation() - T.translation()).cwiseAbs().maxCoeff(), 0.5e-6 + 1e-12);
      const double angle = Eigen::AngleAxisd(back->linear().transpose() * T.linear()).angle();
      // 0.0005 deg per Euler angle (x3) or 5e-7 per quaternion component.
      EXPECT_LT(angle * 180 / kPi, 0.002) << EulerConventionName(conv);
    }
  }
}

TEST(Codec, ZeroQuaternionDoesNotDecode) {
  EXPECT_FALSE(DecodePose(PoseSlots{0, 0, 0, 0, 0, 0, 0}, EulerConvention::kQuaternion).ok());
}

TEST(Codec, ParseWordOrder) {
  EXPECT_EQ(*ParseWordOrder("cdab"), WordOrder::kCdab);
  EXPECT_EQ(*ParseWordOrder("ABCD"), WordOrder::kAbcd);
  EXPECT_FALSE(ParseWordOrder("badc").ok());
}

}  // namespace
}  // namespace stevedore::plc
