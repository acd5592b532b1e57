#pragma once
// The parameter tables of the detection stages and of DetectParams (core/param_table.hpp):
// every field by its "stage.field" name ("projection.footprint_px"), so that the CLI, the cell
// YAML, recordings and gRPC overrides set, check and list them through one set of rows.

#include <string>
#include <vector>

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/detect/detect.hpp"

namespace stevedore {

const ParamTable<RegridParams>& RegridParamTable();
const ParamTable<FrontReturnParams>& FrontReturnParamTable();
const ParamTable<RangeWalkParams>& RangeWalkParamTable();
const ParamTable<PileFrameParams>& PileFrameParamTable();
const ParamTable<ProjectionParams>& ProjectionParamTable();
const ParamTable<WatershedParams>& WatershedParamTable();
const ParamTable<PostProcessParams>& PostProcessParamTable();
const ParamTable<GrooveSplitParams>& GrooveSplitParamTable();
const ParamTable<FaceMergeParams>& FaceMergeParamTable();
const ParamTable<BoxGeometryParams>& BoxGeometryParamTable();
const ParamTable<PickParams>& PickParamTable();
const ParamTable<CalibrationParams>& CalibrationParamTable();
/// Every stage's rows under "stage." (catalogue, a list, is not a row: --catalogue or YAML).
const ParamTable<DetectParams>& DetectParamTable();

struct DetectParamInfo {
  std::string name;     ///< "stage.field"
  std::string type;     ///< "double", "int", "uint64", "bool" or "enum"
  std::string value;    ///< current value as text
  std::string choices;  ///< enums: "a|b"
};

/// Every field of `params` with its current value.
std::vector<DetectParamInfo> ListDetectParams(const DetectParams& params);

/// The current name of `name`: the previous release's post.groove_split is groove.enabled
/// and post.groove_X is groove.X, so that its recordings and files still apply.
std::string CanonicalDetectParamName(const std::string& name);

/// Sets one field from text (old names accepted, see above); unknown names and malformed
/// values name the field. Does not validate ranges: call params.Validate() after the last
/// change.
Status SetDetectParam(DetectParams& params, const std::string& name, const std::string& value);

/// "name=value" pairs, in order; then Validate().
Status ApplyDetectOverrides(DetectParams& params, const std::vector<std::string>& assignments);

}  // namespace stevedore
