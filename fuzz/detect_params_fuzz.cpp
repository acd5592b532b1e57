// libFuzzer target: the detection parameter overrides (ApplyDetectOverrides, the "name=value"
// strings of --set, Trigger overrides and recordings), structure-aware.
//
// Input: byte 0 chooses the form. Even: the rest is text, one "name=value" a line. Odd: the
// rest is a list of (row, value) byte pairs; row picks a row of DetectParamTable() and value
// one of that row's edge values: each bound, the nearest doubles on both sides of it, bound
// +-1, 0, -1, NaN, +-inf, +-1e308, the integer type limits and beyond, the enum choices, and
// malformed text. Values at and just past a range are where detection crashed before.
//
// Properties checked on every input:
//  * nothing crashes, leaks or trips ASan/UBSan;
//  * an accepted set of overrides always passes DetectParams::Validate();
//  * a refusal has a one-line message that names the override's field (or the text);
//  * what was accepted survives its listing: ListDetectParams' text applied to fresh params is
//    accepted and lists the same (recordings store parameters this way).
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "fuzz/fuzz_check.hpp"
#include "vision/detect/detect_params.hpp"

namespace {

using stevedore::DetectParams;
using stevedore::fuzz::Check;
using stevedore::fuzz::CheckRefusal;

std::vector<std::string> EdgeValues(const stevedore::ParamRow<DetectParams>& row) {
  std::vector<std::string> v = {"0",
                                "-1",
                                "1",
                                "nan",
                                "inf",
                                "-inf",
                                "1e308",
                                "-1e308",
                                "1e-320",
                                "",
                                " 1",
                                "1x",
                                "0x10",
                                "true",
                                "2147483647",
                                "2147483648",
                                "-2147483649",
                                "18446744073709551615",
                                "18446744073709551616",
                                "-0"};
  const double inf = std::numeric_limits<double>::infinity();
  for (double bound : {row.range.lo, row.range.hi}) {
    if (!std::isfinite(bound)) continue;
    for (double x : {bound, std::nextafter(bound, -inf), std::nextafter(bound, inf), bound - 1,
                     bound + 1, bound * 2, -bound})
      v.push_back(stevedore::FormatParamDouble(x));
  }
  for (const std::string& c : row.choices) v.push_back(c);
  return v;
}

std::vector<std::string> Lines(const uint8_t* data, size_t size) {
  std::vector<std::string> lines(1);
  for (size_t i = 0; i < size; ++i) {
    if (data[i] == '\n')
      lines.emplace_back();
    else
      lines.back() += static_cast<char>(data[i]);
  }
  if (lines.back().empty()) lines.pop_back();
  return lines;
}

std::vector<std::string> Structured(const uint8_t* data, size_t size) {
  const auto& table = stevedore::DetectParamTable();
  std::vector<std::string> out;
  for (size_t i = 0; i + 1 < size; i += 2) {
    const auto& row = table[data[i] % table.size()];
    const std::vector<std::string> values = EdgeValues(row);
    out.push_back(row.name + "=" + values[data[i + 1] % values.size()]);
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::vector<std::string> overrides =
      data[0] % 2 == 0 ? Lines(data + 1, size - 1) : Structured(data + 1, size - 1);
  DetectParams params;
  const stevedore::Status s = stevedore::ApplyDetectOverrides(params, overrides);
  if (!s.ok()) {
    CheckRefusal(s);
    return 0;
  }
  Check(params.Validate().ok());
  std::vector<std::string> listed;
  for (const auto& p : stevedore::ListDetectParams(params))
    listed.push_back(p.name + "=" + p.value);
  DetectParams again;
  Check(stevedore::ApplyDetectOverrides(again, listed).ok());
  const auto relisted = stevedore::ListDetectParams(again);
  Check(relisted.size() == listed.size());
  for (size_t i = 0; i < listed.size(); ++i)
    Check(relisted[i].name + "=" + relisted[i].value == listed[i]);
  return 0;
}
