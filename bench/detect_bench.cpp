// Box detection on a full simulated LMS4000 sweep (1310 profiles x 841 beams = 1.1 M cells, the
// issue's "~1.1 M-point scan"): the whole pipeline with per-stage times, with and without the
// pose refinement; the whole `stevedore detect FILE.ply --json` command (a process reading the
// file, detecting, writing JSON); and our organised normals against PCL's NormalEstimationOMP
// on the same points (the reference measured in the same run).
//
//   build/bench/bench_detect --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <utility>
#include <vector>

#include "apps/common/scan_heap.hpp"
#include "sim/output.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/detect/detect.hpp"
#include "vision/detect/groove_split.hpp"
#include "vision/detect/pile_frame.hpp"
#include "vision/detect/projection.hpp"
#include "vision/io/scan_io.hpp"
#include "vision/normals/normals.hpp"

namespace {

const stevedore::Scan& DefaultScan() {
  static const stevedore::Scan scan = [] {
    const auto& preset = stevedore::sim::DefaultPreset();
    stevedore::sim::SimParams sp = stevedore::sim::ParamsForPreset(preset);
    sp.sweep.profiles = 1310;  // 1,101,710 cells
    auto r = stevedore::sim::Simulate(stevedore::sim::BuildScene(preset, 1), sp, 1);
    return r.ok() ? r->scan : stevedore::Scan{};
  }();
  return scan;
}

/// real_uniform seed 1 (uniform_medium with every realism effect but film), 1310 profiles.
const stevedore::Scan& RealisticScan() {
  static const stevedore::Scan scan = [] {
    auto preset = stevedore::sim::FindPreset("real_uniform");
    if (!preset) return stevedore::Scan{};
    stevedore::sim::SimParams sp = stevedore::sim::ParamsForPreset(*preset);
    sp.sweep.profiles = 1310;
    auto r = stevedore::sim::Simulate(stevedore::sim::BuildScene(*preset, 1), sp, 1);
    return r.ok() ? r->scan : stevedore::Scan{};
  }();
  return scan;
}

/// The default scan's valid points without the grid (a PLY without row/col, an upload).
const stevedore::Scan& UnorganisedScan() {
  static const stevedore::Scan scan = [] {
    const stevedore::Scan& grid = DefaultScan();
    return stevedore::sim::Unorganise(grid, stevedore::sim::ValidIndices(grid));
  }();
  return scan;
}

/// The same points in a seeded random order (an upload that does not keep the sweep's order).
const stevedore::Scan& ShuffledScan() {
  static const stevedore::Scan scan = [] {
    const stevedore::Scan& grid = DefaultScan();
    return stevedore::sim::Unorganise(grid, stevedore::sim::ShuffledValidIndices(grid, 1));
  }();
  return scan;
}

/// The pipeline before the stages for real cartons (front returns, range walk, face merge): the
/// reference the default pipeline's time is compared with in the same run.
stevedore::DetectParams WithoutRealCartonStages() {
  stevedore::DetectParams p;
  p.front_returns.enabled = false;
  p.range_walk.enabled = false;
  p.face_merge.enabled = false;
  return p;
}

void RunDetect(benchmark::State& state,
               const stevedore::DetectParams& params,
               const stevedore::Scan& scan = DefaultScan()) {
  // Per stage the median over the iterations: the first one also pays the first touch of
  // every buffer (projection ~110 against ~60 ms warm), which a mean would spread over all.
  std::map<std::string, std::vector<double>> stage_ms;
  size_t boxes = 0;
  for (auto _ : state) {
    const stevedore::Detection det = stevedore::DetectBoxes(scan, params);
    boxes = det.boxes.size();
    for (const auto& [stage, ms] : det.timing_ms) stage_ms[stage].push_back(ms);
  }
  for (auto& [stage, ms] : stage_ms) {
    std::nth_element(ms.begin(), ms.begin() + static_cast<std::ptrdiff_t>(ms.size() / 2), ms.end());
    state.counters[stage + "_ms"] = ms[ms.size() / 2];
  }
  state.counters["points"] = static_cast<double>(scan.CountValid());
  state.counters["boxes"] = static_cast<double>(boxes);
}

void BM_DetectBoxes(benchmark::State& state) { RunDetect(state, {}); }
BENCHMARK(BM_DetectBoxes)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// The reference for the two above: without the range-walk and face-merge stages.
void BM_DetectBoxesWithoutRealCartonStages(benchmark::State& state) {
  RunDetect(state, WithoutRealCartonStages());
}
BENCHMARK(BM_DetectBoxesWithoutRealCartonStages)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3)
    ->UseRealTime();

