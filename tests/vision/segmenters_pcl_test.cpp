// Ours against PCL where PCL implements the same algorithm: given the same normals, our region
// growing, conditional Euclidean clustering and DoN segmentation must partition the real LMS400
// table scene as pcl::RegionGrowing, pcl::ConditionalEuclideanClustering and PCL's DoN +
// ConditionalRemoval + EuclideanClusterExtraction do; our RANSAC must find PCL's first plane.
#include <gtest/gtest.h>
#include <pcl/common/io.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/region_growing.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <cmath>
#include <set>

#include "tests/support/pcl_don_reference.hpp"
#include "tests/support/test_paths.hpp"
#include "vision/io/scan_io.hpp"
#include "vision/normals/normals.hpp"
#include "vision/segmenters/conditional_euclidean.hpp"
#include "vision/segmenters/difference_of_normals.hpp"
#include "vision/segmenters/metrics.hpp"
#include "vision/segmenters/ransac.hpp"
#include "vision/segmenters/region_growing.hpp"

namespace stevedore {
namespace {

class AgainstPcl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto s = ReadScan(testing::RealDataFile("table_scene_lms400_downsampled.pcd"));
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    scan_ = new Scan(std::move(*s));
  }
  static void TearDownTestSuite() { delete scan_; }

  /// Points with a finite normal, as PCL clouds (xyz, normals) plus the map back.
  struct Clouds {
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    pcl::PointCloud<pcl::Normal>::Ptr normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
    std::vector<uint32_t> to_scan;
  };
  static Clouds WithNormals(const Normals& n) {
    Clouds c;
    for (size_t i = 0; i < scan_->size(); ++i) {
      if (!scan_->IsValid(i) || !std::isfinite(n.normal[i].x())) continue;
      c.xyz->push_back((*scan_->points)[i]);
      pcl::Normal pn(n.normal[i].x(), n.normal[i].y(), n.normal[i].z());
      pn.curvature = n.curvature[i];
      c.normals->push_back(pn);
      c.to_scan.push_back(static_cast<uint32_t>(i));
    }
    return c;
  }
  static std::vector<uint32_t> Labels(const Clouds& c,
                                      const std::vector<pcl::PointIndices>& clusters,
                                      const std::vector<uint32_t>* remap = nullptr) {
    std::vector<uint32_t> out(scan_->size(), 0);
    for (size_t k = 0; k < clusters.size(); ++k)
      for (auto i : clusters[k].indices) {
        const size_t j = remap ? (*remap)[static_cast<size_t>(i)] : static_cast<size_t>(i);
        out[c.to_scan[j]] = static_cast<uint32_t>(k + 1);
      }
    return out;
  }
  static size_t Count(const std::vector<uint32_t>& labels) {
    std::set<uint32_t> s(labels.begin(), labels.end());
    s.erase(0);
    return s.size();
  }
  /// Agreement: 001 accuracy of `ours` with `pcl` as the truth, and the reverse.
  static void ExpectSamePartition(const std::vector<uint32_t>& ours,
                                  const std::vector<uint32_t>& pcl,
                                  double min_agreement) {
    const auto a = EvaluateSegmentation(ours, pcl), b = EvaluateSegmentation(pcl, ours);
    ASSERT_TRUE(a.status.ok() && b.status.ok());
    EXPECT_GE(a.pointwise_accuracy, min_agreement);
    EXPECT_GE(b.pointwise_accuracy, min_agreement);
    EXPECT_NEAR(static_cast<double>(Count(ours)), static_cast<double>(Count(pcl)), 1.0);
  }
  static Scan* scan_;
};
Scan* AgainstPcl::scan_ = nullptr;

