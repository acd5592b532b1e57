// fuzz_seeds CAPTURE OUT_DIR: writes the seed corpus for cola_b_fuzz: every CoLa-B frame of the
// capture's device stream (as framed bytes), three frames back to back, and synthetic
// LMS4000-shaped telegrams that use the blocks the TiM capture lacks (encoder, 8-bit channel,
// position, name, comment, event) plus a few command replies.
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "sensors/lms4000/cola_b.hpp"
#include "sensors/lms4000/lmd_scandata.hpp"
#include "sensors/lms4000/pcapng.hpp"

namespace {

using namespace stevedore::sensors::lms4000;

bool Write(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

LmdScanData Lms4000(bool all_blocks) {
  LmdScanData s;
  s.scan_frequency = 60000;
  s.encoders = {{1000, 10}};
  LmdChannel16 dist{"DIST1", 0.1F, 0.0F, 550000, 833, std::vector<uint16_t>(841, 12345)};
  LmdChannel16 rssi{"RSSI1", 1.0F, 0.0F, 550000, 833, std::vector<uint16_t>(841, 0xFFFF)};
  s.channels16 = {dist, rssi};
  s.time = LmdTime{2024, 1, 2, 3, 4, 5, 6};
  if (all_blocks) {
    s.channels8 = {LmdChannel8{"RSSI2", 1.0F, 0.0F, 550000, 833, std::vector<uint8_t>(841, 7)}};
    s.position = LmdPosition{1, 2, 3, 4, 5, 6, 1, 1};
    s.device_name = "LMS4121";
    s.comment = "dock 3";
    s.event = LmdEvent{"FDIN", 5, 6, 7};
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: fuzz_seeds CAPTURE OUT_DIR\n");
    return 2;
  }
  const std::string dir = argv[2];
  auto capture = ReadCaptureFile(argv[1]);
  if (!capture.ok()) {
    std::fprintf(stderr, "fuzz_seeds: %s\n", capture.status().ToString().c_str());
    return 2;
  }
  auto streams = SelectDeviceStreams(ReassembleTcpStreams(capture->packets));
  if (!streams.ok()) {
    std::fprintf(stderr, "fuzz_seeds: %s\n", streams.status().ToString().c_str());
    return 2;
  }
  ColaBFramer framer;
  std::vector<uint8_t> three;
  int n = 0;
  for (const ColaBFrame& f : framer.Feed(streams->front().Concatenated())) {
    const auto framed = BuildColaBFrame(f.payload);
    if (n < 3) three.insert(three.end(), framed.begin(), framed.end());
    if (!Write(dir + "/real_frame_" + std::to_string(n++), framed)) return 1;
  }
  bool ok = Write(dir + "/real_three_frames", three);
  ok = ok && Write(dir + "/lms4000_basic", BuildColaBFrame(SerializeLmdScanData(Lms4000(false))));
  ok = ok &&
       Write(dir + "/lms4000_all_blocks", BuildColaBFrame(SerializeLmdScanData(Lms4000(true))));
  const uint8_t sfa[] = {'s', 'F', 'A', 0x00, 0x05};
  ok = ok && Write(dir + "/sfa", BuildColaBFrame(sfa));
  ok = ok && Write(dir + "/set_access_mode", BuildColaBFrame(SetAccessModePayload()));
  if (!ok) return 1;
  std::printf("fuzz_seeds: %d real frames + 5 synthetic seeds in %s\n", n, dir.c_str());
  return 0;
}
