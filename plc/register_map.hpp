#pragma once
// The PLC register map, defined once: the server, the simulator, `stevedore plc-map`
// and docs/plc-register-map.md all read it from here.
//
// Holding registers, 0-based on the wire (PLC documentation's 40001 = address 0). Two blocks:
// - PLC -> vision, addresses 0..31, read/write: command, parameters, heartbeat, acks.
// - vision -> PLC, addresses 100..219, read-only: a 24-register header and 4 object slots of
//   24 registers. 120 registers <= 125 (the Modbus limit of one read), so one FC03 read of
//   100..219 returns the status and a whole page of the same result (the server swaps the block
//   under a lock between requests, never during one).
// 32-bit values take two registers, high word first ("ABCD") unless the word order is CDAB.
// No floats (but the test pattern): positions int32 micrometres, angles int32 millidegrees,
// quaternion components int32 x 1e6 (see plc/codec.hpp for the rounding rules).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"

namespace stevedore::plc {

/// Version of this map, in register `interface_version`. Bump on any change of an address,
/// type, scale or meaning; docs/plc-register-map.md carries the same number.
/// 2: result code 9 none_pickable with unpickable_count/unpickable_reason (122, 123), the
/// test pattern (220..223), size_unknown set whenever a size component is unknown. Version 1
/// PLC programs keep working: no address of version 1 moved.
/// 3: result codes 10 scan_incomplete (a degraded scan offers no picks) and 11 shutting_down;
/// frame 2 (container) is no longer documented: it was never sent. No address moved.
inline constexpr uint16_t kInterfaceVersion = 3;

inline constexpr int kPlcBlockStart = 0;
inline constexpr int kPlcBlockSize = 32;
inline constexpr int kVisionBlockStart = 100;
inline constexpr int kVisionHeaderSize = 24;
inline constexpr int kObjectSlotSize = 24;
inline constexpr int kObjectSlots = 4;  ///< slots per page (the most a 125-register read fits)
inline constexpr int kVisionBlockSize = kVisionHeaderSize + kObjectSlots * kObjectSlotSize;
/// The test pattern after the vision block (outside the 120-register read of a page).
inline constexpr int kTestPatternStart = kVisionBlockStart + kVisionBlockSize;  ///< 220
inline constexpr int kTestPatternSize = 4;
inline constexpr int kRegisterCount = kTestPatternStart + kTestPatternSize;  ///< 224
static_assert(kVisionBlockSize <= 125, "status + page must fit one Modbus read");

enum class RegType { kU16, kI16, kU32, kI32, kPose7, kSize3, kF32 };
enum class Access { kReadWrite, kReadOnly };

/// Number of registers a type takes: 1, 1, 2, 2, 14, 6, 2.
int RegisterCount(RegType type);
/// "u16", "i16", "u32", "i32", "pose7", "size3", "f32".
const char* RegTypeName(RegType type);
/// "rw", "ro".
const char* AccessName(Access access);

struct RegisterEntry {
  int address = 0;   ///< first register, 0-based (40001 = 0)
  std::string name;  ///< stable tag name, e.g. "command_seq", "obj0_pose"
  RegType type = RegType::kU16;
  std::string unit;    ///< "" for codes and counters, "um", "mdeg|1e-6", "ms", ...
  double scale = 1.0;  ///< register value = physical value * scale (1 for codes)
  Access access = Access::kReadOnly;
  std::string description;
};

/// Addresses of the PLC -> vision block (read/write).
namespace reg {
inline constexpr int kCommandCode = 0;
inline constexpr int kCommandSeq = 1;
inline constexpr int kParameterSet = 2;
inline constexpr int kRequestPage = 3;
inline constexpr int kMaxObjects = 4;
inline constexpr int kPlcHeartbeat = 5;
inline constexpr int kResultAckSeq = 6;
inline constexpr int kRobotPoseValid = 7;
inline constexpr int kRobotPose = 8;  ///< pose7, 14 registers: 8..21
// Vision -> PLC header (read-only).
inline constexpr int kInterfaceVersionReg = 100;
inline constexpr int kVisionHeartbeat = 101;
inline constexpr int kState = 102;
inline constexpr int kStatusBits = 103;
inline constexpr int kAckSeq = 104;
inline constexpr int kDoneSeq = 105;
inline constexpr int kResultCode = 106;
inline constexpr int kResultSeq = 107;
inline constexpr int kObjectCount = 108;
inline constexpr int kPageIndex = 109;
inline constexpr int kObjectsInPage = 110;
inline constexpr int kObjectsRemaining = 111;
inline constexpr int kOrientation = 112;
inline constexpr int kFrame = 113;
inline constexpr int kActiveParameterSet = 114;
inline constexpr int kPageSize = 115;
inline constexpr int kResultAgeMs = 116;       ///< u32
inline constexpr int kProcessingTimeUs = 118;  ///< u32
inline constexpr int kResultId = 120;          ///< u32
inline constexpr int kUnpickableCount = 122;   ///< boxes found but not offered as picks
inline constexpr int kUnpickableReason = 123;  ///< UnpickableReason of most of them
inline constexpr int kFirstObject = 124;
// Offsets inside an object slot.
inline constexpr int kObjRank = 0;
inline constexpr int kObjLabel = 1;
inline constexpr int kObjScore = 2;
inline constexpr int kObjFlags = 3;
inline constexpr int kObjPose = 4;   ///< pose7, 14 registers
inline constexpr int kObjSize = 18;  ///< size3, 6 registers
// Constants for checking the word order when commissioning (read-only, never change).
inline constexpr int kTestFloat = 220;  ///< f32 kTestPatternFloat
inline constexpr int kTestInt = 222;    ///< i32 kTestPatternInt
}  // namespace reg

/// The test pattern: 123.456f is 0x42F6E979, kTestPatternInt 0x01020304; with ABCD, register
/// 220 = 0x42F6, 221 = 0xE979, 222 = 0x0102, 223 = 0x0304; CDAB swaps each pair. Four
/// distinct bytes per value, so a byte swap shows too.
inline constexpr float kTestPatternFloat = 123.456f;
inline constexpr int32_t kTestPatternInt = 0x01020304;

/// Command codes (register command_code).
enum class Command : uint16_t {
  kNone = 0,
  kCaptureDetect = 1,       ///< capture a new scan and detect
  kDetectLast = 2,          ///< detect again on the last capture (e.g. after a parameter change)
  kGetPage = 3,             ///< show page `request_page` of the current result
  kNextPage = 4,            ///< show the page after the current one (page size 1: next object)
  kClearResults = 5,        ///< drop the current result
  kSelectParameterSet = 6,  ///< make `parameter_set` the active recipe
};

/// Register `state`.
enum class State : uint16_t {
  kStarting = 0,   ///< never published: the block is filled before the port opens
  kReady = 1,      ///< idle, no unacknowledged result
  kBusy = 2,       ///< a command is running
  kDoneOk = 3,     ///< the last command finished with result_code ok
  kDoneNotOk = 4,  ///< the last command finished with another result code
  kError = 5,      ///< idle and the sensor reports not ok
};

/// Bits of register `status_bits`.
namespace status_bit {
inline constexpr uint16_t kReady = 1u << 0;  ///< accepts a command now (not busy)
inline constexpr uint16_t kAck = 1u << 1;    ///< command ack_seq was accepted
inline constexpr uint16_t kNack = 1u << 2;   ///< command ack_seq was rejected (see result_code)
inline constexpr uint16_t kBusy = 1u << 3;   ///< a command is running
inline constexpr uint16_t kResultValid = 1u << 4;   ///< a result is present and not yet acked
inline constexpr uint16_t kError = 1u << 5;         ///< the last finished command failed
inline constexpr uint16_t kWatchdogLost = 1u << 6;  ///< plc_heartbeat stopped changing
inline constexpr uint16_t kSensorOk = 1u << 7;      ///< the backend reports the sensor ok
inline constexpr uint16_t kOverrun = 1u << 8;       ///< a result replaced an unacked one, or a
                                                    ///< command came while busy
}  // namespace status_bit

/// Register `result_code`: 0 means "nothing done yet", so an all-zero block never says ok.
enum class ResultCode : uint16_t {
  kNone = 0,
  kOk = 1,
  kNoObjects = 2,
  kCaptureFailed = 3,
  kBusy = 4,
  kUnknownCommand = 5,
  kBadParameter = 6,
  kNotCalibrated = 7,
  kInternalError = 8,
  kNonePickable = 9,     ///< boxes found, none offered: unpickable_count, unpickable_reason say why
  kScanIncomplete = 10,  ///< the scan lost too many profiles (source.max_*): no result, rescan
  kShuttingDown = 11,    ///< stevedored is stopping: the command was refused (NACK)
};

/// Register `unpickable_reason`: why most of the boxes found were not offered as picks.
enum class UnpickableReason : uint16_t {
  kNone = 0,        ///< every box found is a pick (or none was found)
  kConfidence = 1,  ///< below picks.min_confidence
  kWorkspace = 2,   ///< outside the workspace
  kGripperFit = 3,  ///< the suction area does not fit the face
  kBlocked = 4,     ///< an unpickable box rests on it
  kOther = 5,
};
const char* ResultCodeName(ResultCode code);
/// A code that comes with a (possibly empty) result in the block: ok, no_objects and
/// none_pickable; every other code leaves no result and sets the error bit.
constexpr bool IsResultCode(ResultCode code) {
  return code == ResultCode::kOk || code == ResultCode::kNoObjects ||
         code == ResultCode::kNonePickable;
}

/// Register `frame`: the frame the object poses are expressed in.
enum class Frame : uint16_t {
  kSensor = 0,     ///< docs/frames.md sensor frame S
  kRobotBase = 1,  ///< robot base (after hand-eye / extrinsic calibration)
  // 2 is kept free for a container frame: the cell configuration has no container calibration
  // (T_container_sensor) to express poses in, so the service never sends it.
};
const char* FrameName(Frame frame);
/// "sensor", "robot_base" (config files); INVALID_ARGUMENT otherwise.
Expected<Frame> ParseFrame(std::string_view name);

/// Object flags (register obj<N>_flags).
namespace object_flag {
inline constexpr uint16_t kPoseClamped = 1u << 0;  ///< a pose value was out of int32 range or
                                                   ///< not finite and was clamped / zeroed
inline constexpr uint16_t kSizeUnknown = 1u << 1;  ///< a component of obj<N>_size is 0 (not
                                                   ///< measured, usually the depth)
inline constexpr uint16_t kReplay = 1u << 2;       ///< dry run: the object comes from a replayed
                                                   ///< recording, not from the cell (do not pick)
}  // namespace object_flag

/// Every entry of the map, ascending by address; object slots expand to obj0_... obj3_...
const std::vector<RegisterEntry>& RegisterMap();

/// Address of field `offset` (reg::kObj...) of object slot `slot` (0..kObjectSlots-1).
constexpr int ObjectAddress(int slot, int offset) {
  return reg::kFirstObject + slot * kObjectSlotSize + offset;
}

}  // namespace stevedore::plc
