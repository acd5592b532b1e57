// Every detection parameter at the edges of its accepted range runs the whole detection to a
// status: no accepted value may crash, abort or hang the pipeline (an accepted value that did
// once took the daemon down). The values tried per row: each finite bound (just inside an open
// one), and for an unbounded side a large and an extreme value; each enum choice, both bools.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "core/param_table.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/detect/detect.hpp"
#include "vision/detect/detect_params.hpp"

namespace stevedore {
namespace {

/// A band of the default wall: 120 profiles at the default spacing (a tenth of the sweep), so
/// that a few hundred detections fit in seconds.
const Scan& SmallScan() {
  static const Scan scan = [] {
    const auto preset = sim::FindPreset("standard");
    sim::SimParams params = sim::ParamsForPreset(*preset);
    const double step = (params.sweep.end - params.sweep.start) / params.sweep.profiles;
    params.sweep.profiles = 120;
    params.sweep.start = 0.0;
    params.sweep.end = 120 * step;
    auto r = sim::Simulate(sim::BuildScene(*preset, 3), params, 3);
    return r.ok() ? r->scan : Scan{};
  }();
  return scan;
}

/// The texts to try for a row (numbers in the shortest round-trip form).
std::vector<std::string> EdgeValues(const ParamRow<DetectParams>& row) {
  std::vector<std::string> out;
  switch (row.type) {
    case ParamType::kBool:
      return {"true", "false"};
    case ParamType::kEnum:
      return row.choices;
    case ParamType::kString:
      return {};
    default:
      break;
  }
  const bool integer = row.type != ParamType::kDouble;
  const double big = integer ? 2147483647.0 : 1e300;
  auto add = [&](double v) {
    if (!row.range.Contains(v)) return;
    out.push_back(integer ? std::to_string(static_cast<long long>(v)) : FormatParamDouble(v));
  };
  const ParamRange& r = row.range;
  if (std::isfinite(r.lo)) {
    add(r.lo_open ? (integer ? r.lo + 1 : std::nextafter(r.lo, r.hi)) : r.lo);
  } else {
    add(-1e9), add(-big);
  }
  if (std::isfinite(r.hi)) {
    add(r.hi_open ? (integer ? r.hi - 1 : std::nextafter(r.hi, r.lo)) : r.hi);
  } else {
    add(1e9), add(big);
  }
  return out;
}

TEST(DetectBounds, EveryAcceptedValueAtTheEdgeOfItsRangeRunsToAStatus) {
  const Scan& scan = SmallScan();
  ASSERT_GT(scan.CountValid(), 50000u);
  size_t runs = 0, refused = 0;
  for (const ParamRow<DetectParams>& row : DetectParamTable()) {
    if (row.name.rfind("calibration.", 0) == 0) continue;  // does not reach the detection
    for (const std::string& value : EdgeValues(row)) {
      DetectParams params;
      ASSERT_TRUE(SetDetectParam(params, row.name, value).ok()) << row.name << "=" << value;
      // Some edges break a rule between fields (an even window, min above max): refused,
      // with the field named, before any work.
      if (Status s = params.Validate(); !s.ok()) {
        EXPECT_NE(s.message().find(row.name.substr(0, row.name.find('.'))), std::string::npos)
            << row.name << "=" << value << ": " << s.ToString();
        ++refused;
        continue;
      }
      // A crash ends the binary without naming the value: DETECT_BOUNDS_TRACE=1 prints each.
      if (std::getenv("DETECT_BOUNDS_TRACE"))
        std::fprintf(stderr, "%s=%s\n", row.name.c_str(), value.c_str());
      const Detection det = DetectBoxes(scan, params);
      ++runs;
      // Any status is an answer; what matters is that there is one, and that it is whole.
      if (det.status.ok()) {
        for (uint32_t l : det.point_labels)
          ASSERT_LE(l, det.boxes.size()) << row.name << "=" << value;
      } else {
        EXPECT_FALSE(det.status.message().empty()) << row.name << "=" << value;
      }
    }
  }
  EXPECT_GT(runs, 200u) << refused << " refused";
}

}  // namespace
}  // namespace stevedore
