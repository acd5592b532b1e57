#include "vision/pictures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/imgproc.hpp>

namespace stevedore {

cv::Vec3b LabelColour(uint32_t label) {
  if (label == 0) return {110, 110, 110};
  uint32_t h = label * 2654435761u;
  h ^= h >> 15;
  return {static_cast<uint8_t>(64 + (h & 0xBF)), static_cast<uint8_t>(64 + ((h >> 8) & 0xBF)),
          static_cast<uint8_t>(64 + ((h >> 16) & 0xBF))};
}

cv::Vec3b PickStateColour(PickState state) {
  switch (state) {
    case PickState::kNext:
      return {0, 220, 0};  // green
    case PickState::kLater:
      return {255, 170, 0};  // azure
    case PickState::kBlocked:
      return {0, 160, 255};  // orange
    case PickState::kRejected:
      return {40, 40, 230};  // red
  }
  return {255, 255, 255};
}

namespace {

// One font for every label: readable at the detection images' 2-4 mm pixels.
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.5;
constexpr int kFontThickness = 1;
constexpr int kPad = 6;  // [px] around text and swatches
const cv::Scalar kText(235, 235, 235);
const cv::Scalar kPanel(30, 30, 30);

cv::Size TextSize(const std::string& text) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, kFontScale, kFontThickness, &baseline);
}

void PutText(cv::Mat3b& image, const std::string& text, cv::Point bottom_left) {
  cv::putText(image, text, bottom_left, kFont, kFontScale, kText, kFontThickness, cv::LINE_AA);
}

/// `image` on a panel-coloured canvas at least `width` wide, `top` and `bottom` rows added.
cv::Mat3b Extend(const cv::Mat3b& image, int width, int top, int bottom) {
  cv::Mat3b out(image.rows + top + bottom, std::max(width, image.cols),
                cv::Vec3b(kPanel[0], kPanel[1], kPanel[2]));
  image.copyTo(out(cv::Rect(0, top, image.cols, image.rows)));
  return out;
}

cv::Mat Colourise(const cv::Mat1i& labels) {
  cv::Mat3b out(labels.size(), cv::Vec3b(0, 0, 0));
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (labels(r, c) > 0) out(r, c) = LabelColour(static_cast<uint32_t>(labels(r, c)));
  return out;
}

/// The final regions: each box's in the colour of its id (labels.ply's), rejected ones dark red.
cv::Mat3b FinalRegions(const Detection& det) {
  std::map<int, cv::Vec3b> colour;
  for (const RejectedCandidate& r : det.rejected) colour[r.image_label] = {30, 30, 120};
  for (const DetectedBox& b : det.boxes)
    colour[b.image_label] = LabelColour(static_cast<uint32_t>(b.id));
  cv::Mat3b out(det.regions.size(), cv::Vec3b(0, 0, 0));
  for (int r = 0; r < det.regions.rows; ++r)
    for (int c = 0; c < det.regions.cols; ++c)
      if (auto it = colour.find(det.regions(r, c)); it != colour.end()) out(r, c) = it->second;
  return out;
}

/// The scan's intensity at each pixel of the z-normal image: the brightest front point there,
/// scaled so that the 99th percentile of the pixels is white; the z-normal where the scan has
/// no intensity or the index does not match it.
cv::Mat3b IntensityBackground(const Scan& input, const Detection& det, const cv::Mat1b& z8) {
  // After a regrid the image indexes the grid, which DetectBoxes does not keep (it releases
  // det.regrid.scan): the z-normal is shown then, as for a scan without intensity.
  const Scan& scan = input;
  const ZNormalImage& img = det.image;
  cv::Mat3b out;
  if (det.regrid.applied || !scan.HasIntensity() ||
      !img.IndexesScan(scan.size(), z8.rows, z8.cols)) {
    cv::cvtColor(z8, out, cv::COLOR_GRAY2BGR);
    return out;
  }
  cv::Mat1f peak(z8.size(), 0.0f);
  std::vector<float> values;
  for (int p = 0; p < z8.rows * z8.cols; ++p) {
    float best = 0;
    for (uint32_t k = img.pixel_offsets[p]; k < img.pixel_offsets[p + 1]; ++k) {
      const uint32_t i = img.pixel_points[k];
      if (img.point_front[i]) best = std::max(best, scan.intensity[i]);
    }
    peak(p / z8.cols, p % z8.cols) = best;
    if (best > 0) values.push_back(best);
  }
  float white = 1.0f;
  if (!values.empty()) {
    auto nth = values.begin() + static_cast<std::ptrdiff_t>(values.size() * 99 / 100);
    std::nth_element(values.begin(), nth, values.end());
    white = std::max(1e-6f, *nth);
  }
  // Pixels between the scan lines take their brightest neighbour within the laser footprint's
  // 5 px (ProjectionParams::footprint_px), as the z-normal image is painted.
  cv::Mat1f filled;
  cv::dilate(peak, filled, cv::Mat::ones(5, 5, CV_8U));
  filled.copyTo(peak, (peak == 0) & (det.image.znormal > 0));
  cv::Mat1b grey;
  peak.convertTo(grey, CV_8U, 255.0 / white);
  cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
  return out;
}

