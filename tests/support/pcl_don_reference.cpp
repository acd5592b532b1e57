#include "tests/support/pcl_don_reference.hpp"

#include <pcl/features/don.h>
#include <pcl/filters/conditional_removal.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/conditional_euclidean_clustering.h>
#include <pcl/segmentation/extract_clusters.h>

#include <cmath>
#include <cstdint>
#include <memory>

namespace stevedore::testing {

std::vector<pcl::PointIndices> PclDifferenceOfNormalsClusters(
    const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud,
    const pcl::PointCloud<pcl::Normal>::Ptr& small_normals,
    const pcl::PointCloud<pcl::Normal>::Ptr& large_normals,
    const DifferenceOfNormalsParams& p) {
  pcl::DifferenceOfNormalsEstimation<pcl::PointXYZ, pcl::Normal, pcl::PointNormal> don;
  don.setInputCloud(cloud);
  don.setNormalScaleSmall(small_normals);
  don.setNormalScaleLarge(large_normals);
  auto don_cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::copyPointCloud(*cloud, *don_cloud);
  if (!don.initCompute()) return {};
  don.computeFeature(*don_cloud);
  // |DoN| is stored in `curvature`; [Paper001] keeps the points below the threshold.
  auto cond = std::make_shared<pcl::ConditionOr<pcl::PointNormal>>();
  cond->addComparison(std::make_shared<pcl::FieldComparison<pcl::PointNormal>>(
      "curvature", pcl::ComparisonOps::LE, p.threshold));
  pcl::ConditionalRemoval<pcl::PointNormal> removal(true);
  removal.setCondition(cond);
  removal.setInputCloud(don_cloud);
  auto kept = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  removal.filter(*kept);
  std::vector<uint8_t> gone(don_cloud->size(), 0);
  for (auto i : *removal.getRemovedIndices()) gone[static_cast<size_t>(i)] = 1;
  std::vector<uint32_t> kept_to_cloud;
  for (size_t i = 0; i < gone.size(); ++i)
    if (!gone[i]) kept_to_cloud.push_back(static_cast<uint32_t>(i));
  pcl::EuclideanClusterExtraction<pcl::PointNormal> ec;
  ec.setClusterTolerance(p.cluster_tolerance_m);
  ec.setMinClusterSize(p.min_cluster_size);
  ec.setMaxClusterSize(p.max_cluster_size);
  ec.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointNormal>>());
  ec.setInputCloud(kept);
  std::vector<pcl::PointIndices> clusters;
  ec.extract(clusters);
  for (auto& c : clusters)
    for (auto& i : c.indices) i = static_cast<int>(kept_to_cloud[static_cast<size_t>(i)]);
  return clusters;
}

namespace {

bool SameDominantAxis(const pcl::PointNormal& a, const pcl::PointNormal& b, float) {
  auto axis = [](const pcl::PointNormal& q) {
    const float x = std::abs(q.normal_x), y = std::abs(q.normal_y), z = std::abs(q.normal_z);
    return x >= y ? (x >= z ? 0 : 2) : (y >= z ? 1 : 2);
  };
  return std::isfinite(a.normal_x) && std::isfinite(b.normal_x) && axis(a) == axis(b);
}

}  // namespace

std::vector<pcl::PointIndices> PclConditionalEuclideanClusters(
    const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, const ConditionalEuclideanParams& p) {
  pcl::ConditionalEuclideanClustering<pcl::PointNormal> cec;
  cec.setInputCloud(cloud);
  cec.setConditionFunction(&SameDominantAxis);
  cec.setClusterTolerance(static_cast<float>(p.radius_m));
  cec.setMinClusterSize(p.min_cluster_size);
  cec.setMaxClusterSize(p.max_cluster_size);
  std::vector<pcl::PointIndices> clusters;
  cec.segment(clusters);
  return clusters;
}

}  // namespace stevedore::testing
