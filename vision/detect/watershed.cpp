#include "vision/detect/watershed.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "core/parallel.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/detect/distance_transform.hpp"
#include "vision/detect/flooding.hpp"

namespace stevedore {

Status WatershedParams::Validate() const {
  if (Status s = CheckParams(WatershedParamTable(), *this, "watershed."); !s.ok()) return s;
  if (gaussian_px % 2 == 0)
    return OutOfRange("watershed.gaussian_px = " + std::to_string(gaussian_px) + ", must be odd");
  return {};
}

WatershedResult SegmentWatershed(const ZNormalImage& image, const WatershedParams& params) {
  WatershedResult out;
  if (Status s = params.Validate(); !s.ok()) {
    out.status = s;
    return out;
  }
  if (image.znormal.empty()) {
    out.status = FailedPrecondition("watershed: empty z-normal image");
    return out;
  }
  const auto t0 = std::chrono::steady_clock::now();
  cv::Mat1b z8;
  image.znormal.convertTo(z8, CV_8U, 255.0);
  if (params.gaussian_px > 1)
    cv::GaussianBlur(z8, out.smoothed, cv::Size(params.gaussian_px, params.gaussian_px), 0);
  else
    out.smoothed = z8;

  double thr = params.threshold;
  if (thr == 0) {
    // Otsu over the non-empty pixels only (empty space would dominate the histogram). Otsu
    // sees only the histogram: the values are counted (row bands, all cores) and handed to
    // OpenCV sorted.
    const int nbands = std::clamp(z8.rows / 32, 1, 8);
    std::vector<std::array<size_t, 256>> hist(static_cast<size_t>(nbands));
    ParallelTasks(hist.size(), 0, [&](size_t b) {
      hist[b].fill(0);
      const int r0 = static_cast<int>(z8.rows * b / hist.size());
      const int r1 = static_cast<int>(z8.rows * (b + 1) / hist.size());
      for (int r = r0; r < r1; ++r) {
        const uint8_t* zr = z8[r];
        const uint8_t* sr = out.smoothed[r];
        for (int c = 0; c < z8.cols; ++c)
          if (zr[c]) ++hist[b][sr[c]];
      }
    });
    std::vector<uint8_t> values;
    for (int v = 0; v < 256; ++v) {
      size_t count = 0;
      for (const auto& h : hist) count += h[static_cast<size_t>(v)];
      values.insert(values.end(), count, static_cast<uint8_t>(v));
    }
    if (values.empty()) {
      out.status = FailedPrecondition("watershed: the z-normal image has no data");
      return out;
    }
    cv::Mat1b column(static_cast<int>(values.size()), 1, values.data());
    cv::Mat1b dummy;
    thr = cv::threshold(column, dummy, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU) / 255.0;
    thr = std::max(thr, params.min_threshold);
  }
  out.threshold_used = thr;
  out.binary = out.smoothed > static_cast<uint8_t>(std::clamp(std::lround(thr * 255), 0L, 254L));
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  if (params.close_iterations > 0)
    cv::morphologyEx(out.binary, out.binary, cv::MORPH_CLOSE, kernel, cv::Point(-1, -1),
                     params.close_iterations);
  if (params.open_iterations > 0)
    cv::morphologyEx(out.binary, out.binary, cv::MORPH_OPEN, kernel, cv::Point(-1, -1),
                     params.open_iterations);
  // Depth edges stay background whatever the morphology did.
  out.binary.setTo(0, image.boundary);

  out.distance = DistanceToBackground(out.binary);
  const float marker_px = static_cast<float>(params.marker_distance_m / image.pixel_size_m);
  cv::Mat1b peaks = out.distance > marker_px;
  cv::Mat1i markers;
  cv::connectedComponents(peaks, markers, 4, CV_32S);
  out.markers = markers;
  out.labels = FloodFromMarkers(markers, out.binary, out.distance);
  out.segments = DescribeSegments(out.labels);
  out.status = {};
  out.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace stevedore
