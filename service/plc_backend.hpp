#pragma once
// The PLC bridge's backend in stevedored: PLC commands run as detection jobs on the engine,
// exactly like gRPC Trigger, so a PLC cycle's result is also a gRPC result (same result_id,
// visible to GetResult and WatchResults) and gets recorded.
//
// Parameter sets by number (register parameter_set): 0 = the running defaults, k >= 1 = the
// k-th entry of `parameter_sets` in name order. Objects are the pick targets in pick order;
// their poses are in the bridge's frame (PlcPoseFrame): robot_base (T_base_face; without a
// calibration, refused at start, and a result without a base frame says "not calibrated") or
// sensor (T_sensor_face). Sizes are width, height, depth
// (0 when the depth is unknown).

#include "plc/backend.hpp"
#include "service/engine.hpp"

namespace stevedore::service {

/// The PLC view of a published result.
plc::PlcResult ToPlcResult(const Result& result, plc::Frame frame);

class EnginePlcBackend final : public plc::PlcBackend {
 public:
  EnginePlcBackend(Engine* engine, plc::Frame frame) : engine_(engine), frame_(frame) {}
  plc::PlcResult CaptureAndDetect(int parameter_set) override;
  plc::PlcResult DetectLast(int parameter_set) override;
  Status SelectParameterSet(int parameter_set) override;
  bool SensorOk() override { return engine_->SourceHealthy(); }

 private:
  plc::PlcResult Run(int parameter_set, bool last_capture);
  /// The name of set number k ("" for 0); OUT_OF_RANGE naming the known sets otherwise.
  Expected<std::string> SetName(int k) const;

  Engine* engine_;
  plc::Frame frame_;
};

}  // namespace stevedore::service
