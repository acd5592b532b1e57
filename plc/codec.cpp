#include "plc/codec.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "plc/register_map.hpp"

namespace stevedore::plc {

const char* WordOrderName(WordOrder order) { return order == WordOrder::kAbcd ? "abcd" : "cdab"; }

Expected<WordOrder> ParseWordOrder(std::string_view name) {
  if (name == "abcd" || name == "ABCD") return WordOrder::kAbcd;
  if (name == "cdab" || name == "CDAB") return WordOrder::kCdab;
  return InvalidArgument("word order '" + std::string(name) + "', must be abcd or cdab");
}

void PutU32(uint32_t v, WordOrder order, uint16_t* regs) {
  const auto hi = static_cast<uint16_t>(v >> 16);
  const auto lo = static_cast<uint16_t>(v & 0xFFFFu);
  regs[0] = order == WordOrder::kAbcd ? hi : lo;
  regs[1] = order == WordOrder::kAbcd ? lo : hi;
}

uint32_t GetU32(const uint16_t* regs, WordOrder order) {
  const uint32_t hi = order == WordOrder::kAbcd ? regs[0] : regs[1];
  const uint32_t lo = order == WordOrder::kAbcd ? regs[1] : regs[0];
  return (hi << 16) | lo;
}

void PutI32(int32_t v, WordOrder order, uint16_t* regs) {
  PutU32(static_cast<uint32_t>(v), order, regs);
}

int32_t GetI32(const uint16_t* regs, WordOrder order) {
  return static_cast<int32_t>(GetU32(regs, order));
}

int32_t ScaleToInt32(double value, double scale, bool* clamped) {
  const double x = value * scale;
  constexpr double kMax = std::numeric_limits<int32_t>::max();
  constexpr double kMin = std::numeric_limits<int32_t>::min();
  if (std::isnan(x)) {
    if (clamped) *clamped = true;
    return 0;
  }
  // Compare before rounding so that +-inf and huge values never reach llround.
  if (x >= kMax + 0.5) {
    if (clamped) *clamped = true;
    return std::numeric_limits<int32_t>::max();
  }
  if (x <= kMin - 0.5) {
    if (clamped) *clamped = true;
    return std::numeric_limits<int32_t>::min();
  }
  const long long r = std::llround(x);
  if (r > std::numeric_limits<int32_t>::max()) return std::numeric_limits<int32_t>::max();
  if (r < std::numeric_limits<int32_t>::min()) return std::numeric_limits<int32_t>::min();
  return static_cast<int32_t>(r);
}

PoseSlots EncodePose(const Eigen::Isometry3d& pose, EulerConvention convention, bool* clamped) {
  PoseSlots s{};
  const Eigen::Vector3d t = pose.translation();
  for (int i = 0; i < 3; ++i) s[i] = ScaleToInt32(t[i], kMetresToMicrometres, clamped);
  const std::vector<double> v = RotationToValues(pose.linear(), convention);
  const double scale =
      convention == EulerConvention::kQuaternion ? kQuaternionScale : kRadiansToMillidegrees;
  for (size_t i = 0; i < v.size(); ++i) s[3 + i] = ScaleToInt32(v[i], scale, clamped);
  return s;
}

Expected<Eigen::Isometry3d> DecodePose(const PoseSlots& slots, EulerConvention convention) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) pose.translation()[i] = slots[i] / kMetresToMicrometres;
  std::vector<double> v;
  if (convention == EulerConvention::kQuaternion) {
    for (int i = 0; i < 4; ++i) v.push_back(slots[3 + i] / kQuaternionScale);
  } else {
    for (int i = 0; i < 3; ++i) v.push_back(slots[3 + i] / kRadiansToMillidegrees);
  }
  auto r = RotationFromValues(v, convention);
  if (!r) return r.status();
  pose.linear() = *r;
  return pose;
}

void PutPose(const PoseSlots& slots, WordOrder order, uint16_t* regs) {
  for (int i = 0; i < 7; ++i) PutI32(slots[i], order, regs + 2 * i);
}

PoseSlots GetPose(const uint16_t* regs, WordOrder order) {
  PoseSlots s{};
  for (int i = 0; i < 7; ++i) s[i] = GetI32(regs + 2 * i, order);
  return s;
}

}  // namespace stevedore::plc

namespace stevedore::plc {

std::array<uint16_t, 4> TestPatternRegisters(WordOrder order) {
  static_assert(kTestPatternSize == 4);
  uint32_t float_bits = 0;
  std::memcpy(&float_bits, &kTestPatternFloat, sizeof float_bits);
  std::array<uint16_t, 4> regs{};
  PutU32(float_bits, order, &regs[0]);
  PutU32(static_cast<uint32_t>(kTestPatternInt), order, &regs[2]);
  return regs;
}

}  // namespace stevedore::plc
