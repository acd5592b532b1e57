#pragma once
// A detection as the PLC sees it: the pick targets in pick order, their poses in the bridge's
// frame and their sizes. Shared by the service's backend and the dry-run push of a replay.

#include <string>

#include "plc/backend.hpp"
#include "vision/detect/detect.hpp"

namespace stevedore::plc {

/// The register code of a DetectedBox::not_pickable_reason (the words of vision/picks.cpp);
/// kOther for any other reason, kNone for "".
UnpickableReason UnpickableReasonOf(const std::string& not_pickable_reason);

/// kOk with the picks; kNonePickable when boxes were found but none is a pick (with
/// unpickable_count and the reason most of them share); kNoObjects when no box or no pile was
/// found;
/// kNotCalibrated when `frame` is kRobotBase and the detection has no base frame. Poses:
/// T_base_face (kRobotBase) or T_sensor_face (kSensor); sizes width, height, depth (0 when the
/// depth is unknown). Leaves id and processing_ms to the caller.
PlcResult PlcResultOf(const Detection& detection, Frame frame);

}  // namespace stevedore::plc
