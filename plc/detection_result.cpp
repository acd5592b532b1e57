#include "plc/detection_result.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace stevedore::plc {

UnpickableReason UnpickableReasonOf(const std::string& why) {
  auto starts = [&](const char* prefix) { return why.rfind(prefix, 0) == 0; };
  if (why.empty()) return UnpickableReason::kNone;
  if (starts("confidence")) return UnpickableReason::kConfidence;
  if (starts("outside the workspace")) return UnpickableReason::kWorkspace;
  if (starts("the suction area")) return UnpickableReason::kGripperFit;
  if (starts("blocked by")) return UnpickableReason::kBlocked;
  return UnpickableReason::kOther;
}

PlcResult PlcResultOf(const Detection& det, Frame frame) {
  PlcResult out;
  if (!det.status.ok()) {
    out.code = ResultCode::kNoObjects;  // no pile: nothing to pick
    return out;
  }
  if (frame == Frame::kRobotBase && !det.has_base) {
    out.code = ResultCode::kNotCalibrated;
    return out;
  }
  for (const PickTarget& p : det.picks) {
    PlcObject o;
    o.rank = p.rank;
    o.label = 0;  // carton
    o.score = p.score;
    o.pose = frame == Frame::kRobotBase ? p.T_base_face : p.T_sensor_face;
    for (const DetectedBox& b : det.boxes) {
      if (b.id != p.box_id) continue;
      o.size_m = Eigen::Vector3d(b.width, b.height, std::isfinite(b.depth_m) ? b.depth_m : 0.0);
    }
    out.objects.push_back(o);
  }
  // Boxes not offered, and the reason most of them share (vision/picks.cpp words them).
  std::array<int, 6> by_reason{};
  for (const DetectedBox& b : det.boxes) {
    if (b.not_pickable_reason.empty()) continue;
    ++out.unpickable_count;
    ++by_reason[static_cast<size_t>(UnpickableReasonOf(b.not_pickable_reason))];
  }
  if (out.unpickable_count > 0) {
    out.unpickable_reason = static_cast<UnpickableReason>(
        std::max_element(by_reason.begin(), by_reason.end()) - by_reason.begin());
  }
  if (!out.objects.empty())
    out.code = ResultCode::kOk;
  else
    out.code = out.unpickable_count > 0 ? ResultCode::kNonePickable : ResultCode::kNoObjects;
  return out;
}

}  // namespace stevedore::plc
