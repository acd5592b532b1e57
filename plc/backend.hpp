#pragma once
// What the PLC bridge needs from the rest of Stevedore: the result it shows the PLC and a
// backend that runs commands. The service implements PlcBackend by running detection; tests use
// a fake. Nothing here knows gRPC or Modbus.

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "core/status.hpp"
#include "plc/register_map.hpp"

namespace stevedore::plc {

/// One pick target as the PLC sees it.
struct PlcObject {
  int rank = 0;        ///< pick order, 1 = first; 0 = the bridge numbers objects by position
  int label = 0;       ///< class label, 0..65535 (0 = carton)
  double score = 0;    ///< confidence, 0..1 (clamped on the wire)
  uint16_t flags = 0;  ///< object_flag bits set by the backend (the bridge adds its own)
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< T_frame_object [m]
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  ///< width, height, depth [m], 0 = unknown
};

/// A finished command as the PLC sees it. Defaults to "not run" (code kNone).
struct PlcResult {
  ResultCode code = ResultCode::kNone;
  uint32_t id = 0;                 ///< the service's result id (gRPC), mirrored in result_id
  std::vector<PlcObject> objects;  ///< in pick order
  double processing_ms = 0;        ///< capture + detection time [ms]
  int parameter_set = 0;           ///< parameter set the result was made with
  int unpickable_count = 0;        ///< boxes found but not offered as picks
  UnpickableReason unpickable_reason = UnpickableReason::kNone;  ///< most of those boxes' reason
};

class PlcBackend {
 public:
  virtual ~PlcBackend() = default;
  /// Capture a scan and detect; blocking. Runs on the bridge's worker thread, never on the Modbus
  /// thread, one call at a time. Must not throw. For a robot-mounted sensor the flange pose the
  /// PLC sent with this command is ModbusServer::LatchedRobotPose() (latched before this call).
  virtual PlcResult CaptureAndDetect(int parameter_set) = 0;
  /// Detect again on the last capture; same rules.
  virtual PlcResult DetectLast(int parameter_set) = 0;
  /// Make `parameter_set` the active one; INVALID_ARGUMENT / OUT_OF_RANGE for an unknown set.
  virtual Status SelectParameterSet(int parameter_set) = 0;
  /// Cheap, polled by the worker thread about twice a second when idle.
  virtual bool SensorOk() = 0;
};

}  // namespace stevedore::plc
