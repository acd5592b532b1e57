// The only TU that includes PCL's supervoxel templates (precompiled in pcl_segmentation).
#include "vision/segmenters/supervoxel.hpp"

#include <pcl/segmentation/supervoxel_clustering.h>

#include <cmath>
#include <map>

#include "vision/segmenters/common.hpp"
#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {}  // namespace

const ParamTable<SupervoxelParams>& SupervoxelParamTable() {
  using P = SupervoxelParams;
  static const ParamTable<P> table = {
      Row("voxel_resolution_m", &P::voxel_resolution_m, "m", Closed(0.008, 1),
          "[Paper001] sec. 3.1",
          "R_voxel, the octree leaf size; at least 8 mm, about 3 point spacings at 2 m: finer "
          "voxels hold few points and multiply the voxels to grow over."),
      Row("seed_resolution_m", &P::seed_resolution_m, "m", Closed(0.05, 10), "[Paper001] sec. 3.1",
          "R_seed, the seed grid; > voxel_resolution_m and at most 500 x it (PCL grows the "
          "supervoxels for 1.8 x seed / voxel steps over every voxel); 10 m holds a container."),
      Row("colour_importance", &P::colour_importance, "", NonNegative(), "[Paper001] sec. 3.1",
          "w_c (our scans have no colour anyway)."),
      Row("spatial_importance", &P::spatial_importance, "", NonNegative(), "[Paper001] sec. 3.1",
          "w_s."),
      Row("normal_importance", &P::normal_importance, "", NonNegative(), "[Paper001] sec. 3.1",
          "w_n."),
      BoolRow("merge", &P::merge, "ours", "Merge supervoxels into planes (not in [Paper001])."),
      Row("merge_angle_deg", &P::merge_angle_deg, "deg", OpenClosed(0, 90), "ours",
          "Max normal angle between merged supervoxels."),
      Row("merge_distance_m", &P::merge_distance_m, "m", OpenClosed(0, 1), "ours",
          "Max centroid-to-plane distance between merged supervoxels."),
      Row("min_segment_size", &P::min_segment_size, "points", AtLeast(1), "ours",
          "Smaller segments are dropped."),
  };
  return table;
}

constexpr double kMaxSeedToVoxel = 500;

Status SupervoxelParams::Validate() const {
  if (Status s = CheckParams(SupervoxelParamTable(), *this, "supervoxel."); !s.ok()) return s;
  if (!(seed_resolution_m > voxel_resolution_m))
    return OutOfRange("supervoxel.seed_resolution_m = " + FormatParamDouble(seed_resolution_m) +
                      ", must be > voxel_resolution_m (" + FormatParamDouble(voxel_resolution_m) +
                      ")");
  // PCL grows every supervoxel for 1.8 x seed / voxel steps, each over all voxels: the ratio is
  // the cost. 500 is [Paper001]'s (5 m / 0.01 m); 1000 took 18 x as long (docs/segmenters.md).
  if (seed_resolution_m > kMaxSeedToVoxel * voxel_resolution_m)
    return OutOfRange("supervoxel.seed_resolution_m = " + FormatParamDouble(seed_resolution_m) +
                      ", must be <= " + FormatParamBound(kMaxSeedToVoxel) +
                      " x voxel_resolution_m (" + FormatParamDouble(voxel_resolution_m) + ")");
  return {};
}