// A realistic wall (labels, print, dents, flaps: the range walk is taken out, faces merged),
// and its reference without those stages.
void BM_DetectBoxesRealistic(benchmark::State& state) { RunDetect(state, {}, RealisticScan()); }
BENCHMARK(BM_DetectBoxesRealistic)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
void BM_DetectBoxesRealisticWithoutRealCartonStages(benchmark::State& state) {
  RunDetect(state, WithoutRealCartonStages(), RealisticScan());
}
BENCHMARK(BM_DetectBoxesRealisticWithoutRealCartonStages)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3)
    ->UseRealTime();

// The default scan's points without the grid, in sweep order and shuffled: put back on the
// grid (regrid_ms), then the organised path; beside the organised scan above.
void BM_DetectBoxesUnorganised(benchmark::State& state) { RunDetect(state, {}, UnorganisedScan()); }
BENCHMARK(BM_DetectBoxesUnorganised)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
void BM_DetectBoxesShuffled(benchmark::State& state) { RunDetect(state, {}, ShuffledScan()); }
BENCHMARK(BM_DetectBoxesShuffled)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
// The unorganised path itself (radius normals through a voxel grid): a cloud that is no single
// sweep, or regrid.enabled = false.
void BM_DetectBoxesUnorganisedWithoutRegrid(benchmark::State& state) {
  stevedore::DetectParams params;
  params.regrid.enabled = false;
  RunDetect(state, params, UnorganisedScan());
}
BENCHMARK(BM_DetectBoxesUnorganisedWithoutRegrid)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3)
    ->UseRealTime();

// The same without the pose refinement (the first geometry only): the cost of the
// refinement is the difference, measured in the same run.
void BM_DetectBoxesUnrefined(benchmark::State& state) {
  stevedore::DetectParams params;
  params.refine.enabled = false;
  RunDetect(state, params);
}
BENCHMARK(BM_DetectBoxesUnrefined)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// The command an integrator runs: a fresh process reads the binary PLY, detects and writes the
// JSON (page faults of a new process included: ~6 us each on this VM).
void BM_DetectCommand(benchmark::State& state) {
  static const std::string path = [] {
    const std::string p = "/tmp/stevedore_bench_detect_" + std::to_string(getpid()) + ".ply";
    if (!stevedore::WritePly(DefaultScan(), p).ok()) return std::string();
    return p;
  }();
  if (path.empty()) {
    state.SkipWithError("could not write the scan");
    return;
  }
  const std::string json = path + ".json";
  // A fresh process's time is bimodal on the cell VM (its new heap pages are sometimes backed
  // by the host at once, sometimes not): the median and the range, beside the mean.
  std::vector<double> ms;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    pid_t pid = 0;
    const char* argv[] = {STEVEDORE_CLI, "detect", path.c_str(), "--json", json.c_str(), nullptr};
    if (posix_spawn(&pid, STEVEDORE_CLI, nullptr, nullptr, const_cast<char* const*>(argv),
                    environ) != 0) {
      state.SkipWithError("posix_spawn failed");
      break;
    }
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      state.SkipWithError("stevedore detect failed");
      break;
    }
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  if (!ms.empty()) {
    std::sort(ms.begin(), ms.end());
    state.counters["median_ms"] = ms[ms.size() / 2];
    state.counters["min_ms"] = ms.front();
    state.counters["max_ms"] = ms.back();
  }
  state.counters["points"] = static_cast<double>(DefaultScan().CountValid());
  std::remove(json.c_str());
}
BENCHMARK(BM_DetectCommand)->Unit(benchmark::kMillisecond)->Iterations(7)->UseRealTime();

void BM_NormalsOrganised(benchmark::State& state) {
  const stevedore::Scan& scan = DefaultScan();
  for (auto _ : state) {
    auto n = stevedore::EstimateNormalsOrganised(scan);
    benchmark::DoNotOptimize(n);
  }
  state.counters["points"] = static_cast<double>(scan.CountValid());
}
BENCHMARK(BM_NormalsOrganised)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// The projection stage alone (normals and pile frame computed once), more iterations than the
// whole pipeline: its changes are measured here.
void BM_Projection(benchmark::State& state) {
  const stevedore::Scan& scan = DefaultScan();
  static const auto normals = stevedore::EstimateNormalsOrganised(scan);
  static const auto frame = normals.status.ok()
                                ? stevedore::FindPileFrame(scan, normals)
                                : stevedore::Failed<stevedore::PileFrame>(normals.status);
  if (!frame.status.ok()) {
    state.SkipWithError("no pile frame");
    return;
  }
  for (auto _ : state) {
    auto img = stevedore::ProjectZNormals(scan, normals, frame);
    benchmark::DoNotOptimize(img);
  }
}
BENCHMARK(BM_Projection)->Unit(benchmark::kMillisecond)->Iterations(10)->UseRealTime();

