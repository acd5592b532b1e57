// k-d tree neighbourhoods for the segmenters: the only TU of the library that includes PCL's
// FLANN k-d tree (its templates are precompiled in pcl_kdtree for PointXYZ).
#include <algorithm>
#include <cmath>

#include <pcl/kdtree/kdtree_flann.h>

#include "vision/parallel.hpp"
#include "vision/segmenters/common.hpp"

namespace stevedore::segmenters {

namespace {

/// A cloud of the valid points only (FLANN must not see NaN) and the map back to scan indices.
struct ValidCloud {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<uint32_t> to_scan;
};

ValidCloud MakeValidCloud(const Scan& scan, const std::vector<uint8_t>& valid) {
  ValidCloud vc;
  const size_t n = scan.size();
  vc.to_scan.reserve(n);
  for (size_t i = 0; i < n; ++i)
    if (valid[i]) vc.to_scan.push_back(static_cast<uint32_t>(i));
  vc.cloud->resize(vc.to_scan.size());
  for (size_t k = 0; k < vc.to_scan.size(); ++k) (*vc.cloud)[k] = (*scan.points)[vc.to_scan[k]];
  vc.cloud->is_dense = true;
  return vc;
}

/// Runs `query(k, indices, sq_dists)` for every valid point on `threads` threads and packs the
/// results (without the point itself) into CSR over scan indices.
template <typename Query>
Neighbours Collect(const Scan& scan, const ValidCloud& vc, int threads, Query query) {
  const size_t m = vc.to_scan.size();
  std::vector<std::vector<uint32_t>> lists(m);
  ParallelBlocks(m, threads, [&](size_t b, size_t e) {
    pcl::Indices idx;
    std::vector<float> d2;
    for (size_t k = b; k < e; ++k) {
      idx.clear();
      d2.clear();
      query(k, idx, d2);
      auto& out = lists[k];
      out.reserve(idx.size());
      for (size_t j = 0; j < idx.size(); ++j)
        if (static_cast<size_t>(idx[j]) != k) out.push_back(vc.to_scan[static_cast<size_t>(idx[j])]);
    }
  });
  Neighbours nb;
  nb.offset.assign(scan.size() + 1, 0);
  size_t total = 0;
  for (const auto& l : lists) total += l.size();
  nb.index.reserve(total);
  size_t k = 0;
  for (size_t i = 0; i < scan.size(); ++i) {
    if (k < m && vc.to_scan[k] == i) {
      nb.index.insert(nb.index.end(), lists[k].begin(), lists[k].end());
      ++k;
    }
    nb.offset[i + 1] = static_cast<uint32_t>(nb.index.size());
  }
  return nb;
}

}  // namespace

Neighbours KNearest(const Scan& scan,
                    const std::vector<uint8_t>& valid,
                    int k,
                    double max_distance,
                    int threads) {
  const ValidCloud vc = MakeValidCloud(scan, valid);
  if (vc.to_scan.empty() || k < 1) {
    Neighbours nb;
    nb.offset.assign(scan.size() + 1, 0);
    return nb;
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(/*sorted=*/true);
  tree.setInputCloud(vc.cloud);
  const float max2 = max_distance > 0 ? static_cast<float>(max_distance * max_distance)
                                      : std::numeric_limits<float>::infinity();
  return Collect(scan, vc, threads, [&](size_t q, pcl::Indices& idx, std::vector<float>& d2) {
    tree.nearestKSearch(static_cast<pcl::index_t>(q), k + 1, idx, d2);
    size_t keep = 0;
    while (keep < idx.size() && d2[keep] <= max2) ++keep;
    idx.resize(keep);
    // k + 1 includes the point itself (distance 0), removed in Collect; keep at most k others.
    if (idx.size() > static_cast<size_t>(k) + 1) idx.resize(static_cast<size_t>(k) + 1);
  });
}

Neighbours WithinRadius(const Scan& scan,
                        const std::vector<uint8_t>& valid,
                        double radius,
                        int max_neighbours,
                        int threads) {
  const ValidCloud vc = MakeValidCloud(scan, valid);
  if (vc.to_scan.empty() || !(radius > 0)) {
    Neighbours nb;
    nb.offset.assign(scan.size() + 1, 0);
    return nb;
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(/*sorted=*/true);
  tree.setInputCloud(vc.cloud);
  const unsigned max_nn = max_neighbours > 0 ? static_cast<unsigned>(max_neighbours) + 1 : 0;
  return Collect(scan, vc, threads, [&](size_t q, pcl::Indices& idx, std::vector<float>& d2) {
    tree.radiusSearch(static_cast<pcl::index_t>(q), radius, idx, d2, max_nn);
  });
}

}  // namespace stevedore::segmenters
