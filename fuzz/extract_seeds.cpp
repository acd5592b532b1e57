// fuzz_seeds CAPTURE OUT_DIR: writes the seed corpus for cola_b_fuzz: every CoLa-B frame of the
// capture's device stream (as framed bytes), three frames back to back, and synthetic
// LMS4000-shaped telegrams that use the blocks the TiM capture lacks (encoder, 8-bit channel,
// position, name, comment, event) plus a few command replies.
//
// fuzz_seeds --generated OUT_ROOT: writes OUT_ROOT/<target>/ for the other targets, each made
// deterministically by this project's own writers (so the seeds follow the formats as they
// change): scan_io (a small organised scan in every PLY and PCD encoding, organised and not),
// recording (cycles with and without result, raw telegrams and config), modbus (every function
// code the server handles, exceptions, several frames in one stream), detect_params (every
// row at its default, in both input forms) and cell_yaml (the defaults as ToYaml writes them).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "record/recording.hpp"
#include "sensors/lms4000/cola_b.hpp"
#include "sensors/lms4000/lmd_scandata.hpp"
#include "sensors/lms4000/pcapng.hpp"
#include "service/config.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/io/scan_io.hpp"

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

bool WriteText(const std::string& path, const std::string& text) {
  return Write(path, std::vector<uint8_t>(text.begin(), text.end()));
}

std::vector<uint8_t> ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// 4 profiles x 6 beams, one cell without echo, intensity, two profiles' metadata.
stevedore::Scan SmallScan() {
  stevedore::Scan scan = stevedore::Scan::Organised(4, 6);
  scan.intensity.assign(scan.size(), 0.0F);
  scan.status.assign(scan.size(), stevedore::ReturnStatus::kValid);
  scan.profiles.resize(4);
  for (int r = 0; r < 4; ++r) {
    scan.profiles[static_cast<size_t>(r)].device_time_us = 1000 * r;
    for (int c = 0; c < 6; ++c) {
      const size_t i = static_cast<size_t>(r * 6 + c);
      (*scan.points)[i] = pcl::PointXYZ(0.1F * static_cast<float>(c), 0.05F * static_cast<float>(r),
                                        1.5F + 0.01F * static_cast<float>(c));
      scan.intensity[i] = static_cast<float>(100 + i);
    }
  }
  scan.Invalidate(7, stevedore::ReturnStatus::kNoEcho);
  return scan;
}

bool ScanIoSeeds(const std::string& dir) {
  namespace fs = std::filesystem;
  using namespace stevedore;
  const Scan scan = SmallScan();
  const std::string tmp = dir + "/.tmp";
  bool ok = true;
  auto keep = [&](const std::string& name) {
    ok = ok && Write(dir + "/" + name, ReadAll(tmp));
    fs::remove(tmp);
  };
  const std::pair<PlyFormat, const char*> ply[] = {{PlyFormat::kAscii, "ascii"},
                                                   {PlyFormat::kBinaryLittleEndian, "binary_le"},
                                                   {PlyFormat::kBinaryBigEndian, "binary_be"}};
  for (const auto& [format, name] : ply) {
    for (bool organised : {true, false}) {
      PlyWriteOptions options;
      options.format = format;
      options.organised = organised;
      ok = ok && WritePly(scan, tmp, options).ok();
      keep(std::string("ply_") + name + (organised ? "_organised" : "_flat"));
    }
  }
  const std::pair<PcdFormat, const char*> pcd[] = {{PcdFormat::kAscii, "ascii"},
                                                   {PcdFormat::kBinary, "binary"},
                                                   {PcdFormat::kBinaryCompressed, "compressed"}};
  for (const auto& [format, name] : pcd) {
    ok = ok && WritePcd(scan, tmp, format).ok();
    keep(std::string("pcd_") + name);
  }
  return ok;
}

bool RecordingSeeds(const std::string& dir) {
  using namespace stevedore;
  auto scan = std::make_shared<const Scan>(SmallScan());
  v1::DetectResult result;
  result.set_result_id(7);
  record::CycleRecord bare = record::MakeCycle(scan, DetectParams{}, result, "cell: {}\n");
  bare.header.set_created_unix_us(1766500000000000);
  bare.header.set_software_version("stevedore fuzz seed");
  bare.header.set_host("seed");
  record::CycleRecord full = bare;
  full.has_raw = true;
  full.raw.set_device("lms4000");
  auto* telegram = full.raw.add_telegrams();
  telegram->set_host_time_us(1000);
  telegram->set_data(std::string("\x02\x02\x02\x02\x00\x00\x00\x03sFA\x00\x05", 14));
  full.ground_truth_json = R"({"boxes": []})";
  full.parameter_set = "default";
  bool ok = true;
  for (const auto& [name, cycle] :
       {std::pair<const char*, const record::CycleRecord*>{"bare", &bare}, {"full", &full}}) {
    auto bytes = record::SerializeRecording(*cycle);
    ok = ok && bytes.ok() && WriteText(dir + "/" + name + ".stvrec", *bytes);
  }
  return ok;
}

