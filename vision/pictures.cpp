#include "vision/pictures.hpp"

#include <algorithm>
#include <opencv2/imgproc.hpp>

namespace stevedore {

cv::Vec3b LabelColour(uint32_t label) {
  if (label == 0) return {110, 110, 110};
  uint32_t h = label * 2654435761u;
  h ^= h >> 15;
  return {static_cast<uint8_t>(64 + (h & 0xBF)), static_cast<uint8_t>(64 + ((h >> 8) & 0xBF)),
          static_cast<uint8_t>(64 + ((h >> 16) & 0xBF))};
}

namespace {

cv::Mat Colourise(const cv::Mat1i& labels) {
  cv::Mat3b out(labels.size(), cv::Vec3b(0, 0, 0));
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (labels(r, c) > 0) out(r, c) = LabelColour(static_cast<uint32_t>(labels(r, c)));
  return out;
}

}  // namespace

std::vector<std::pair<std::string, cv::Mat>> RenderDetectionImages(const Detection& det) {
  std::vector<std::pair<std::string, cv::Mat>> out;
  if (det.image.znormal.empty()) return out;
  cv::Mat1b z8;
  det.image.znormal.convertTo(z8, CV_8U, 255.0);
  out.emplace_back("znormal", z8);
  if (!det.image.edges.empty()) out.emplace_back("edges", det.image.edges);
  if (!det.watershed.binary.empty()) out.emplace_back("binary", det.watershed.binary);
  if (!det.watershed.distance.empty()) {
    cv::Mat d8;
    double mx = 0;
    cv::minMaxLoc(det.watershed.distance, nullptr, &mx);
    det.watershed.distance.convertTo(d8, CV_8U, mx > 0 ? 255.0 / mx : 1.0);
    out.emplace_back("distance", d8);
  }
  if (!det.watershed.markers.empty()) out.emplace_back("markers", Colourise(det.watershed.markers));
  if (!det.watershed.labels.empty()) out.emplace_back("watershed", Colourise(det.watershed.labels));
  if (!det.post.labels.empty()) out.emplace_back("regions", Colourise(det.post.labels));
  cv::Mat3b boxes;
  cv::cvtColor(z8, boxes, cv::COLOR_GRAY2BGR);
  const double scale = std::max(0.6, z8.cols / 1500.0);
  for (const DetectedBox& b : det.boxes) {
    cv::Point2f corners[4];
    b.rect_px.points(corners);
    for (int k = 0; k < 4; ++k)
      cv::line(boxes, corners[k], corners[(k + 1) % 4], cv::Scalar(0, 200, 0), 2);
    cv::putText(boxes, std::to_string(b.id), b.rect_px.center - cv::Point2f(10, -10),
                cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 255), 2);
  }
  for (const RejectedCandidate& r : det.rejected) {
    for (const ImageSegment& s : det.post.segments) {
      if (s.label != r.image_label) continue;
      cv::Point2f corners[4];
      s.rotated.points(corners);
      for (int k = 0; k < 4; ++k)
        cv::line(boxes, corners[k], corners[(k + 1) % 4], cv::Scalar(0, 0, 255), 1);
    }
  }
  out.emplace_back("boxes", boxes);
  return out;
}

Scan ColourByLabels(const Scan& scan, const std::vector<uint32_t>& labels) {
  size_t n = 0;
  for (size_t i = 0; i < scan.size(); ++i) n += scan.IsValid(i) ? 1 : 0;
  Scan out = Scan::Unorganised(n);
  out.rgb.resize(n);
  out.label.resize(n);
  size_t k = 0;
  for (size_t i = 0; i < scan.size(); ++i) {
    if (!scan.IsValid(i)) continue;
    (*out.points)[k] = (*scan.points)[i];
    const uint32_t l = i < labels.size() ? labels[i] : 0;
    const cv::Vec3b c = LabelColour(l);
    out.rgb[k] = {c[2], c[1], c[0]};
    out.label[k] = l;
    ++k;
  }
  out.points->is_dense = true;
  return out;
}

}  // namespace stevedore
