#pragma once
// Pieces the detection subcommands (detect, eval, demo) share; the per-detection outputs
// (JSON, pictures, faces) are replay/detect_output.hpp.

#include <string>
#include <vector>

#include "apps/stevedore/cli.hpp"
#include "core/status.hpp"
#include "replay/detect_output.hpp"
#include "vision/box_eval.hpp"
#include "vision/detect/detect.hpp"
#include "vision/scan.hpp"

namespace stevedore::cli {

/// "default" or "thesis".
Expected<DetectParams> ParamsByName(const std::string& name);
/// The detection parameters of a command line: --params (default|thesis), then every --set
/// STAGE.FIELD=VALUE, then --catalogue FILE.json; validated.
Expected<DetectParams> DetectParamsFromArgs(const Args& args);
/// The frame it shows (`frame_name`), one line per box with its pick rank ("-" and the reason
/// when not offered), the pick order, then the counts and the stage timings.
void PrintTable(const Detection& det, const std::string& frame_name);
/// One line: the range-walk curve taken out of the scan (bias in mm at each knot's amplitude
/// relative to the median echo), or why none was.
void PrintRangeWalk(const RangeWalkResult& walk);
/// `stevedore detect --record`: the cycle as a recording (cmd_detect.cpp).
Status WriteDetectRecording(const std::string& out,
                            const std::string& input,
                            const Scan& scan,
                            const DetectParams& params,
                            const Detection& det);
/// A box catalogue from JSON: [{"name": "A", "width_m": 0.4, "height_m": 0.3, "depth_m": 0.3,
/// "tolerance_m": 0.02}, ...] or {"catalogue": [...]}; tolerance_m optional (default 0.02).
Expected<std::vector<BoxCatalogueEntry>> ReadCatalogueFile(const std::string& path);

}  // namespace stevedore::cli
