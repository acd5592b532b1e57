#pragma once
// The exact Euclidean distance transform the watershed's markers come from.

#include <opencv2/core.hpp>

namespace stevedore {

/// Euclidean distance [px] of every non-zero pixel of `binary` to the nearest zero pixel (0 on
/// zero pixels; pixels outside the image are not zeros): the values of cv::distanceTransform
/// with DIST_L2 and DIST_MASK_PRECISE, on all cores.
cv::Mat1f DistanceToBackground(const cv::Mat1b& binary);

}  // namespace stevedore
