// Recordings of a full sweep: what the recorder's thread pays per cycle and what replay pays to
// load one, against the binary PLY of the same scan as the reference, in the same run; and our
// slicing-by-8 CRC-32C against the plain byte-table loop.
// The scan: the simulator's default scene, 1200 profiles x 841 beams (1,009,200 cells) with
// intensity, status and profiles, plus a detection result and every parameter.
//
//   bench_recording --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "bench/median_reporter.hpp"
#include "proto/convert.hpp"
#include "record/crc32c.hpp"
#include "record/recording.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/detect/detect.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/io/scan_io.hpp"

namespace {

using namespace stevedore;
namespace fs = std::filesystem;

struct Fixture {
  Scan scan;
  record::CycleRecord cycle;
  std::string bytes;
  fs::path dir;
  Fixture() {
    const sim::ScenePreset& preset = sim::DefaultPreset();
    auto sim = sim::Simulate(sim::BuildScene(preset, 1), sim::ParamsForPreset(preset), 1);
    scan = std::move(sim->scan);
    const Detection det = DetectBoxes(scan);
    wire::ScanToProto(scan, &cycle.scan);
    for (const auto& p : ListDetectParams(DetectParams{}))
      cycle.detect_params.push_back(p.name + "=" + p.value);
    cycle.has_result = true;
    wire::DetectionToProto(det, scan, {}, &cycle.result);
    bytes = *record::SerializeRecording(cycle);
    dir = fs::temp_directory_path() / ("stevedore_bench_recording_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    if (!record::WriteRecording((dir / "a.stvrec").string(), cycle).ok() ||
        !WritePly(scan, (dir / "a.ply").string()).ok())
      std::fprintf(stderr, "cannot write the fixture files to %s\n", dir.c_str());
  }
  ~Fixture() { fs::remove_all(dir); }
};
Fixture& F() {
  static Fixture f;
  return f;
}

uint32_t Crc32cBytewise(const void* data, size_t n) {
  static uint32_t table[256];
  if (!table[1])
    for (uint32_t b = 0; b < 256; ++b) {
      uint32_t c = b;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
      table[b] = c;
    }
  const auto* p = static_cast<const unsigned char*>(data);
  uint32_t c = ~0u;
  while (n--) c = (c >> 8) ^ table[(c ^ *p++) & 0xFF];
  return ~c;
}

void BM_Crc32c_Ours(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(record::Crc32c(F().bytes.data(), F().bytes.size()));
  st.SetBytesProcessed(static_cast<int64_t>(st.iterations() * F().bytes.size()));
}
void BM_Crc32c_Bytewise(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(Crc32cBytewise(F().bytes.data(), F().bytes.size()));
  st.SetBytesProcessed(static_cast<int64_t>(st.iterations() * F().bytes.size()));
}
// The recorder's work per cycle: convert the Scan, serialise, checksum, write, fsync, rename,
// fsync the directory. (WritePly renames a temp file too but does not fsync.)
void BM_Write_Recording(benchmark::State& st) {
  record::CycleRecord c = F().cycle;
  c.scan.Clear();
  c.native_scan = std::make_shared<Scan>(F().scan);
  for (auto _ : st)
    if (!record::WriteRecording((F().dir / "w.stvrec").string(), c).ok()) st.SkipWithError("write");
}
void BM_Write_Ply(benchmark::State& st) {
  for (auto _ : st)
    if (!WritePly(F().scan, (F().dir / "w.ply").string()).ok()) st.SkipWithError("write");
}
void BM_Read_Recording(benchmark::State& st) {
  for (auto _ : st) {
    auto r = record::ReadRecording((F().dir / "a.stvrec").string());
    auto s = record::ScanOf(*r);
    benchmark::DoNotOptimize(s->size());
  }
}
void BM_Read_Ply(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(ReadScan((F().dir / "a.ply").string())->size());
}
BENCHMARK(BM_Crc32c_Ours)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Crc32c_Bytewise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Write_Recording)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Write_Ply)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Read_Recording)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Read_Ply)->Unit(benchmark::kMillisecond)->UseRealTime();

class SummaryReporter : public stevedore::bench::MedianReporter {
 public:
  void PrintSummary() const {
    std::printf("\nmedian real time, same run (ratio = reference / ours, > 1: ours faster)\n");
    for (const auto& [what, ours, ref] :
         {std::tuple<const char*, const char*, const char*>{"CRC-32C of the file", "BM_Crc32c_Ours",
                                                            "BM_Crc32c_Bytewise"},
          {"write (recording vs PLY)", "BM_Write_Recording", "BM_Write_Ply"},
          {"read (recording vs PLY)", "BM_Read_Recording", "BM_Read_Ply"}}) {
      const double o = Median(ours), r = Median(ref);
      if (o > 0 && r > 0)
        std::printf("%-26s ours %7.1f ms   reference %7.1f ms   ratio %4.2fx\n", what, o, r, r / o);
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  F();
  std::printf("recording %zu bytes (%d x %d cells, %d boxes); binary PLY %ju bytes\n",
              F().bytes.size(), F().scan.rows(), F().scan.cols(), F().cycle.result.boxes_size(),
              static_cast<uintmax_t>(fs::file_size(F().dir / "a.ply")));
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.PrintSummary();
  benchmark::Shutdown();
  return 0;
}
