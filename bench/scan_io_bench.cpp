// Scan file reading: ours (ReadPly / ReadPcd) against PCL's loaders on the same files, in the
// same run. The scan is a synthetic organised sweep of 1100 profiles x 1000 beams = 1.1 M cells
// (about 5% without echo) with intensity and per-profile metadata, written once to a temp dir as
//   ply_organised   binary little-endian PLY, valid cells only with row/col + profile element
//   ply_flat        binary little-endian PLY, all cells (NaN included), no row/col
//   pcd_binary      PCD binary, organised 1000 x 1100
//   pcd_compressed  PCD binary_compressed, organised
// PCL reads each into pcl::PointCloud<pcl::PointXYZI>, the closest PCL equivalent of a Scan with
// intensity. After the runs a summary prints, per file, the median time of ours and PCL's and
// the ratio PCL / ours (> 1: we are faster).
//
//   bench_scan_io --benchmark_repetitions=5

#include <benchmark/benchmark.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bench/median_reporter.hpp"
#include "vision/io/scan_io.hpp"

namespace {

using namespace stevedore;
namespace fs = std::filesystem;

constexpr int kRows = 1100;  // profiles
constexpr int kCols = 1000;  // beams

/// A swept line lidar looking down into a box: floor and walls, 5% no-echo cells.
Scan MakeSweep() {
  Scan scan = Scan::Organised(kRows, kCols);
  scan.intensity.assign(scan.size(), 0.0f);
  scan.profiles.resize(kRows);
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> noise(-0.002f, 0.002f);
  for (int r = 0; r < kRows; ++r) {
    const double tilt = -0.6 + 1.2 * r / (kRows - 1);
    auto& p = scan.profiles[r];
    p.device_time_us = 1'000'000 + 4000 * int64_t{r};
    p.host_time_us = 1'700'000'000'000'000 + 4000 * int64_t{r};
    p.encoder_ticks = 10 * r;
    p.sweep_angle_rad = tilt;
    for (int c = 0; c < kCols; ++c) {
      const size_t i = static_cast<size_t>(r) * kCols + c;
      if (rng() % 20 == 0) continue;  // no echo
      const double beam = -0.7 + 1.4 * c / (kCols - 1);
      const double range = 3.0 / (std::cos(beam) * std::cos(tilt));
      (*scan.points)[i] = pcl::PointXYZ(static_cast<float>(range * std::sin(beam)) + noise(rng),
                                        static_cast<float>(range * std::sin(tilt)) + noise(rng),
                                        static_cast<float>(3.0) + noise(rng));
      scan.status[i] = ReturnStatus::kValid;
      scan.intensity[i] = static_cast<float>(rng() % 4096);
    }
  }
  return scan;
}

size_t ReadFileBytesForWarmUp(const std::string& file) {
  std::FILE* f = std::fopen(file.c_str(), "rb");
  if (!f) return 0;
  std::vector<char> buf(1 << 20);
  size_t total = 0, got = 0;
  while ((got = std::fread(buf.data(), 1, buf.size(), f)) > 0) total += got;
  std::fclose(f);
  return total;
}

struct Files {
  fs::path dir;
  std::map<std::string, std::string> path;  ///< by file kind
  size_t cells = 0;
  size_t valid = 0;

  Files() {
    dir = fs::temp_directory_path() / ("stevedore_bench_scan_io_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const Scan scan = MakeSweep();
    cells = scan.size();
    valid = scan.CountValid();
    auto add = [&](const std::string& kind, const std::string& file, const Status& s) {
      if (!s.ok())
        std::fprintf(stderr, "writing %s failed: %s\n", file.c_str(), s.ToString().c_str());
      path[kind] = (dir / file).string();
    };
    add("ply_organised", "organised.ply", WritePly(scan, (dir / "organised.ply").string()));
    add("ply_flat", "flat.ply", WritePly(scan, (dir / "flat.ply").string(), {.organised = false}));
    add("pcd_binary", "binary.pcd",
        WritePcd(scan, (dir / "binary.pcd").string(), PcdFormat::kBinary));
    add("pcd_compressed", "compressed.pcd",
        WritePcd(scan, (dir / "compressed.pcd").string(), PcdFormat::kBinaryCompressed));
    // Let the kernel write the fresh files back before timing, and read each once: the first
    // benchmark must not pay for write-back and a cold page cache.
    ::sync();
    for (const auto& [kind, file] : path) {
      auto bytes = ReadFileBytesForWarmUp(file);
      benchmark::DoNotOptimize(bytes);
    }
  }
  ~Files() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

Files& TheFiles() {
  static Files files;
  return files;
}

void Ours(benchmark::State& state, const std::string& kind) {
  const std::string& path = TheFiles().path.at(kind);
  const bool ply = kind.rfind("ply", 0) == 0;
  size_t points = 0;
  for (auto _ : state) {
    auto scan = ply ? ReadPly(path) : ReadPcd(path);
    if (!scan.ok()) {
      state.SkipWithError(scan.status().ToString().c_str());
      return;
    }
    points = scan->size();
    benchmark::DoNotOptimize(scan->points->points.data());
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["points/s"] = benchmark::Counter(static_cast<double>(points),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}

void Pcl(benchmark::State& state, const std::string& kind) {
  const std::string& path = TheFiles().path.at(kind);
  const bool ply = kind.rfind("ply", 0) == 0;
  size_t points = 0;
  for (auto _ : state) {
    pcl::PointCloud<pcl::PointXYZI> cloud;
    const int result = ply ? pcl::io::loadPLYFile(path, cloud) : pcl::io::loadPCDFile(path, cloud);
    if (result < 0) {
      state.SkipWithError(("PCL cannot load " + path).c_str());
      return;
    }
    points = cloud.size();
    benchmark::DoNotOptimize(cloud.points.data());
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["points/s"] = benchmark::Counter(static_cast<double>(points),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}

const char* const kKinds[] = {"ply_organised", "ply_flat", "pcd_binary", "pcd_compressed"};

/// Console output plus the times, for the summary.
class SummaryReporter : public stevedore::bench::MedianReporter {
 public:
  void PrintSummary() const {
    std::printf("\nmedian real time per read, same run (ratio = PCL / ours, > 1: ours faster)\n");
    for (const char* kind : kKinds) {
      const double ours = Median("ours/" + std::string(kind));
      const double pcl = Median("pcl/" + std::string(kind));
      if (ours <= 0) continue;
      const double cells = static_cast<double>(TheFiles().cells);
      if (pcl > 0)
        std::printf("%-15s ours %8.1f ms (%6.1f M cells/s)   PCL %8.1f ms   ratio %5.1fx\n", kind,
                    ours, cells / ours / 1e3, pcl, pcl / ours);
      else
        std::printf("%-15s ours %8.1f ms (%6.1f M cells/s)   PCL failed or not run\n", kind, ours,
                    cells / ours / 1e3);
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);  // PCL warns about every profile field
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  std::printf("synthetic organised sweep %d x %d = %zu cells, %zu valid; files in %s\n", kRows,
              kCols, TheFiles().cells, TheFiles().valid, TheFiles().dir.c_str());
  for (const char* kind : kKinds) {
    benchmark::RegisterBenchmark(("ours/" + std::string(kind)).c_str(), Ours, std::string(kind))
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("pcl/" + std::string(kind)).c_str(), Pcl, std::string(kind))
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.PrintSummary();
  benchmark::Shutdown();
  return 0;
}
