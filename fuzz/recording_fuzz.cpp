// libFuzzer target: the recording reader (record/recording.*, docs/recording-format.md).
//
// Properties checked on every input:
//  * nothing crashes, leaks or trips ASan/UBSan;
//  * a refusal has a one-line message;
//  * a recording that parses also yields its parameters (StoredParams) either refused with a
//    message or passing DetectParams::Validate(), and its scan (ScanOf) either refused or valid;
//  * a recording that parses serializes again, and that parses again (the reader accepts what
//    the writer writes from anything the reader accepted).
//
// Every input is parsed twice: as it is (the checksum and framing checks), and with every
// CRC-32C and the end frame's count, file CRC and offset recomputed over its bytes, so that
// mutations inside the protobuf payloads reach the message parsers and ScanOf/StoredParams
// instead of dying at the first checksum.
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.hpp"
#include "record/crc32c.hpp"
#include "record/recording.hpp"

namespace {

using stevedore::fuzz::Check;
using stevedore::fuzz::CheckRefusal;
namespace record = stevedore::record;

void Put32(std::string& b, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<char>(v >> (8 * i));
}
uint32_t Get32(const std::string& b, size_t at) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = v << 8 | static_cast<uint8_t>(b[at + i]);
  return v;
}

/// `b` with the checksums of docs/recording-format.md made right where the layout allows.
std::string WithChecksums(std::string b) {
  if (b.size() < 16) return b;
  Put32(b, 12, record::Crc32c(b.data(), 12));
  size_t pos = 16;
  uint32_t frames = 0;
  while (pos + 8 <= b.size()) {
    const uint16_t type =
        static_cast<uint16_t>(static_cast<uint8_t>(b[pos]) | static_cast<uint8_t>(b[pos + 1]) << 8);
    const uint64_t n = Get32(b, pos + 4);
    if (pos + 8 + n + 4 > b.size()) break;
    if (type == 0xFFFF && n == 16) {
      Put32(b, pos + 8, frames);
      Put32(b, pos + 12, record::Crc32c(b.data(), pos));
      for (int i = 0; i < 8; ++i) b[pos + 16 + i] = static_cast<char>(uint64_t{pos} >> (8 * i));
    }
    Put32(b, pos + 8 + n, record::Crc32c(b.data() + pos, 8 + n));
    ++frames;
    pos += 8 + n + 4;
  }
  return b;
}

void CheckRecording(const std::string& bytes) {
  record::RecordingInfo info;
  auto cycle = record::ParseRecording(bytes, "fuzz.stvrec", &info);
  if (!cycle.ok()) return CheckRefusal(cycle.status());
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
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  CheckRecording(bytes);
  CheckRecording(WithChecksums(bytes));
  return 0;
}
