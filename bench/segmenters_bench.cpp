// End-to-end benchmark of the plane segmenters: every registered method on a
// simulated container scan (ground-truth plane labels), the real LMS400 table scene (no labels)
// and the real mOSD scan (its object labels as truth), and methods 1-5 side by side with PCL's
// own implementation on the same points: median time over repetitions, the time ratio, and the
// metrics of both. Prints Markdown (the tables of docs/segmenters.md).
//
//   bench_segmenters [--reps N] [--profiles N] [--seed N] [--methods a,b,...] [--data
//   sim,table,mosd]
//
// Run from the project root (the real files are in tests/data/real).
#include <pcl/common/io.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/region_growing.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/parallel.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "tests/support/pcl_don_reference.hpp"
#include "vision/io/scan_io.hpp"
#include "vision/segmenters/conditional_euclidean.hpp"
#include "vision/segmenters/difference_of_normals.hpp"
#include "vision/segmenters/metrics.hpp"
#include "vision/segmenters/ransac.hpp"
#include "vision/segmenters/region_growing.hpp"
#include "vision/segmenters/registry.hpp"
#include "vision/segmenters/supervoxel.hpp"

namespace {

using namespace stevedore;
using Clock = std::chrono::steady_clock;

struct Dataset {
  std::string name, description;
  Scan scan;
  std::vector<uint32_t> truth;  ///< empty: no ground truth
  SegmentationMetricsParams metrics;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty()      ? 0
         : v.size() % 2 ? v[v.size() / 2]
                        : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

std::string RealFile(const std::string& name) { return "tests/data/real/" + name; }

/// The valid points as a dense PCL cloud, and the map back to scan indices.
struct Dense {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<uint32_t> to_scan;
};
Dense MakeDense(const Scan& scan) {
  Dense d;
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i))
      d.to_scan.push_back(static_cast<uint32_t>(i)), d.cloud->push_back((*scan.points)[i]);
  d.cloud->is_dense = true;
  return d;
}
std::vector<uint32_t> ToScanLabels(const Dense& d,
                                   size_t n,
                                   const std::vector<pcl::PointIndices>& clusters) {
  std::vector<uint32_t> labels(n, 0);
  for (size_t k = 0; k < clusters.size(); ++k)
    for (auto i : clusters[k].indices)
      labels[d.to_scan[static_cast<size_t>(i)]] = static_cast<uint32_t>(k + 1);
  return labels;
}

pcl::PointCloud<pcl::Normal>::Ptr PclNormals(const Dense& d, double radius, int threads) {
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(static_cast<unsigned>(threads));
  ne.setInputCloud(d.cloud);
  ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  ne.setRadiusSearch(radius);
  ne.setViewPoint(0, 0, 0);
  auto normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  ne.compute(*normals);
  return normals;
}

// PCL references for methods 1-5, configured from our Params{} so both run the same settings.