TEST_F(AgainstPcl, RegionGrowingGivenTheSameNormals) {
  const RegionGrowingParams p;
  NormalParams np;
  np.radius_m = p.normal_radius_m;
  auto normals = EstimateNormals(*scan_, np);
  ASSERT_TRUE(normals.status.ok());
  const PlaneSegmentation ours = SegmentRegionGrowing(*scan_, p);
  ASSERT_TRUE(ours.status.ok());
  const Clouds c = WithNormals(normals);
  pcl::RegionGrowing<pcl::PointXYZ, pcl::Normal> rg;
  rg.setMinClusterSize(p.min_segment_size);
  rg.setMaxClusterSize(p.max_segment_size);
  rg.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  rg.setNumberOfNeighbours(static_cast<unsigned>(p.neighbours));
  rg.setInputCloud(c.xyz);
  rg.setInputNormals(c.normals);
  rg.setSmoothnessThreshold(static_cast<float>(p.smoothness_deg * M_PI / 180.0));
  rg.setCurvatureThreshold(static_cast<float>(p.curvature_threshold));
  std::vector<pcl::PointIndices> clusters;
  rg.extract(clusters);
  ExpectSamePartition(ours.labels, Labels(c, clusters), 0.999);
}

TEST_F(AgainstPcl, ConditionalEuclideanGivenTheSameNormals) {
  ConditionalEuclideanParams p;
  p.min_cluster_size = 200;  // 001's 3000 leaves two clusters here: compare more of them
  NormalParams np;
  np.radius_m = p.normal_radius_m;
  auto normals = EstimateNormals(*scan_, np);
  ASSERT_TRUE(normals.status.ok());
  const PlaneSegmentation ours = SegmentConditionalEuclidean(*scan_, p);
  ASSERT_TRUE(ours.status.ok());
  const Clouds c = WithNormals(normals);
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::concatenateFields(*c.xyz, *c.normals, *cloud);
  const std::vector<pcl::PointIndices> clusters =
      testing::PclConditionalEuclideanClusters(cloud, p);
  ASSERT_GE(clusters.size(), 3u);
  ExpectSamePartition(ours.labels, Labels(c, clusters), 0.999);
}

TEST_F(AgainstPcl, DifferenceOfNormalsGivenTheSameNormals) {
  const DifferenceOfNormalsParams p;
  NormalParams small_p, large_p;
  small_p.radius_m = p.small_radius_m;
  large_p.radius_m = p.large_radius_m;
  auto small = EstimateNormalsUnorganised(*scan_, small_p);
  auto large = EstimateNormalsUnorganised(*scan_, large_p);
  ASSERT_TRUE(small.status.ok() && large.status.ok());
  const PlaneSegmentation ours = SegmentDifferenceOfNormals(*scan_, p);
  ASSERT_TRUE(ours.status.ok());
  // Points with both normals, in one cloud.
  Clouds c;
  auto n_large = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  for (size_t i = 0; i < scan_->size(); ++i) {
    if (!std::isfinite(small.normal[i].x()) || !std::isfinite(large.normal[i].x())) continue;
    c.xyz->push_back((*scan_->points)[i]);
    c.normals->push_back(
        pcl::Normal(small.normal[i].x(), small.normal[i].y(), small.normal[i].z()));
    n_large->push_back(pcl::Normal(large.normal[i].x(), large.normal[i].y(), large.normal[i].z()));
    c.to_scan.push_back(static_cast<uint32_t>(i));
  }
  const std::vector<pcl::PointIndices> clusters =
      testing::PclDifferenceOfNormalsClusters(c.xyz, c.normals, n_large, p);
  ASSERT_GE(clusters.size(), 3u);
  ExpectSamePartition(ours.labels, Labels(c, clusters), 0.999);
}

TEST_F(AgainstPcl, RansacFindsPclsFirstPlane) {
  const RansacParams p;
  const PlaneSegmentation ours = SegmentRansac(*scan_, p);
  ASSERT_TRUE(ours.status.ok());
  ASSERT_FALSE(ours.segments.empty());
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(p.distance_threshold);
  seg.setMaxIterations(p.max_iterations);
  seg.setInputCloud(scan_->points);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coeff;
  seg.segment(inliers, coeff);
  ASSERT_EQ(coeff.values.size(), 4u);
  const Eigen::Vector3d n(coeff.values[0], coeff.values[1], coeff.values[2]);
  const auto& first = ours.segments[0];
  EXPECT_GT(std::abs(n.normalized().dot(first.plane.normal)), std::cos(1.0 * M_PI / 180));
  EXPECT_NEAR(static_cast<double>(first.inliers), static_cast<double>(inliers.indices.size()),
              0.02 * static_cast<double>(inliers.indices.size()));
}

}  // namespace
}  // namespace stevedore