// The reference: PCL's NormalEstimationOMP, same points (valid ones), same 2 cm radius,
// both cores.
void BM_NormalsPclOmp(benchmark::State& state) {
  const stevedore::Scan& scan = DefaultScan();
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) cloud->push_back((*scan.points)[i]);
  for (auto _ : state) {
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(2);
    ne.setInputCloud(cloud);
    ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    ne.setRadiusSearch(stevedore::NormalParams{}.radius_m);
    ne.setViewPoint(0, 0, 0);
    pcl::PointCloud<pcl::Normal> normals;
    ne.compute(normals);
    benchmark::DoNotOptimize(normals);
  }
  state.counters["points"] = static_cast<double>(cloud->size());
}
BENCHMARK(BM_NormalsPclOmp)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

// The segmentation stages alone on the image of the bench scan (normals, pile frame and
// projection computed once): the watershed, the post-processing with the groove split (the
// postprocess stage of DetectBoxes) and the growth of the regions into the edge band (part of
// the geometry stage), each the median over the iterations.
void BM_Segmentation(benchmark::State& state) {
  const stevedore::Scan& scan = DefaultScan();
  static const auto normals = stevedore::EstimateNormalsOrganised(scan);
  static const auto frame = normals.status.ok()
                                ? stevedore::FindPileFrame(scan, normals)
                                : stevedore::Failed<stevedore::PileFrame>(normals.status);
  static const auto image = frame.status.ok()
                                ? stevedore::ProjectZNormals(scan, normals, frame)
                                : stevedore::Failed<stevedore::ZNormalImage>(frame.status);
  if (!image.status.ok()) {
    state.SkipWithError("no image");
    return;
  }
  const stevedore::DetectParams params;
  std::map<std::string, std::vector<double>> part_ms;
  size_t segments = 0;
  double checksum = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    const stevedore::WatershedResult ws = stevedore::SegmentWatershed(image, params.watershed);
    auto t1 = std::chrono::steady_clock::now();
    stevedore::PostProcessResult post = stevedore::PostProcess(ws, image, params.post);
    auto t2 = std::chrono::steady_clock::now();
    const stevedore::GrooveSplitResult groove =
        stevedore::SplitAlongGrooves(scan, image, params.groove, params.post, post);
    auto t3 = std::chrono::steady_clock::now();
    const cv::Mat1i grown = stevedore::GrowBoxRegions(image, post.labels, params.geometry);
    auto t4 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(grown.data);
    segments = post.segments.size();
    // A checksum of every output, to compare two builds (it must not change with speed-ups).
    uint64_t h = 1469598103934665603ull;
    auto mix = [&h](const void* data, size_t bytes) {  // FNV-1a over 32-bit words
      const char* p = static_cast<const char*>(data);
      for (size_t i = 0; i + 4 <= bytes; i += 4) {
        uint32_t w;
        std::memcpy(&w, p + i, 4);  // not a uint32_t* cast: the doubles below would alias
        h = (h ^ w) * 1099511628211ull;
      }
    };
    for (const cv::Mat1i* m : {&ws.markers, &ws.labels, &std::as_const(post.labels), &grown})
      mix(m->data, m->total() * sizeof(int));
    for (const auto* segs : {&ws.segments, &std::as_const(post.segments)})
      for (const stevedore::ImageSegment& g : *segs) {
        const double v[] = {double(g.label),       double(g.area_px),    double(g.bbox.x),
                            double(g.bbox.y),      double(g.bbox.width), double(g.bbox.height),
                            g.rotated.center.x,    g.rotated.center.y,   g.rotated.size.width,
                            g.rotated.size.height, g.rotated.angle,      g.fill};
        mix(v, sizeof(v));
      }
    const int counts[] = {post.merged, post.dropped, post.split, groove.cuts};
    mix(counts, sizeof(counts));
    checksum = static_cast<double>(h >> 12);  // 52 bits: exact in a double
    auto ms = [](auto a, auto b) {
      return std::chrono::duration<double, std::milli>(b - a).count();
    };
    part_ms["watershed"].push_back(ms(t0, t1));
    part_ms["postprocess"].push_back(ms(t1, t2));
    part_ms["grooves"].push_back(ms(t2, t3));
    part_ms["grow"].push_back(ms(t3, t4));
  }
  for (auto& [part, ms] : part_ms) {
    std::nth_element(ms.begin(), ms.begin() + static_cast<std::ptrdiff_t>(ms.size() / 2), ms.end());
    state.counters[part + "_ms"] = ms[ms.size() / 2];
  }
  state.counters["pixels"] = static_cast<double>(image.znormal.total());
  state.counters["segments"] = static_cast<double>(segments);
  state.counters["checksum"] = checksum;
}
BENCHMARK(BM_Segmentation)->Unit(benchmark::kMillisecond)->Iterations(10)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  // As the stevedore binaries do: scan buffers in one huge-page heap.
  stevedore::ConfigureScanHeap();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::remove(("/tmp/stevedore_bench_detect_" + std::to_string(getpid()) + ".ply").c_str());
  return 0;
}