void DrawRect(cv::Mat3b& image, const cv::RotatedRect& rect, cv::Vec3b colour, int thickness) {
  cv::Point2f corners[4];
  rect.points(corners);
  for (int k = 0; k < 4; ++k)
    cv::line(image, corners[k], corners[(k + 1) % 4], cv::Scalar(colour), thickness, cv::LINE_AA);
}

/// `text` centred on `at`, in white on a dark outline so that it reads on any background.
void PutCentred(cv::Mat3b& image, const std::string& text, cv::Point2f at) {
  const cv::Size s = TextSize(text);
  const cv::Point origin(static_cast<int>(at.x) - s.width / 2,
                         static_cast<int>(at.y) + s.height / 2);
  cv::putText(image, text, origin, kFont, kFontScale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(image, text, origin, kFont, kFontScale, cv::Scalar(255, 255, 255), kFontThickness,
              cv::LINE_AA);
}

cv::Mat3b BoxesPicture(const Scan& scan,
                       const Detection& det,
                       const cv::Mat1b& z8,
                       const std::string& frame_name) {
  cv::Mat3b boxes = IntensityBackground(scan, det, z8);
  int later = 0, blocked = 0;
  for (const RejectedCandidate& r : det.rejected)
    for (const ImageSegment& s : det.post.segments)
      if (s.label == r.image_label)
        DrawRect(boxes, s.rotated, PickStateColour(PickState::kRejected), 1);
  for (const DetectedBox& b : det.boxes) {
    const PickState state = b.pick_rank == 1  ? PickState::kNext
                            : b.pick_rank > 1 ? PickState::kLater
                                              : PickState::kBlocked;
    later += state == PickState::kLater;
    blocked += state == PickState::kBlocked;
    DrawRect(boxes, b.rect_px, PickStateColour(state), state == PickState::kNext ? 3 : 2);
    if (b.pick_rank > 0) PutCentred(boxes, std::to_string(b.pick_rank), b.rect_px.center);
  }
  char title[512];
  std::snprintf(title, sizeof title, "%s: %zu boxes, %zu picks, %d blocked, %zu rejected",
                frame_name.c_str(), det.boxes.size(), det.picks.size(), blocked,
                det.rejected.size());
  const std::string view = "pile frame as the sensor sees it; numbers: pick order";
  cv::Mat3b out = WithTitle(WithTitle(WithScaleBar(boxes, det.image.pixel_size_m), view), title);
  return WithLegend(
      out, {{PickStateColour(PickState::kNext), "next pick (1)"},
            {PickStateColour(PickState::kLater), "later picks (" + std::to_string(later) + ")"},
            {PickStateColour(PickState::kBlocked),
             "blocked, not offered (" + std::to_string(blocked) + ")"},
            {PickStateColour(PickState::kRejected),
             "rejected, no box (" + std::to_string(det.rejected.size()) + ")"}});
}

}  // namespace

cv::Mat3b WithTitle(const cv::Mat3b& image, const std::string& title) {
  const cv::Size s = TextSize(title);
  const int strip = s.height + 2 * kPad;
  cv::Mat3b out = Extend(image, s.width + 2 * kPad, strip, 0);
  PutText(out, title, {kPad, kPad + s.height});
  return out;
}

