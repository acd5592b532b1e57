#include "plc/detection_result.hpp"

#include <cmath>

namespace stevedore::plc {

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
  out.code = out.objects.empty() ? ResultCode::kNoObjects : ResultCode::kOk;
  return out;
}

}  // namespace stevedore::plc
