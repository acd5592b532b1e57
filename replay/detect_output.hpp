#pragma once
// What `stevedore detect` and `stevedore replay` write for one detection: the
// `stevedore.detections/v1` JSON (a contract: docs/detect-json.md), the stage pictures and
// labels.ply, and the boxes as face rectangles for EvaluateBoxes.

#include <cstddef>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "vision/box_eval.hpp"
#include "vision/detect/detect.hpp"
#include "vision/scan.hpp"

namespace stevedore::replay {

/// The detections/v1 document of `detection` on `input` (a path, echoed), one JSON text
/// ending in a newline.
std::string DetectionToJson(const Detection& detection,
                            const std::string& input,
                            size_t num_points);

/// The stage pictures (STAGE.png) and labels.ply (points coloured by box) into `dir`, which is
/// created if missing; NOT_FOUND if it cannot be, the writer's status if a file cannot be
/// written. `frame_name` names the scan in the pictures (RenderDetectionImages).
Status WriteDebug(const Scan& scan,
                  const Detection& detection,
                  const std::string& dir,
                  const std::string& frame_name);

/// The detected boxes as face rectangles, in box order, for EvaluateBoxes.
std::vector<FaceRectangle> Faces(const Detection& detection);

}  // namespace stevedore::replay
