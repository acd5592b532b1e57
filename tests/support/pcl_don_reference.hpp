#pragma once
// PCL's Difference-of-Normals segmentation ([Paper001]): pcl::DifferenceOfNormalsEstimation,
// then ConditionalRemoval keeping |DoN| <= threshold, then EuclideanClusterExtraction; and
// PCL's conditional Euclidean clustering with [Paper001]'s condition. The references our
// SegmentDifferenceOfNormals and SegmentConditionalEuclidean are tested
// (tests/vision/segmenters_pcl_test.cpp) and benchmarked (bench/segmenters_bench.cpp) against.
// One translation unit holds PCL's templates for both.

#include <pcl/PointIndices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <vector>

#include "vision/segmenters/conditional_euclidean.hpp"
#include "vision/segmenters/difference_of_normals.hpp"

namespace stevedore::testing {

/// The clusters of `cloud` given its normals at the small and the large radius (one per
/// point, same order), indices into `cloud`. Uses p.threshold, p.cluster_tolerance_m,
/// p.min_cluster_size and p.max_cluster_size; the radii are the caller's. Empty if PCL refuses
/// the input (DifferenceOfNormalsEstimation::initCompute fails).
std::vector<pcl::PointIndices> PclDifferenceOfNormalsClusters(
    const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud,
    const pcl::PointCloud<pcl::Normal>::Ptr& small_normals,
    const pcl::PointCloud<pcl::Normal>::Ptr& large_normals,
    const DifferenceOfNormalsParams& p);

/// pcl::ConditionalEuclideanClustering of `cloud` (points with their normals) under [Paper001]
/// eq. (3) as ours reads it (the same dominant |normal| axis; a point without a finite normal
/// joins nothing), with p.radius_m, p.min_cluster_size and p.max_cluster_size; indices into
/// `cloud`.
std::vector<pcl::PointIndices> PclConditionalEuclideanClusters(
    const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, const ConditionalEuclideanParams& p);

}  // namespace stevedore::testing
