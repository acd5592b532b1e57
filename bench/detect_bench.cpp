// Box detection on a full simulated LMS4000 sweep (~1 M points): the whole pipeline with
// per-stage times, with and without the pose refinement, and our organised normals against PCL's
// NormalEstimationOMP on the same points (the reference measured in the same run).
//
//   build/bench/bench_detect --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>

#include <map>

#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/detect.hpp"
#include "vision/normals.hpp"

namespace {

const stevedore::Scan& DefaultScan() {
  static const stevedore::Scan scan = [] {
    const auto& preset = stevedore::sim::DefaultPreset();
    auto r = stevedore::sim::Simulate(stevedore::sim::BuildScene(preset, 1),
                                      stevedore::sim::ParamsForPreset(preset), 1);
    return r.ok() ? r->scan : stevedore::Scan{};
  }();
  return scan;
}

void RunDetect(benchmark::State& state, const stevedore::DetectParams& params) {
  const stevedore::Scan& scan = DefaultScan();
  std::map<std::string, double> stage_sum;
  int runs = 0;
  size_t boxes = 0;
  for (auto _ : state) {
    const stevedore::Detection det = stevedore::DetectBoxes(scan, params);
    boxes = det.boxes.size();
    for (const auto& [stage, ms] : det.timing_ms) stage_sum[stage] += ms;
    ++runs;
  }
  for (const auto& [stage, ms] : stage_sum) state.counters[stage + "_ms"] = ms / runs;
  state.counters["points"] = static_cast<double>(scan.CountValid());
  state.counters["boxes"] = static_cast<double>(boxes);
}

void BM_DetectBoxes(benchmark::State& state) { RunDetect(state, {}); }
BENCHMARK(BM_DetectBoxes)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// The same without the pose refinement of issue 4 (the first geometry only): the cost of the
// refinement is the difference, measured in the same run.
void BM_DetectBoxesUnrefined(benchmark::State& state) {
  stevedore::DetectParams params;
  params.refine.enabled = false;
  RunDetect(state, params);
}
BENCHMARK(BM_DetectBoxesUnrefined)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

void BM_NormalsOrganised(benchmark::State& state) {
  const stevedore::Scan& scan = DefaultScan();
  for (auto _ : state) {
    auto n = stevedore::EstimateNormalsOrganised(scan);
    benchmark::DoNotOptimize(n);
  }
  state.counters["points"] = static_cast<double>(scan.CountValid());
}
BENCHMARK(BM_NormalsOrganised)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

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

}  // namespace

int main(int argc, char** argv) {
  // As the stevedore binaries do (apps/stevedore/main.cpp): keep freed memory in the heap.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