bool ModbusSeeds(const std::string& dir) {
  // MBAP: transaction id, protocol 0, length, unit 1; then the PDU.
  auto adu = [](uint16_t tid, std::vector<uint8_t> pdu) {
    std::vector<uint8_t> a = {static_cast<uint8_t>(tid >> 8),
                              static_cast<uint8_t>(tid),
                              0,
                              0,
                              static_cast<uint8_t>((pdu.size() + 1) >> 8),
                              static_cast<uint8_t>(pdu.size() + 1),
                              1};
    a.insert(a.end(), pdu.begin(), pdu.end());
    return a;
  };
  const std::vector<std::pair<const char*, std::vector<uint8_t>>> seeds = {
      {"fc03_status", adu(1, {3, 0, 100, 0, 20})},
      {"fc03_all", adu(2, {3, 0, 0, 0, 120})},
      {"fc06_command", adu(3, {6, 0, 0, 0, 1})},
      {"fc16_plc_block", adu(4, {16, 0, 0, 0, 4, 8, 0, 1, 0, 2, 0, 0, 0, 1})},
      {"fc22_mask", adu(5, {22, 0, 1, 0xFF, 0x00, 0x00, 0x0F})},
      {"fc23_write_read", adu(6, {23, 0, 100, 0, 4, 0, 0, 0, 1, 2, 0, 1})},
      {"fc01_coils", adu(7, {1, 0, 0, 0, 8})},
      {"fc17_unknown", adu(8, {0x11})},
      {"fc16_read_only", adu(9, {16, 0, 100, 0, 1, 2, 0, 1})},
      {"bad_count", adu(10, {3, 0, 0, 0x01, 0x00})},
  };
  bool ok = true;
  std::vector<uint8_t> stream;
  for (const auto& [name, bytes] : seeds) {
    ok = ok && Write(dir + "/" + name, bytes);
    stream.insert(stream.end(), bytes.begin(), bytes.end());
  }
  return ok && Write(dir + "/all_in_one_stream", stream);
}

bool DetectParamsSeeds(const std::string& dir) {
  const auto listed = stevedore::ListDetectParams(stevedore::DetectParams{});
  std::string all = "\x00";  // text form
  all[0] = 0;
  for (const auto& p : listed) all += p.name + "=" + p.value + "\n";
  std::vector<uint8_t> structured = {1};  // (row, value) pairs: every row at its first bound
  for (size_t i = 0; i < listed.size() && i < 256; ++i) {
    structured.push_back(static_cast<uint8_t>(i));
    structured.push_back(20);
  }
  return WriteText(dir + "/defaults_text", all) && Write(dir + "/rows_at_bounds", structured) &&
         WriteText(dir + "/one_override", std::string(1, '\0') + "projection.footprint_px=5\n");
}

bool CellYamlSeeds(const std::string& dir) {
  const stevedore::service::CellConfig defaults;
  return WriteText(dir + "/defaults.yaml", stevedore::service::ToYaml(defaults, false)) &&
         WriteText(dir + "/defaults_commented.yaml", stevedore::service::ToYaml(defaults, true));
}

int Generated(const std::string& root) {
  struct Target {
    const char* name;
    bool (*make)(const std::string&);
  };
  const Target targets[] = {{"scan_io", ScanIoSeeds},
                            {"recording", RecordingSeeds},
                            {"modbus", ModbusSeeds},
                            {"detect_params", DetectParamsSeeds},
                            {"cell_yaml", CellYamlSeeds}};
  for (const Target& t : targets) {
    const std::string dir = root + "/" + t.name;
    std::filesystem::create_directories(dir);
    if (!t.make(dir)) {
      std::fprintf(stderr, "fuzz_seeds: cannot write the %s seeds in %s\n", t.name, dir.c_str());
      return 1;
    }
  }
  std::printf("fuzz_seeds: generated seeds in %s\n", root.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--generated") return Generated(argv[2]);
  if (argc != 3) {
    std::fprintf(stderr, "usage: fuzz_seeds CAPTURE OUT_DIR | fuzz_seeds --generated OUT_ROOT\n");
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
