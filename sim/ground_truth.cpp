#include "sim/ground_truth.hpp"

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

namespace stevedore::sim {

namespace {

using nlohmann::json;

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json Pose(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  return {{"position", Vec(T.translation())},
          {"quaternion_wxyz", json::array({q.w(), q.x(), q.y(), q.z()})}};
}

json Rect(const FaceRect& r) {
  return {{"center", Vec(r.center)},
          {"normal", Vec(r.normal)},
          {"x_axis", Vec(r.x_axis)},
          {"y_axis", Vec(r.y_axis)},
          {"size", json::array({r.width, r.height})}};
}

Eigen::Vector3d ToVec(const json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

Eigen::Isometry3d ToPose(const json& j) {
  const json& q = j.at("quaternion_wxyz");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(q.at(0).get<double>(), q.at(1).get<double>(),
                                  q.at(2).get<double>(), q.at(3).get<double>())
                   .normalized()
                   .toRotationMatrix();
  T.translation() = ToVec(j.at("position"));
  return T;
}

FaceRect ToRect(const json& j) {
  FaceRect r;
  r.center = ToVec(j.at("center"));
  r.normal = ToVec(j.at("normal"));
  r.x_axis = ToVec(j.at("x_axis"));
  r.y_axis = ToVec(j.at("y_axis"));
  r.width = j.at("size").at(0).get<double>();
  r.height = j.at("size").at(1).get<double>();
  return r;
}

}  // namespace

std::string GroundTruthToJson(const GroundTruth& truth,
                              const std::string& labels_instance_file,
                              const std::string& labels_plane_file) {
  json j;
  j["schema"] = "stevedore.ground_truth/v1";
  j["scene"] = truth.scene;
  j["seed"] = truth.seed;
  j["frame"] = "sensor";
  j["T_container_sensor"] = Pose(truth.T_container_sensor);
  j["labels"] = {{"instance", labels_instance_file},
                 {"plane", labels_plane_file},
                 {"format", "uint32 little-endian, one per point in scan.ply order"}};
  json boxes = json::array();
  for (const BoxTruth& b : truth.boxes) {
    boxes.push_back({{"id", b.id},
                     {"kind", b.kind},
                     {"layer", b.layer},
                     {"column", b.column},
                     {"row", b.row},
                     {"pose", Pose(b.T_sensor_box)},
                     {"size", json::array({b.width, b.height})},
                     {"depth", b.depth},
                     {"edge_radius", b.edge_radius},
                     {"front_bulge", b.front_bulge},
                     {"face", Rect(b.face)},
                     {"visible_fraction", b.visible_fraction},
                     {"visible", Rect(b.visible)},
                     {"num_points", b.num_points}});
  }
  j["boxes"] = boxes;
  json planes = json::array();
  for (const PlaneTruth& p : truth.planes) {
    json e = {{"id", p.id},
              {"kind", p.kind},
              {"normal", Vec(p.normal)},
              {"d", p.d},
              {"num_points", p.num_points}};
    if (p.kind == "box_face") {
      e["box_id"] = p.box_id;
      e["face"] = p.face;
    }
    planes.push_back(e);
  }
  j["planes"] = planes;
  return j.dump(1) + "\n";
}

Expected<GroundTruth> GroundTruthFromJson(const std::string& text, const std::string& name) {
  try {
    const json j = json::parse(text);
    if (j.value("schema", "") != "stevedore.ground_truth/v1")
      return InvalidArgument(name + ": not a stevedore.ground_truth/v1 file");
    GroundTruth t;
    t.scene = j.at("scene").get<std::string>();
    t.seed = j.at("seed").get<uint64_t>();
    t.T_container_sensor = ToPose(j.at("T_container_sensor"));
    for (const json& b : j.at("boxes")) {
      BoxTruth bt;
      bt.id = b.at("id").get<int>();
      bt.kind = b.at("kind").get<std::string>();
      bt.layer = b.at("layer").get<int>();
      bt.column = b.at("column").get<int>();
      bt.row = b.at("row").get<int>();
      bt.T_sensor_box = ToPose(b.at("pose"));
      bt.width = b.at("size").at(0).get<double>();
      bt.height = b.at("size").at(1).get<double>();
      bt.depth = b.at("depth").get<double>();
      bt.edge_radius = b.at("edge_radius").get<double>();
      bt.front_bulge = b.at("front_bulge").get<double>();
      bt.face = ToRect(b.at("face"));
      bt.visible_fraction = b.at("visible_fraction").get<double>();
      bt.visible = ToRect(b.at("visible"));
      bt.num_points = b.at("num_points").get<int>();
      t.boxes.push_back(bt);
    }
    for (const json& p : j.at("planes")) {
      PlaneTruth pt;
      pt.id = p.at("id").get<int>();
      pt.kind = p.at("kind").get<std::string>();
      pt.normal = ToVec(p.at("normal"));
      pt.d = p.at("d").get<double>();
      pt.num_points = p.at("num_points").get<int>();
      if (pt.kind == "box_face") {
        pt.box_id = p.at("box_id").get<int>();
        pt.face = p.at("face").get<std::string>();
      }
      t.planes.push_back(pt);
    }
    return t;
  } catch (const std::exception& e) {
    return InvalidArgument(name + ": " + e.what());
  }
}

Status WriteLabels(const std::vector<uint32_t>& labels, const std::string& path) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return NotFound(path + ": cannot open for writing");
  std::vector<uint8_t> bytes(labels.size() * 4);
  for (size_t i = 0; i < labels.size(); ++i)
    for (int k = 0; k < 4; ++k) bytes[4 * i + k] = static_cast<uint8_t>(labels[i] >> (8 * k));
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  if (std::fclose(f) != 0 || !ok) return DataLoss(path + ": write failed");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return DataLoss(path + ": rename failed");
  return {};
}

Expected<std::vector<uint32_t>> ReadLabels(const std::string& path, size_t expected_count) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path + ": cannot open");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (bytes.size() % 4 != 0)
    return DataLoss(path + ": " + std::to_string(bytes.size()) + " bytes is not a multiple of 4");
  if (expected_count != 0 && bytes.size() / 4 != expected_count)
    return InvalidArgument(path + ": " + std::to_string(bytes.size() / 4) + " labels for " +
                           std::to_string(expected_count) + " points");
  std::vector<uint32_t> labels(bytes.size() / 4);
  for (size_t i = 0; i < labels.size(); ++i)
    labels[i] = bytes[4 * i] | (bytes[4 * i + 1] << 8) | (bytes[4 * i + 2] << 16) |
                (static_cast<uint32_t>(bytes[4 * i + 3]) << 24);
  return labels;
}

}  // namespace stevedore::sim

namespace stevedore::sim {

std::vector<ReferenceBox> ReferencesFromTruth(const GroundTruth& truth,
                                              const ReferenceRules& rules) {
  std::vector<ReferenceBox> out;
  for (const BoxTruth& b : truth.boxes) {
    if (b.kind != "box" || b.visible_fraction <= 0) continue;
    ReferenceBox r;
    r.id = b.id;
    r.face.center = b.visible.center;
    r.face.normal = b.visible.normal;
    r.face.x_axis = b.visible.x_axis;
    r.face.y_axis = b.visible.y_axis;
    r.face.width = b.visible.width;
    r.face.height = b.visible.height;
    r.depth = b.depth;
    r.required = b.visible_fraction >= rules.min_visible_fraction &&
                 std::min(b.visible.width, b.visible.height) >= rules.min_visible_side_m;
    out.push_back(r);
  }
  return out;
}

}  // namespace stevedore::sim
