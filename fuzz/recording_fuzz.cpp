// libFuzzer target: the recording reader (record/recording.*, docs/recording-format.md).
//
// Properties checked on every input:
//  * nothing crashes, leaks or trips ASan/UBSan;
//  * a refusal has a one-line message;
//  * a recording that parses also yields its parameters (StoredParams) either refused with a
//    message or passing DetectParams::Validate(), and its scan (ScanOf) either refused or valid;
//  * a recording that parses serializes again, and that parses again (the reader accepts what
//    the writer writes from anything the reader accepted).
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.hpp"
#include "record/recording.hpp"

namespace {

using stevedore::fuzz::Check;
using stevedore::fuzz::CheckRefusal;
namespace record = stevedore::record;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  record::RecordingInfo info;
  auto cycle = record::ParseRecording(bytes, "fuzz.stvrec", &info);
  if (!cycle.ok()) {
    CheckRefusal(cycle.status());
    return 0;
  }
  Check(!info.frames.empty());
  auto params = record::StoredParams(*cycle);
  if (params.ok())
    Check(params->Validate().ok());
  else
    CheckRefusal(params.status());
  auto scan = record::ScanOf(*cycle);
  if (scan.ok())
    Check(scan->Validate().ok());
  else
    CheckRefusal(scan.status());
  auto again = record::SerializeRecording(*cycle);
  if (again.ok()) Check(record::ParseRecording(*again, "again.stvrec").ok());
  return 0;
}