std::vector<uint32_t> PclRansac(const Dense& d, size_t n, const RansacParams& p) {
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(p.refit);
  seg.setModelType(pcl::SACMODEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(p.distance_threshold);
  seg.setMaxIterations(p.max_iterations);
  seg.setProbability(p.probability);
  std::vector<pcl::PointIndices> planes;
  // The tutorial loop: segment, record, extract the rest, repeat.
  auto cloud = d.cloud;
  std::vector<int> index(cloud->size());
  for (size_t i = 0; i < index.size(); ++i) index[i] = static_cast<int>(i);
  const size_t stop = std::max<size_t>(
      3, static_cast<size_t>(std::ceil(p.min_remaining_fraction * d.cloud->size())));
  pcl::ExtractIndices<pcl::PointXYZ> extract;
  while (cloud->size() >= stop && static_cast<int>(planes.size()) < p.max_planes &&
         cloud->size() >= static_cast<size_t>(p.min_inliers)) {
    auto inliers = std::make_shared<pcl::PointIndices>();
    pcl::ModelCoefficients coeff;
    seg.setInputCloud(cloud);
    seg.segment(*inliers, coeff);
    if (inliers->indices.size() < static_cast<size_t>(p.min_inliers)) break;
    pcl::PointIndices plane;
    for (int i : inliers->indices) plane.indices.push_back(index[static_cast<size_t>(i)]);
    planes.push_back(plane);
    std::vector<uint8_t> in(cloud->size(), 0);
    for (int i : inliers->indices) in[static_cast<size_t>(i)] = 1;
    std::vector<int> rest;
    for (size_t i = 0; i < cloud->size(); ++i)
      if (!in[i]) rest.push_back(index[i]);
    index.swap(rest);
    auto next = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    extract.setInputCloud(cloud);
    extract.setIndices(inliers);
    extract.setNegative(true);
    extract.filter(*next);
    cloud = next;
  }
  return ToScanLabels(d, n, planes);
}

std::vector<uint32_t> PclRegionGrowing(const Dense& d, size_t n, const RegionGrowingParams& p) {
  auto normals = PclNormals(d, p.normal_radius_m, ResolveThreads(p.threads));
  pcl::RegionGrowing<pcl::PointXYZ, pcl::Normal> rg;
  rg.setMinClusterSize(p.min_segment_size);
  rg.setMaxClusterSize(p.max_segment_size);
  rg.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  rg.setNumberOfNeighbours(static_cast<unsigned>(p.neighbours));
  rg.setInputCloud(d.cloud);
  rg.setInputNormals(normals);
  rg.setSmoothnessThreshold(static_cast<float>(p.smoothness_deg * M_PI / 180.0));
  rg.setCurvatureThreshold(static_cast<float>(p.curvature_threshold));
  std::vector<pcl::PointIndices> clusters;
  rg.extract(clusters);
  return ToScanLabels(d, n, clusters);
}

std::vector<uint32_t> PclConditionalEuclidean(const Dense& d,
                                              size_t n,
                                              const ConditionalEuclideanParams& p) {
  auto normals = PclNormals(d, p.normal_radius_m, ResolveThreads(p.threads));
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::concatenateFields(*d.cloud, *normals, *cloud);
  return ToScanLabels(d, n, stevedore::testing::PclConditionalEuclideanClusters(cloud, p));
}

std::vector<uint32_t> PclDifferenceOfNormals(const Dense& d,
                                             size_t n,
                                             const DifferenceOfNormalsParams& p) {
  const int threads = ResolveThreads(p.threads);
  auto small = PclNormals(d, p.small_radius_m, threads);
  auto large = PclNormals(d, p.large_radius_m, threads);
  const std::vector<pcl::PointIndices> clusters =
      testing::PclDifferenceOfNormalsClusters(d.cloud, small, large, p);
  return ToScanLabels(d, n, clusters);
}

std::vector<uint32_t> PclSupervoxel(const Dense& d, size_t n, const SupervoxelParams& p) {
  pcl::SupervoxelClustering<pcl::PointXYZ> svc(static_cast<float>(p.voxel_resolution_m),
                                               static_cast<float>(p.seed_resolution_m));
  svc.setUseSingleCameraTransform(false);
  svc.setColorImportance(static_cast<float>(p.colour_importance));
  svc.setSpatialImportance(static_cast<float>(p.spatial_importance));
  svc.setNormalImportance(static_cast<float>(p.normal_importance));
  svc.setInputCloud(d.cloud);
  std::map<uint32_t, pcl::Supervoxel<pcl::PointXYZ>::Ptr> clusters;
  svc.extract(clusters);
  const auto labelled = svc.getLabeledCloud();
  std::vector<uint32_t> labels(n, 0);
  for (size_t k = 0; k < labelled->size(); ++k) labels[d.to_scan[k]] = (*labelled)[k].label;
  return labels;
}

using PclRun = std::function<std::vector<uint32_t>(const Dense&, size_t)>;
const std::map<std::string, std::pair<std::string, PclRun>>& PclReferences() {
  static const std::map<std::string, std::pair<std::string, PclRun>> refs = {
      {"ransac",
       {"SACSegmentation + ExtractIndices loop",
        [](const Dense& d, size_t n) { return PclRansac(d, n, RansacParams{}); }}},
      {"region_growing",
       {"NormalEstimationOMP + RegionGrowing",
        [](const Dense& d, size_t n) { return PclRegionGrowing(d, n, RegionGrowingParams{}); }}},
      {"conditional_euclidean",
       {"NormalEstimationOMP + ConditionalEuclideanClustering",
        [](const Dense& d, size_t n) {
          return PclConditionalEuclidean(d, n, ConditionalEuclideanParams{});
        }}},
      {"difference_of_normals",
       {"2x NormalEstimationOMP + DoN + ConditionalRemoval + EuclideanClusterExtraction",
        [](const Dense& d, size_t n) {
          return PclDifferenceOfNormals(d, n, DifferenceOfNormalsParams{});
        }}},
      {"supervoxel",
       {"SupervoxelClustering alone (ours = the same call + plane merge)",
        [](const Dense& d, size_t n) { return PclSupervoxel(d, n, SupervoxelParams{}); }}},
  };
  return refs;
}

std::string Pct(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", 100 * v);
  return b;
}

std::set<std::string> SplitList(const std::string& s) {
  std::set<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.insert(item);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 3, profiles = 300;
  uint64_t seed = 1;
  std::set<std::string> methods, data = {"sim", "table", "mosd"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_segmenters: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--reps")
      reps = std::max(1, std::atoi(next().c_str()));
    else if (a == "--profiles")
      profiles = std::max(10, std::atoi(next().c_str()));
    else if (a == "--seed")
      seed = std::strtoull(next().c_str(), nullptr, 10);
    else if (a == "--methods")
      methods = SplitList(next());
    else if (a == "--data")
      data = SplitList(next());
    else {
      std::fprintf(stderr,
                   "usage: bench_segmenters [--reps N] [--profiles N] [--seed N] "
                   "[--methods a,b] [--data sim,table,mosd]\n");
      return 2;
    }
  }

  std::vector<Dataset> sets;
  if (data.count("sim")) {
    const auto& preset = sim::DefaultPreset();
    sim::SimParams sp = sim::ParamsForPreset(preset);
    sp.sweep.profiles = profiles;
    sp.colour = true;
    auto r = sim::Simulate(sim::BuildScene(preset, seed), sp, seed);
    if (!r) {
      std::fprintf(stderr, "simulate: %s\n", r.status().ToString().c_str());
      return 1;
    }
    Dataset d;
    d.name = "sim";
    d.description = "simulator, preset '" + preset.name + "', seed " + std::to_string(seed) + ", " +
                    std::to_string(profiles) +
                    " profiles x 841 beams, colour; truth = plane "
                    "labels, planes under 100 points not evaluated";
    d.scan = std::move(r->scan);
    d.truth = std::move(r->truth.plane_label);
    d.metrics.min_truth_points = 100;
    sets.push_back(std::move(d));
  }
  if (data.count("table")) {
    auto s = ReadScan(RealFile("table_scene_lms400_downsampled.pcd"));
    if (!s) {
      std::fprintf(stderr, "%s\n", s.status().ToString().c_str());
      return 1;
    }
    Dataset d;
    d.name = "table";
    d.description =
        "real LMS400 table scene (PCL data, 1 cm voxel grid), unorganised, no "
        "colour, no truth";
    d.scan = std::move(*s);
    sets.push_back(std::move(d));
  }
  if (data.count("mosd")) {
    auto s = ReadScan(RealFile("mOSD_learn21_stacked_boxes.pcd"));
    if (!s) {
      std::fprintf(stderr, "%s\n", s.status().ToString().c_str());
      return 1;
    }
    Dataset d;
    d.name = "mosd";
    d.description =
        "real mOSD learn21 (Kinect 640x480, organised, colour); truth = its object "
        "labels (a box is one label but 2-3 planes)";
    d.truth = s->label;
    d.scan = std::move(*s);
    sets.push_back(std::move(d));
  }

  std::printf("# Plane segmenters: measured\n\n");
  std::printf(
      "Command: `bench_segmenters --reps %d --profiles %d --seed %llu` (times are medians "
      "of %d runs, %d threads).\n\n",
      reps, profiles, static_cast<unsigned long long>(seed), reps, ResolveThreads(0));
  for (const auto& d : sets)
    std::printf("- **%s**: %s; %zu points, %zu valid\n", d.name.c_str(), d.description.c_str(),
                d.scan.size(), d.scan.CountValid());
  std::printf("\n## All methods, default parameters\n\n");
  std::printf(
      "| method | data | segments | labelled %% | acc 001 %% | Hoover C/O/U/M/N | noisy %% | "
      "R 003 %% | median ms |\n|---|---|---|---|---|---|---|---|---|\n");
  struct Ours {
    std::vector<uint32_t> labels;
    double ms = 0;
  };
  std::map<std::pair<std::string, std::string>, Ours> ours;
  for (const auto& m : ListSegmenters()) {
    if (!methods.empty() && !methods.count(m.name)) continue;
    for (const auto& d : sets) {
      std::vector<double> times;
      PlaneSegmentation r;
      for (int k = 0; k < reps; ++k) {
        r = RunSegmenter(m.name, d.scan);
        if (!r.status.ok()) break;
        times.push_back(r.StageMs("total"));
      }
      if (!r.status.ok()) {
        std::printf("| %s | %s | %s | | | | | | |\n", m.name.c_str(), d.name.c_str(),
                    StatusCodeName(r.status.code()));
        std::fflush(stdout);
        continue;
      }
      ours[{m.name, d.name}] = {r.labels, Median(times)};
      std::string acc = "-", hoover = "-", noisy = "-", rr = "-";
      if (!d.truth.empty()) {
        const auto e = EvaluateSegmentation(r.labels, d.truth, d.metrics);
        acc = Pct(e.pointwise_accuracy);
        hoover = std::to_string(e.hoover.correct) + "/" + std::to_string(e.hoover.over) + "/" +
                 std::to_string(e.hoover.under) + "/" + std::to_string(e.hoover.missed) + "/" +
                 std::to_string(e.hoover.noise);
        noisy = Pct(e.noisy_ratio);
        rr = Pct(e.table2.r);
      }
      std::printf(
          "| %s | %s | %zu | %s | %s | %s | %s | %s | %.0f |\n", m.name.c_str(), d.name.c_str(),
          r.segments.size(),
          Pct(static_cast<double>(r.labelled_points) / std::max<size_t>(1, r.valid_points)).c_str(),
          acc.c_str(), hoover.c_str(), noisy.c_str(), rr.c_str(), Median(times));
      std::fflush(stdout);
    }
  }

  std::printf("\n## Methods 1-5: ours vs PCL on the same points\n\n");
  std::printf(
      "PCL gets the valid points as a dense cloud (built outside the timing) and the "
      "same parameters; PCL normals: NormalEstimationOMP with the same radius and "
      "thread count. `agree` = 001 accuracy of ours with PCL's labels as the truth.\n\n");
  std::printf(
      "| method | data | PCL reference | ours ms | PCL ms | PCL/ours | ours acc %% | "
      "PCL acc %% | ours segs | PCL segs | agree %% |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [name, ref] : PclReferences()) {
    if (!methods.empty() && !methods.count(name)) continue;
    for (const auto& d : sets) {
      const auto it = ours.find({name, d.name});
      if (it == ours.end()) continue;
      const Dense dense = MakeDense(d.scan);
      std::vector<double> times;
      std::vector<uint32_t> labels;
      for (int k = 0; k < reps; ++k) {
        const auto t0 = Clock::now();
        labels = ref.second(dense, d.scan.size());
        times.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      }
      std::set<uint32_t> segs(labels.begin(), labels.end());
      segs.erase(0);
      std::set<uint32_t> our_segs(it->second.labels.begin(), it->second.labels.end());
      our_segs.erase(0);
      std::string ours_acc = "-", pcl_acc = "-";
      if (!d.truth.empty()) {
        ours_acc =
            Pct(EvaluateSegmentation(it->second.labels, d.truth, d.metrics).pointwise_accuracy);
        pcl_acc = Pct(EvaluateSegmentation(labels, d.truth, d.metrics).pointwise_accuracy);
      }
      const auto agree = EvaluateSegmentation(it->second.labels, labels);
      const double pcl_ms = Median(times);
      std::printf("| %s | %s | %s | %.0f | %.0f | %.2f | %s | %s | %zu | %zu | %s |\n",
                  name.c_str(), d.name.c_str(), ref.first.c_str(), it->second.ms, pcl_ms,
                  pcl_ms / std::max(1e-9, it->second.ms), ours_acc.c_str(), pcl_acc.c_str(),
                  our_segs.size(), segs.size(),
                  agree.status.ok() ? Pct(agree.pointwise_accuracy).c_str() : "-");
      std::fflush(stdout);
    }
  }
  return 0;
}