cv::Mat3b WithLegend(const cv::Mat3b& image,
                     const std::vector<std::pair<cv::Vec3b, std::string>>& entries) {
  const int swatch = TextSize("Ag").height + 4;
  int width = kPad;
  for (const auto& [colour, text] : entries)
    width += swatch + kPad + TextSize(text).width + 3 * kPad;
  const int strip = swatch + 2 * kPad;
  cv::Mat3b out = Extend(image, width, 0, strip);
  int x = kPad;
  const int y = image.rows + kPad;
  for (const auto& [colour, text] : entries) {
    out(cv::Rect(x, y, swatch, swatch)).setTo(colour);
    x += swatch + kPad;
    PutText(out, text, {x, y + swatch - 3});
    x += TextSize(text).width + 3 * kPad;
  }
  return out;
}

cv::Mat3b WithScaleBar(const cv::Mat3b& image, double pixel_size_m) {
  if (!(pixel_size_m > 0) || image.cols < 8) return image.clone();
  // The largest 1-2-5 length up to a fifth of the width.
  const double target = image.cols * pixel_size_m / 5;
  const double decade = std::pow(10.0, std::floor(std::log10(target)));
  double length = decade;
  for (double step : {2.0, 5.0})
    if (decade * step <= target) length = decade * step;
  const int px = static_cast<int>(std::lround(length / pixel_size_m));
  char text[32];
  std::snprintf(text, sizeof text, length < 1 ? "%.0f mm" : "%.0f m",
                length < 1 ? length * 1000 : length);
  const cv::Size s = TextSize(text);
  cv::Mat3b out = Extend(image, px + s.width + 3 * kPad, 0, s.height + 2 * kPad);
  const int y = image.rows + kPad + s.height;
  cv::rectangle(out, cv::Rect(kPad, y - 5, px, 5), cv::Scalar(255, 255, 255), cv::FILLED);
  PutText(out, text, {kPad + px + kPad, y});
  return out;
}

cv::Mat3b WithColourBar(const cv::Mat3b& image, const ColourScale& scale) {
  const cv::Size label = TextSize(scale.label);
  const int top = label.height + 3 * kPad, bottom = kPad + label.height / 2;
  const int bar_w = 16, bar_h = std::max(2, image.rows - top - bottom);
  // Ticks: five values, written to the precision their spacing needs.
  const double step = std::abs(scale.value_at_255 - scale.value_at_1) / 4;
  const int digits =
      step > 0 ? std::clamp(static_cast<int>(std::ceil(-std::log10(step))), 0, 4) : 2;
  std::vector<std::string> ticks;
  int tick_w = 0;
  for (int k = 0; k < 5; ++k) {
    char text[32];
    std::snprintf(text, sizeof text, "%.*f", digits,
                  scale.value_at_255 + (scale.value_at_1 - scale.value_at_255) * k / 4.0);
    ticks.push_back(text);
    tick_w = std::max(tick_w, TextSize(text).width);
  }
  const int panel_w = std::max(label.width, bar_w + kPad + tick_w) + 2 * kPad;
  cv::Mat3b out(std::max(image.rows, top + bar_h + bottom), image.cols + panel_w,
                cv::Vec3b(kPanel[0], kPanel[1], kPanel[2]));
  image.copyTo(out(cv::Rect(0, 0, image.cols, image.rows)));
  const int x0 = image.cols + kPad;
  PutText(out, scale.label, {x0, kPad + label.height});
  cv::Mat1b index(bar_h, 1);
  for (int r = 0; r < bar_h; ++r)
    index(r, 0) = static_cast<uint8_t>(255 - std::lround(254.0 * r / std::max(1, bar_h - 1)));
  cv::Mat3b colours;
  cv::applyColorMap(index, colours, scale.colormap);
  for (int c = 0; c < bar_w; ++c) colours.copyTo(out(cv::Rect(x0 + c, top, 1, bar_h)));
  for (int k = 0; k < 5; ++k) {
    const int y = top + (bar_h - 1) * k / 4;
    cv::line(out, {x0 + bar_w, y}, {x0 + bar_w + 3, y}, kText);
    PutText(out, ticks[k], {x0 + bar_w + kPad, y + TextSize(ticks[k]).height / 2});
  }
  return out;
}

std::vector<std::pair<std::string, cv::Mat>> RenderDetectionImages(const Scan& scan,
                                                                   const Detection& det,
                                                                   const std::string& frame_name) {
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
  if (!det.regions.empty()) out.emplace_back("regions", FinalRegions(det));
  out.emplace_back("boxes", BoxesPicture(scan, det, z8, frame_name));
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
