#include "apps/stevedore/detect_json.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

namespace stevedore::cli {

namespace {
nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
double Round(double v, double q) { return std::round(v / q) * q; }
}  // namespace

std::string DetectionToJson(const Detection& det, const std::string& input, size_t num_points) {
  nlohmann::json j;
  j["schema"] = "stevedore.detections/v1";
  j["input"] = input;
  j["frame"] = "sensor";
  j["num_points"] = num_points;
  j["status"] = det.status.ok() ? "ok" : det.status.ToString();
  nlohmann::json boxes = nlohmann::json::array();
  for (const DetectedBox& b : det.boxes) {
    const Eigen::Vector3d rpy = b.rpy_rad * 180.0 / M_PI;
    boxes.push_back({{"id", b.id},
                     {"center", Vec(b.center)},
                     {"normal", Vec(b.normal)},
                     {"x_axis", Vec(b.x_axis)},
                     {"size", {b.width, b.height}},
                     {"rpy_deg", Vec(rpy)},
                     {"num_points", b.num_points},
                     {"confidence", Round(b.confidence, 1e-4)},
                     {"plane_rmse_m", b.plane_rmse_m},
                     {"alpha_deg", b.alpha_deg}});
  }
  j["boxes"] = boxes;
  nlohmann::json rejected = nlohmann::json::array();
  for (const RejectedCandidate& r : det.rejected)
    rejected.push_back(
        {{"center", Vec(r.center)}, {"num_points", r.num_points}, {"reason", r.reason}});
  j["rejected"] = rejected;
  nlohmann::json timing;
  for (const auto& [stage, ms] : det.timing_ms) timing[stage] = Round(ms, 0.01);
  j["timing_ms"] = timing;
  const Eigen::Isometry3d& T = det.frame.T_sensor_pile;
  j["pile_frame"] = {{"origin", Vec(T.translation())},
                     {"x_axis", Vec(T.linear().col(0))},
                     {"y_axis", Vec(T.linear().col(1))},
                     {"normal", Vec(T.linear().col(2))}};
  return j.dump(1) + "\n";
}

}  // namespace stevedore::cli