PlaneSegmentation SegmentSupervoxel(const Scan& scan, const SupervoxelParams& params) {
  PlaneSegmentation r;
  segmenters::StageClock clock;
  if (!segmenters::Open(scan, params, "supervoxel", false, r, clock)) return r;
  // PCL's octree must not see NaN: give it the valid points only.
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<uint32_t> to_scan;
  to_scan.reserve(r.valid_points);
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) to_scan.push_back(static_cast<uint32_t>(i));
  cloud->resize(to_scan.size());
  for (size_t k = 0; k < to_scan.size(); ++k) (*cloud)[k] = (*scan.points)[to_scan[k]];
  cloud->is_dense = true;
  clock.Mark(r, "prepare");

  // PCL may throw (e.g. an octree too deep for the bounding box); nothing escapes this call.
  try {
    pcl::SupervoxelClustering<pcl::PointXYZ> svc(static_cast<float>(params.voxel_resolution_m),
                                                 static_cast<float>(params.seed_resolution_m));
    // A lidar has no depth-dependent quantisation: no single-camera (log z) transform.
    svc.setUseSingleCameraTransform(false);
    svc.setColorImportance(static_cast<float>(params.colour_importance));
    svc.setSpatialImportance(static_cast<float>(params.spatial_importance));
    svc.setNormalImportance(static_cast<float>(params.normal_importance));
    svc.setInputCloud(cloud);
    std::map<uint32_t, pcl::Supervoxel<pcl::PointXYZ>::Ptr> clusters;
    svc.extract(clusters);
    const auto labelled = svc.getLabeledCloud();
    clock.Mark(r, "supervoxels");

    std::map<uint32_t, uint32_t> index;  // supervoxel label -> dense id
    for (const auto& [label, sv] : clusters)
      index.emplace(label, static_cast<uint32_t>(index.size()));
    segmenters::UnionFind uf(index.size());
    if (params.merge) {
      std::multimap<uint32_t, uint32_t> adjacency;
      svc.getSupervoxelAdjacency(adjacency);
      const float cos_max = static_cast<float>(std::cos(params.merge_angle_deg * M_PI / 180.0));
      const float dmax = static_cast<float>(params.merge_distance_m);
      for (const auto& [a, b] : adjacency) {
        if (a >= b) continue;  // each pair is listed both ways
        const auto ia = clusters.find(a), ib = clusters.find(b);
        if (ia == clusters.end() || ib == clusters.end()) continue;
        const auto& na = ia->second->normal_;
        const auto& nb = ib->second->normal_;
        const Eigen::Vector3f n1(na.normal_x, na.normal_y, na.normal_z);
        const Eigen::Vector3f n2(nb.normal_x, nb.normal_y, nb.normal_z);
        if (!std::isfinite(n1.x()) || !std::isfinite(n2.x())) continue;
        if (std::abs(n1.normalized().dot(n2.normalized())) < cos_max) continue;
        const Eigen::Vector3f c1 = ia->second->centroid_.getVector3fMap();
        const Eigen::Vector3f c2 = ib->second->centroid_.getVector3fMap();
        if (std::abs(n1.normalized().dot(c2 - c1)) > dmax ||
            std::abs(n2.normalized().dot(c1 - c2)) > dmax)
          continue;
        uf.Union(index.at(a), index.at(b));
      }
    }
    for (size_t k = 0; k < to_scan.size() && k < labelled->size(); ++k) {
      const uint32_t l = (*labelled)[k].label;
      const auto it = index.find(l);
      if (l == 0 || it == index.end()) continue;
      r.labels[to_scan[k]] = uf.Find(it->second) + 1;
    }
  } catch (const std::exception& e) {
    r.labels.clear();
    r.status = Internal(std::string("supervoxel: pcl::SupervoxelClustering failed: ") + e.what());
    return r;
  }
  clock.Mark(r, "merge");
  segmenters::Finish(scan, static_cast<size_t>(params.min_segment_size), r);
  clock.Mark(r, "segment_stats");
  clock.Total(r);
  return r;
}

namespace segmenters {

Entry SupervoxelEntry() {
  SegmenterInfo info;
  info.name = "supervoxel";
  info.number = 5;
  info.summary = "PCL supervoxels (001's settings), then adjacent supervoxels merged into planes";
  info.source = "001 sec. 2.5 (Papon et al. 2013); calls pcl::SupervoxelClustering";
  info.input_note = "any scan; with 001's R_seed = 5 m supervoxels are huge (001: unsuited)";
  return MakeEntry(info, SupervoxelParamTable(), [](const Scan& s, const SupervoxelParams& p) {
    return SegmentSupervoxel(s, p);
  });
}

}  // namespace segmenters
}  // namespace stevedore
