#pragma once
// Zero-copy views of a Scan for OpenCV and Eigen code.

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "vision/scan.hpp"

namespace stevedore {

/// n x 3 CV_32F matrix over scan.points (row stride 16 bytes); shares the memory.
inline cv::Mat AsMat(const Scan& scan) {
  auto* data =
      const_cast<float*>(scan.points->points.empty() ? nullptr : scan.points->points[0].data);
  return cv::Mat(static_cast<int>(scan.size()), 3, CV_32F, data, sizeof(pcl::PointXYZ));
}

/// 3 x n Eigen map over scan.points; shares the memory.
inline Eigen::Map<const Eigen::Matrix3Xf, 0, Eigen::OuterStride<>> AsEigen(const Scan& scan) {
  const float* data = scan.points->points.empty() ? nullptr : scan.points->points[0].data;
  return {data, 3, static_cast<Eigen::Index>(scan.size()),
          Eigen::OuterStride<>(sizeof(pcl::PointXYZ) / sizeof(float))};
}

}  // namespace stevedore
