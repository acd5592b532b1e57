// libFuzzer target: the cell YAML reader (service/config_yaml.cpp, ApplyYaml) and the checks
// after it (CellConfig::Validate, CheckConfig).
//
// Properties checked on every input:
//  * nothing crashes, leaks or trips ASan/UBSan, and no exception escapes (yaml-cpp throws;
//    ApplyYaml must turn every throw into a status);
//  * a refusal has a one-line message;
//  * Validate() and CheckConfig() agree: Validate() is OK exactly when CheckConfig() is empty;
//  * a valid configuration survives ToYaml: the text parses back onto the defaults, validates
//    and writes the same text again.
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.hpp"
#include "service/config.hpp"

namespace {

using stevedore::fuzz::Check;
using stevedore::fuzz::CheckRefusal;
using stevedore::service::CellConfig;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string yaml(reinterpret_cast<const char*>(data), size);
  CellConfig config;
  const stevedore::Status s = stevedore::service::ApplyYaml(yaml, "fuzz.yaml", config);
  if (!s.ok()) {
    CheckRefusal(s);
    return 0;
  }
  const bool valid = config.Validate().ok();
  Check(valid == stevedore::service::CheckConfig(config).empty());
  if (!valid) return 0;
  const std::string text = stevedore::service::ToYaml(config, /*with_comments=*/false);
  CellConfig again;
  Check(stevedore::service::ApplyYaml(text, "again.yaml", again).ok());
  Check(again.Validate().ok());
  Check(stevedore::service::ToYaml(again, false) == text);
  return 0;
}
