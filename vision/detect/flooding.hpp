#pragma once
// Growing labelled regions over a mask: the watershed's flooding from its markers, and the
// breadth-first growth the box geometry uses to give a face its edge pixels back.

#include <opencv2/core.hpp>

namespace stevedore {

/// Flooding from markers over `mask` in order of decreasing `priority` (a marker-controlled
/// watershed without lines); pixels outside the mask stay 0.
cv::Mat1i FloodFromMarkers(const cv::Mat1i& markers,
                           const cv::Mat1b& mask,
                           const cv::Mat1f& priority);

/// Grows labelled regions into unlabelled `mask` pixels by breadth-first steps (4-connected),
/// at most `max_steps`; regions meet halfway across a band they share.
cv::Mat1i GrowRegions(const cv::Mat1i& labels, const cv::Mat1b& mask, int max_steps);

}  // namespace stevedore
