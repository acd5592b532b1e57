// libFuzzer target: the CoLa-B framer and the LMDscandata parser / serializer.
//
// Properties checked on every input (a violation aborts, which libFuzzer reports):
//  * nothing crashes, leaks or trips ASan/UBSan;
//  * every byte fed to the framer is accounted for: frames + garbage + buffered + discarded;
//  * every frame handed out has a valid checksum and respects the payload cap;
//  * a payload that parses serializes back to exactly the same bytes (the parser is strict);
//  * ParseReply agrees with ParseLmdScanData on what is scan data.
#include <cstdint>
#include <cstdlib>
#include <span>

#include "sensors/lms4000/cola_b.hpp"
#include "sensors/lms4000/lmd_scandata.hpp"

namespace {

using namespace stevedore::sensors::lms4000;

void Check(bool condition) {
  if (!condition) std::abort();
}

void CheckPayload(std::span<const uint8_t> payload) {
  auto scan = ParseLmdScanData(payload);
  if (scan.ok()) {
    Check(ValidateLmdScanData(*scan).ok());
    const auto bytes = SerializeLmdScanData(*scan);
    Check(bytes.size() == payload.size() &&
          std::equal(bytes.begin(), bytes.end(), payload.begin()));
  } else {
    Check(!scan.status().message().empty());
  }
  auto reply = ParseReply(payload);
  if (reply.ok() && reply->kind == ReplyKind::kScanData) Check(scan.ok() && reply->scan);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> input(data, size);
  CheckPayload(input);

  // The input as a TCP byte stream, fed in chunks whose length is derived from the data.
  ColaBFramerParams params;
  params.max_payload_bytes = 8192;  // small enough for the fuzzer to reach the cap
  ColaBFramer framer(params);
  uint64_t frame_bytes = 0;
  size_t pos = 0;
  const size_t step = size > 0 ? 1 + data[size - 1] % 97 : 1;
  for (size_t round = 0; pos < size; ++round) {
    const size_t n = std::min(size - pos, step + round % 7 * 131);
    for (const ColaBFrame& frame : framer.Feed(input.subspan(pos, n))) {
      Check(frame.payload.size() <= params.max_payload_bytes);
      Check(frame.stream_offset + frame.payload.size() + kColaBOverheadBytes <= pos + n);
      Check(input[frame.stream_offset + kColaBOverheadBytes - 1 + frame.payload.size()] ==
            ColaBChecksum(frame.payload));
      frame_bytes += frame.payload.size() + kColaBOverheadBytes;
      CheckPayload(frame.payload);
    }
    pos += n;
    if (round == 3) framer.Discontinuity(pos);  // exercise the partial-frame drop
  }
  const ColaBFramerStats& st = framer.stats();
  Check(st.bytes_fed == size);
  Check(frame_bytes + st.garbage_bytes + st.discarded_partial_bytes + framer.buffered_bytes() ==
        st.bytes_fed);
  return 0;
}
