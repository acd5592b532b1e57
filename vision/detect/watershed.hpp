#pragma once
// Marker watershed on the z-normal image ([Thesis] 4.1.6): smoothing, threshold, morphology,
// Euclidean distance transform (distance_transform.hpp), markers from the distance peaks,
// flooding from the markers (flooding.hpp), the regions' rectangles (regions.hpp).

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "vision/detect/projection.hpp"
#include "vision/detect/regions.hpp"

namespace stevedore {

struct WatershedParams {
  int gaussian_px = 3;              ///< Gaussian window [px] ([Thesis] 4.1.6.1: 3 x 3); odd,
                                    ///< 1 = none
  double threshold = 0.0;           ///< foreground: z-normal above this; [0, 1), 0 = Otsu
                                    ///< ([Thesis] 4.1.6.1)
  double min_threshold = 0.90;      ///< Otsu's threshold is never taken below this; [0, 1)
                                    ///< ([Thesis] 4.1.4 found 0.90 separates faces from edges)
  int close_iterations = 1;         ///< 3 x 3 dilations then as many erosions: fills holes
                                    ///< ([Thesis] 4.1.6.2); >= 0
  int open_iterations = 1;          ///< 3 x 3 erosions then dilations: cuts thin bridges; >= 0
  double marker_distance_m = 0.02;  ///< markers: connected pixels farther than this from the
                                    ///< background [m]; > 0. Absolute, so small and large
                                    ///< cartons both get one (a fraction of the global maximum,
                                    ///< as [Thesis] 4.1.6 used, loses small boxes next to large
                                    ///< ones)
  Status Validate() const;
};

struct WatershedResult {
  Status status = FailedPrecondition("SegmentWatershed was not called");
  double threshold_used = 0;  ///< the z-normal threshold applied
  cv::Mat1b smoothed;         ///< 8-bit z-normal after the Gaussian (z-normal x 255)
  cv::Mat1b binary;           ///< foreground after morphology
  cv::Mat1f distance;         ///< distance to the background [px]
  cv::Mat1i markers;          ///< 0 = none, 1..M
  cv::Mat1i labels;           ///< 0 = background, 1..N after flooding
  std::vector<ImageSegment> segments;
  double elapsed_ms = 0;
};

WatershedResult SegmentWatershed(const ZNormalImage& image, const WatershedParams& params = {});

}  // namespace stevedore
