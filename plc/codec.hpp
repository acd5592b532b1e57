#pragma once
// Values <-> Modbus registers, packed by hand (libmodbus 3.1.6's modbus_set_float_* helpers put
// wrong bytes on the wire for some orders, and we send no floats anyway).
//
// 32-bit values: ABCD = high word in the lower address, each word big-endian on the wire (the
// Modbus default and what Siemens/Rockwell DINT mapping expects); CDAB = low word first.
// Scaled values: register = round(value * scale), rounding half away from zero (std::llround),
// saturating at the int32 limits; NaN becomes 0. Both cases set the object flag pose_clamped.
//
// A pose is 7 x int32: x, y, z in micrometres, then the orientation per convention:
// zyx_kuka_abc: A, B, C [mdeg], 0; xyz_fixed: roll, pitch, yaw [mdeg], 0; quaternion: w, x, y, z
// x 1e6 (canonical sign w >= 0, vision/pose/orientation.hpp). Resolution: 1 um, 0.001 deg,
// 1e-6 per quaternion component (~0.0001 deg); range: +-2147 m.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <span>

#include "core/status.hpp"
#include "vision/pose/orientation.hpp"

namespace stevedore::plc {

enum class WordOrder {
  kAbcd,  ///< "abcd": high word first (default)
  kCdab,  ///< "cdab": low word first
};
const char* WordOrderName(WordOrder order);
Expected<WordOrder> ParseWordOrder(std::string_view name);

inline constexpr double kMetresToMicrometres = 1e6;
inline constexpr double kRadiansToMillidegrees = 180000.0 / 3.14159265358979323846;
inline constexpr double kQuaternionScale = 1e6;

/// Writes `v` into regs[0], regs[1] in the given order.
void PutU32(uint32_t v, WordOrder order, uint16_t* regs);
uint32_t GetU32(const uint16_t* regs, WordOrder order);
/// The four test-pattern registers (register_map.hpp, reg::kTestFloat) in `order`.
std::array<uint16_t, 4> TestPatternRegisters(WordOrder order);
void PutI32(int32_t v, WordOrder order, uint16_t* regs);
int32_t GetI32(const uint16_t* regs, WordOrder order);

/// round(value * scale) half away from zero, saturated to int32; NaN -> 0. `*clamped` (if given)
/// is set to true when saturation or NaN happened, untouched otherwise.
int32_t ScaleToInt32(double value, double scale, bool* clamped = nullptr);

using PoseSlots = std::array<int32_t, 7>;

/// The 7 int32 of a pose (metres, rotation) in a convention; see the header comment.
PoseSlots EncodePose(const Eigen::Isometry3d& pose,
                     EulerConvention convention,
                     bool* clamped = nullptr);
/// Inverse of EncodePose (up to the resolution); INVALID_ARGUMENT for a zero quaternion.
Expected<Eigen::Isometry3d> DecodePose(const PoseSlots& slots, EulerConvention convention);

/// Pose slots <-> 14 registers.
void PutPose(const PoseSlots& slots, WordOrder order, uint16_t* regs);
PoseSlots GetPose(const uint16_t* regs, WordOrder order);

}  // namespace stevedore::plc
