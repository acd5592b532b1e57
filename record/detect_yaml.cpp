#include "record/detect_yaml.hpp"

#include "vision/detect_params.hpp"

namespace stevedore::record {

Status ApplyDetectYaml(const YAML::Node& detect,
                       DetectParams& params,
                       const std::string& path_prefix) {
  if (!detect || detect.IsNull()) return {};
  if (!detect.IsMap())
    return InvalidArgument(path_prefix + " must be a mapping of stage: {field: value}");
  for (const auto& stage : detect) {
    const std::string stage_name = stage.first.as<std::string>("");
    const std::string stage_path = path_prefix + "." + stage_name;
    if (!stage.second.IsMap())
      return InvalidArgument(stage_path + " must be a mapping of field: value");
    for (const auto& field : stage.second) {
      const std::string name = stage_name + "." + field.first.as<std::string>("");
      if (!field.second.IsScalar())
        return InvalidArgument(path_prefix + "." + name + " must be a scalar value");
      if (Status s = SetDetectParam(params, name, field.second.Scalar()); !s.ok())
        return {s.code(), path_prefix + "." + name + ": " + s.message()};
    }
  }
  return {};
}

Status ApplyCellYamlFile(const std::string& path, DetectParams& params) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    return NotFound(path + ": cannot open");
  } catch (const YAML::Exception& e) {
    return InvalidArgument(path + ": " + e.what());
  }
  if (root && !root.IsNull() && !root.IsMap())
    return InvalidArgument(path + ": the top level must be a mapping");
  if (Status s = ApplyDetectYaml(root ? root["detect"] : YAML::Node(), params); !s.ok())
    return {s.code(), path + ": " + s.message()};
  if (Status s = params.Validate(); !s.ok()) return {s.code(), path + ": " + s.message()};
  return {};
}

}  // namespace stevedore::record
