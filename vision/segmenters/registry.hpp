#pragma once
// The plane segmenters by name: what each one is, its parameters (the rows of its parameter
// table, core/param_table.hpp: name, type, unit, range, source of the default, description)
// and a way to run it with parameter overrides given as text, so the CLI and the service can
// list and run every method alike.
//
// Every method also has its own typed API (Params + free function + PlaneSegmentation) in
// vision/segmenters/<method>.hpp; the registry is a thin layer over those. Only methods that
// are implemented are listed.

#include <string>
#include <utility>
#include <vector>

#include "core/param_table.hpp"
#include "core/status.hpp"
#include "vision/scan.hpp"
#include "vision/segmenters/segmentation.hpp"

namespace stevedore {

struct SegmenterInfo {
  std::string name;                  ///< registry key, e.g. "region_growing"
  int number = 0;                    ///< its number in docs/segmenters.md (1..9)
  std::string summary;               ///< one line
  std::string source;                ///< the paper / reference it follows
  bool needs_colour = false;         ///< FAILED_PRECONDITION on scans without rgb
  bool uses_organised = false;       ///< exploits the grid of an organised scan
  bool needs_organised = false;      ///< FAILED_PRECONDITION on unorganised scans
  std::string input_note;            ///< what happens on unorganised input, or other limits
  std::vector<ParamListing> params;  ///< its table's rows; value = default_value, from Params{}
};

/// "key=value" pairs; keys are the parameter names of one method.
using ParamOverrides = std::vector<std::pair<std::string, std::string>>;

/// Every registered segmenter, ordered by number.
const std::vector<SegmenterInfo>& ListSegmenters();

/// NOT_FOUND naming the known methods if `name` is not registered.
Expected<SegmenterInfo> FindSegmenter(const std::string& name);

/// Checks overrides without running: unknown key NOT_FOUND, malformed value INVALID_ARGUMENT,
/// out of range OUT_OF_RANGE, each message naming "method.key" and the value.
Status CheckSegmenterParams(const std::string& name, const ParamOverrides& overrides);

/// Runs a method starting from its Params{} with `overrides` applied. Parameter errors (as
/// above) come back in the result's status.
PlaneSegmentation RunSegmenter(const std::string& name,
                               const Scan& scan,
                               const ParamOverrides& overrides = {});

/// Splits "key=value"; INVALID_ARGUMENT if there is no '=' or the key is empty.
Expected<std::pair<std::string, std::string>> ParseOverride(const std::string& text);

}  // namespace stevedore
