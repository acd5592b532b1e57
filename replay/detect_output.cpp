#include "replay/detect_output.hpp"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "vision/io/png.hpp"
#include "vision/io/scan_io.hpp"
#include "vision/pictures.hpp"
#include "vision/pose/orientation.hpp"

namespace stevedore::replay {

namespace {
nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
double Round(double v, double q) { return std::round(v / q) * q; }

nlohmann::json Deg(const Eigen::Vector3d& rad) { return Vec(rad * 180.0 / M_PI); }

/// A pose as the robot wants it: position [m], quaternion, and Euler angles [deg] in both
/// conventions of vision/pose/orientation.hpp.
nlohmann::json Pose(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector4d q = QuaternionWxyzFromRotation(R);
  return {{"position", Vec(T.translation())},
          {"quaternion_wxyz", {q(0), q(1), q(2), q(3)}},
          {"zyx_kuka_abc_deg", Deg(ZyxFromRotation(R))},
          {"xyz_fixed_rpy_deg", Deg(XyzFixedFromRotation(R))}};
}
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
    nlohmann::json box = {{"id", b.id},
                          {"center", Vec(b.center)},
                          {"normal", Vec(b.normal)},
                          {"x_axis", Vec(b.x_axis)},
                          {"size", {b.width, b.height}},
                          {"rpy_deg", Vec(rpy)},
                          {"num_points", b.num_points},
                          {"confidence", Round(b.confidence, 1e-4)},
                          {"plane_rmse_m", b.plane_rmse_m},
                          {"alpha_deg", b.alpha_deg}};
    const Eigen::Vector4d& q = b.quaternion_wxyz;
    box["y_axis"] = Vec(b.y_axis);
    box["quaternion_wxyz"] = {q(0), q(1), q(2), q(3)};
    box["pose"] = Pose(b.T_sensor_face());
    if (std::isfinite(b.depth_m)) box["depth"] = b.depth_m;
    box["depth_source"] = b.depth_source;
    box["refined"] = b.refined;
    box["inlier_count"] = b.inlier_count;
    box["coverage"] = Round(b.coverage, 1e-4);
    if (!b.catalogue_entry.empty()) box["catalogue_entry"] = b.catalogue_entry;
    box["pick_rank"] = b.pick_rank;
    if (!b.not_pickable_reason.empty()) box["not_pickable_reason"] = b.not_pickable_reason;
    boxes.push_back(box);
  }
  j["boxes"] = boxes;
  nlohmann::json rejected = nlohmann::json::array();
  for (const RejectedCandidate& r : det.rejected)
    rejected.push_back(
        {{"center", Vec(r.center)}, {"num_points", r.num_points}, {"reason", r.reason}});
  j["rejected"] = rejected;
  j["pick_order"] = det.pick_order;
  nlohmann::json picks = nlohmann::json::array();
  for (const PickTarget& t : det.picks) {
    nlohmann::json pick = {{"box_id", t.box_id},
                           {"rank", t.rank},
                           {"score", Round(t.score, 1e-4)},
                           {"free_now", t.free_now},
                           {"sensor", Pose(t.T_sensor_face)}};
    if (t.has_base) pick["base"] = Pose(t.T_base_face);
    picks.push_back(pick);
  }
  j["picks"] = picks;
  if (det.has_base) j["T_base_sensor"] = Pose(det.T_base_sensor);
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

std::vector<FaceRectangle> Faces(const Detection& det) {
  std::vector<FaceRectangle> out;
  for (const DetectedBox& b : det.boxes)
    out.push_back({b.center, b.normal, b.x_axis, b.y_axis, b.width, b.height});
  return out;
}

Status WriteDebug(const Scan& scan,
                  const Detection& det,
                  const std::string& dir,
                  const std::string& frame_name) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return NotFound(dir + ": cannot create directory: " + ec.message());
  for (const auto& [stem, image] : RenderDetectionImages(scan, det, frame_name)) {
    const std::string path = dir + "/" + stem + ".png";
    if (Status s = WritePng(image, path); !s.ok()) return s;
  }
  PlyWriteOptions options;
  options.organised = false;
  return WritePly(ColourByLabels(scan, det.point_labels), dir + "/labels.ply", options);
}

}  // namespace stevedore::replay
