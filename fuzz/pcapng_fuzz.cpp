// libFuzzer target: pcapng/pcap reading, TCP reassembly and the whole offline decoder
// (including the text and JSON formatting).
#include <cstdint>
#include <cstdlib>
#include <span>

#include "sensors/lms4000/decode.hpp"
#include "sensors/lms4000/pcapng.hpp"

namespace {
void Check(bool condition) {
  if (!condition) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace stevedore::sensors::lms4000;
  auto capture = ParseCapture(std::span<const uint8_t>(data, size));
  if (!capture.ok()) return 0;
  for (const auto& p : capture->packets) Check(p.data.size() <= size);
  auto streams = ReassembleTcpStreams(capture->packets);
  for (const TcpStream& s : streams) {
    uint64_t bytes = 0, end = 0;
    for (size_t i = 0; i < s.chunks.size(); ++i) {
      Check(!s.chunks[i].bytes.empty());
      if (i > 0) Check(s.chunks[i].stream_offset > end);  // a gap separates chunks
      end = s.chunks[i].stream_offset + s.chunks[i].bytes.size();
      bytes += s.chunks[i].bytes.size();
    }
    Check(bytes == s.bytes);
  }
  auto device = SelectDeviceStreams(streams);
  if (!device.ok()) return 0;
  const DecodeResult result = DecodeStreams(*device);
  Check(result.telegrams.size() == result.summary.telegrams);
  Check(!FormatDecodeText(result).empty());
  Check(!FormatDecodeJson(result).empty());
  return 0;
}
