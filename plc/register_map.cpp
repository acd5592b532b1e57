#include "plc/register_map.hpp"

#include <algorithm>

namespace stevedore::plc {

int RegisterCount(RegType type) {
  switch (type) {
    case RegType::kU16:
    case RegType::kI16:
      return 1;
    case RegType::kU32:
    case RegType::kI32:
    case RegType::kF32:
      return 2;
    case RegType::kPose7:
      return 14;
    case RegType::kSize3:
      return 6;
  }
  return 1;
}

const char* RegTypeName(RegType type) {
  switch (type) {
    case RegType::kU16:
      return "u16";
    case RegType::kI16:
      return "i16";
    case RegType::kU32:
      return "u32";
    case RegType::kI32:
      return "i32";
    case RegType::kF32:
      return "f32";
    case RegType::kPose7:
      return "pose7";
    case RegType::kSize3:
      return "size3";
  }
  return "?";
}

const char* AccessName(Access access) { return access == Access::kReadWrite ? "rw" : "ro"; }

const char* ResultCodeName(ResultCode code) {
  switch (code) {
    case ResultCode::kNone:
      return "none";
    case ResultCode::kOk:
      return "ok";
    case ResultCode::kNoObjects:
      return "no_objects";
    case ResultCode::kCaptureFailed:
      return "capture_failed";
    case ResultCode::kBusy:
      return "busy";
    case ResultCode::kUnknownCommand:
      return "unknown_command";
    case ResultCode::kBadParameter:
      return "bad_parameter";
    case ResultCode::kNotCalibrated:
      return "not_calibrated";
    case ResultCode::kNonePickable:
      return "none_pickable";
    case ResultCode::kInternalError:
      return "internal_error";
    case ResultCode::kScanIncomplete:
      return "scan_incomplete";
    case ResultCode::kShuttingDown:
      return "shutting_down";
  }
  return "?";
}

const char* FrameName(Frame frame) {
  switch (frame) {
    case Frame::kSensor:
      return "sensor";
    case Frame::kRobotBase:
      return "robot_base";
  }
  return "?";
}

Expected<Frame> ParseFrame(std::string_view name) {
  for (Frame f : {Frame::kSensor, Frame::kRobotBase})
    if (name == FrameName(f)) return f;
  return InvalidArgument("frame '" + std::string(name) + "', must be sensor or robot_base");
}

namespace {

constexpr const char* kPoseUnit = "um; mdeg or 1e-6";
constexpr const char* kPoseDescription =
    "x, y, z [um], then A, B, C [mdeg] + 0 (zyx_kuka_abc), roll, pitch, yaw [mdeg] + 0 "
    "(xyz_fixed) or qw, qx, qy, qz [x 1e6] (quaternion), per `orientation`; 7 x i32";

std::vector<RegisterEntry> BuildMap() {
  const Access rw = Access::kReadWrite;
  const Access ro = Access::kReadOnly;
  std::vector<RegisterEntry> m = {
      {reg::kCommandCode, "command_code", RegType::kU16, "", 1, rw,
       "1 capture+detect, 2 detect last capture, 3 get page, 4 next page, 5 clear results, "
       "6 select parameter set"},
      {reg::kCommandSeq, "command_seq", RegType::kU16, "", 1, rw,
       "any change triggers the command; write code, parameters and seq in one FC16 write"},
      {reg::kParameterSet, "parameter_set", RegType::kU16, "", 1, rw,
       "recipe / parameter set for commands 1, 2 and 6"},
      {reg::kRequestPage, "request_page", RegType::kU16, "", 1, rw, "page for command 3, 0-based"},
      {reg::kMaxObjects, "max_objects", RegType::kU16, "", 1, rw,
       "most objects a result may hold (commands 1, 2); 0 = no limit"},
      {reg::kPlcHeartbeat, "plc_heartbeat", RegType::kU16, "", 1, rw,
       "change it at least once per watchdog period; otherwise plc_watchdog_lost is set"},
      {reg::kResultAckSeq, "result_ack_seq", RegType::kU16, "", 1, rw,
       "write result_seq here once the result is consumed: clears result_valid, state -> ready"},
      {reg::kRobotPoseValid, "robot_pose_valid", RegType::kU16, "", 1, rw,
       "1 = robot_pose holds the flange pose at capture time (robot-mounted sensor)"},
      {reg::kRobotPose, "robot_pose", RegType::kPose7, kPoseUnit, 1e6, rw,
       std::string("T_base_flange at capture, latched with the command; ") + kPoseDescription},
      {reg::kInterfaceVersionReg, "interface_version", RegType::kU16, "", 1, ro,
       "version of this register map"},
      {reg::kVisionHeartbeat, "vision_heartbeat", RegType::kU16, "", 1, ro,
       "incremented every heartbeat period (default 500 ms), wraps 65535 -> 0"},
      {reg::kState, "state", RegType::kU16, "", 1, ro,
       "1 ready, 2 busy, 3 done ok, 4 done not ok, 5 error"},
      {reg::kStatusBits, "status_bits", RegType::kU16, "", 1, ro,
       "bit 0 ready, 1 ack, 2 nack, 3 busy, 4 result valid, 5 error, 6 PLC watchdog lost, "
       "7 sensor ok, 8 overrun"},
      {reg::kAckSeq, "ack_seq", RegType::kU16, "", 1, ro,
       "command_seq of the last command seen (accepted: ack bit, rejected: nack bit)"},
      {reg::kDoneSeq, "done_seq", RegType::kU16, "", 1, ro,
       "command_seq of the last accepted command that finished"},
      {reg::kResultCode, "result_code", RegType::kU16, "", 1, ro,
       "outcome of the last command: 0 none, 1 ok, 2 no objects, 3 capture failed, 4 busy, "
       "5 unknown command, 6 bad parameter, 7 not calibrated, 8 internal error, 9 boxes found "
       "but none pickable (see unpickable_reason), 10 scan incomplete (too many profiles lost: "
       "rescan), 11 shutting down (refused: stevedored is stopping)"},
      {reg::kResultSeq, "result_seq", RegType::kU16, "", 1, ro,
       "number of the result in the block, 1..65535 then 1 again; 0 = no result yet"},
      {reg::kObjectCount, "object_count", RegType::kU16, "", 1, ro, "objects in the result"},
      {reg::kPageIndex, "page_index", RegType::kU16, "", 1, ro, "page shown in the slots, 0-based"},
      {reg::kObjectsInPage, "objects_in_page", RegType::kU16, "", 1, ro,
       "filled slots of this page"},
      {reg::kObjectsRemaining, "objects_remaining", RegType::kU16, "", 1, ro,
       "objects after this page"},
      {reg::kOrientation, "orientation", RegType::kU16, "", 1, ro,
       "pose orientation convention: 0 zyx_kuka_abc, 1 xyz_fixed, 2 quaternion"},
      {reg::kFrame, "frame", RegType::kU16, "", 1, ro,
       "frame of the poses: 0 sensor, 1 robot base (2 is reserved, never sent)"},
      {reg::kActiveParameterSet, "active_parameter_set", RegType::kU16, "", 1, ro,
       "parameter set of the result / selected by command 6"},
      {reg::kPageSize, "page_size", RegType::kU16, "", 1, ro, "objects per page (1..4)"},
      {reg::kResultAgeMs, "result_age", RegType::kU32, "ms", 1000, ro,
       "time since the result was published, saturates"},
      {reg::kProcessingTimeUs, "processing_time", RegType::kU32, "us", 1e6, ro,
       "capture + detection time of the result"},
      {reg::kResultId, "result_id", RegType::kU32, "", 1, ro,
       "the service's id of the result (gRPC), 0 = none"},
      {reg::kUnpickableCount, "unpickable_count", RegType::kU16, "", 1, ro,
       "boxes of the result found but not offered as picks"},
      {reg::kUnpickableReason, "unpickable_reason", RegType::kU16, "", 1, ro,
       "why most of them were not: 0 none, 1 confidence below picks.min_confidence, 2 outside "
       "the workspace, 3 the gripper does not fit the face, 4 blocked by a box resting on it, "
       "5 other"},
      {reg::kTestFloat, "test_float", RegType::kF32, "", 1, ro,
       "constant 123.456 (0x42F6E979): ABCD reads 0x42F6 then 0xE979; checks the word order"},
      {reg::kTestInt, "test_int", RegType::kI32, "", 1, ro,
       "constant 16909060 (0x01020304): ABCD reads 0x0102 then 0x0304; checks the word order"},
  };
  for (int k = 0; k < kObjectSlots; ++k) {
    const std::string p = "obj" + std::to_string(k) + "_";
    const std::string which = "object " + std::to_string(k) + " of the page";
    m.push_back({ObjectAddress(k, reg::kObjRank), p + "rank", RegType::kU16, "", 1, ro,
                 which + ": pick order in the result, 1 = first; 0 = empty slot"});
    m.push_back({ObjectAddress(k, reg::kObjLabel), p + "label", RegType::kU16, "", 1, ro,
                 which + ": class label (0 = carton)"});
    m.push_back({ObjectAddress(k, reg::kObjScore), p + "score", RegType::kU16, "1e-4", 1e4, ro,
                 which + ": confidence 0..10000"});
    m.push_back({ObjectAddress(k, reg::kObjFlags), p + "flags", RegType::kU16, "", 1, ro,
                 which + ": bit 0 pose clamped, bit 1 size unknown (a size component is 0, e.g. "
                         "the depth), bit 2 replayed (dry run: do not pick)"});
    m.push_back({ObjectAddress(k, reg::kObjPose), p + "pose", RegType::kPose7, kPoseUnit, 1e6, ro,
                 which + ": T_frame_object; " + kPoseDescription});
    m.push_back({ObjectAddress(k, reg::kObjSize), p + "size", RegType::kSize3, "um", 1e6, ro,
                 which + ": width, height, depth, 3 x i32, 0 = unknown (flags bit 1)"});
  }
  std::sort(m.begin(), m.end(),
            [](const RegisterEntry& a, const RegisterEntry& b) { return a.address < b.address; });
  return m;
}

}  // namespace

const std::vector<RegisterEntry>& RegisterMap() {
  static const std::vector<RegisterEntry> map = BuildMap();
  return map;
}

}  // namespace stevedore::plc
