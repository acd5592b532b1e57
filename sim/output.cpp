#include "sim/output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "vision/io/png.hpp"
#include "vision/io/scan_io.hpp"
#include "vision/pictures.hpp"

namespace stevedore::sim {

std::vector<size_t> ValidIndices(const Scan& scan) {
  std::vector<size_t> out;
  out.reserve(scan.size());
  for (size_t i = 0; i < scan.size(); ++i)
    if (scan.IsValid(i)) out.push_back(i);
  return out;
}

std::vector<size_t> ShuffledValidIndices(const Scan& scan, uint64_t seed) {
  std::vector<size_t> out = ValidIndices(scan);
  std::mt19937_64 rng(seed);
  std::shuffle(out.begin(), out.end(), rng);
  return out;
}

Scan Unorganise(const Scan& scan, const std::vector<size_t>& keep) {
  Scan out = Scan::Unorganised(keep.size());
  out.frame_id = scan.frame_id;
  if (scan.HasIntensity()) out.intensity.resize(keep.size());
  if (scan.HasRgb()) out.rgb.resize(keep.size());
  for (size_t k = 0; k < keep.size(); ++k) {
    (*out.points)[k] = (*scan.points)[keep[k]];
    if (scan.HasIntensity()) out.intensity[k] = scan.intensity[keep[k]];
    if (scan.HasRgb()) out.rgb[k] = scan.rgb[keep[k]];
  }
  out.points->is_dense = true;
  return out;
}

namespace {

cv::Vec3b LabelColour(uint32_t label) {
  uint32_t h = label * 2654435761u;
  return {static_cast<uint8_t>(60 + (h & 0xBF)), static_cast<uint8_t>(60 + ((h >> 8) & 0xBF)),
          static_cast<uint8_t>(60 + ((h >> 16) & 0xBF))};
}

Status WritePictures(const SimResult& result, const std::string& dir) {
  const Scan& scan = result.scan;
  const int rows = scan.rows(), cols = scan.cols();
  cv::Mat range(rows, cols, CV_32F, cv::Scalar(0));
  cv::Mat intensity(rows, cols, CV_8U, cv::Scalar(0));
  cv::Mat truth(rows, cols, CV_8UC3, cv::Scalar(0, 0, 0));
  // Range of every valid cell, and its span for the colour map.
  cv::Mat1f dist(rows, cols, 0.0f);
  float lo = 1e9f, hi = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(r) * cols + c;
      if (!scan.IsValid(i)) continue;
      const float d = (*scan.points)[i].getVector3fMap().norm();
      dist(r, c) = d;
      lo = std::min(lo, d), hi = std::max(hi, d);
    }
  // RSSI scaled linearly so that the 99th percentile is white.
  float rssi_white = 1.0f;
  if (scan.HasIntensity()) {
    std::vector<float> v;
    for (size_t i = 0; i < scan.size(); i += 7)
      if (scan.IsValid(i)) v.push_back(scan.intensity[i]);
    if (!v.empty()) {
      auto nth = v.begin() + static_cast<std::ptrdiff_t>(v.size() * 99 / 100);
      std::nth_element(v.begin(), nth, v.end());
      rssi_white = std::max(1.0f, *nth);
    }
  }
  const int flip = cols - 1;  // beam 0 is the sensor's right edge: mirror so left is left
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(r) * cols + c;
      if (!scan.IsValid(i)) continue;
      const float d = dist(r, c);
      range.at<float>(r, flip - c) = 1.0f + 254.0f * (hi - d) / std::max(1e-6f, hi - lo);
      const float rssi = scan.HasIntensity() ? scan.intensity[i] : 0.0f;
      intensity.at<uint8_t>(r, flip - c) =
          static_cast<uint8_t>(std::clamp(255.0f * rssi / rssi_white, 0.0f, 255.0f));
      const uint32_t inst = result.truth.instance_label[i];
      truth.at<cv::Vec3b>(r, flip - c) = inst                          ? LabelColour(inst)
                                         : result.truth.plane_label[i] ? cv::Vec3b(70, 70, 70)
                                                                       : cv::Vec3b(255, 255, 255);
    }
  cv::Mat range8, range_colour;
  range.convertTo(range8, CV_8U);
  cv::applyColorMap(range8, range_colour, cv::COLORMAP_TURBO);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (range8.at<uint8_t>(r, c) == 0) range_colour.at<cv::Vec3b>(r, c) = {0, 0, 0};
  // Index 255 is the nearest range, 1 the farthest (0: no return, black).
  const ColourScale scale{cv::COLORMAP_TURBO, hi, lo, "range [m]"};
  if (Status s = WritePng(WithColourBar(range_colour, scale), dir + "/range.png"); !s.ok())
    return s;
  if (Status s = WritePng(intensity, dir + "/intensity.png"); !s.ok()) return s;
  return WritePng(truth, dir + "/truth.png");
}

}  // namespace

Status WriteSimulation(const SimResult& result, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return NotFound(dir + ": cannot create directory: " + ec.message());
  PlyWriteOptions organised;
  organised.organised = true;
  if (Status s = WritePly(result.scan, dir + "/scan.ply", organised); !s.ok()) return s;
  const std::vector<size_t> keep = ValidIndices(result.scan);
  PlyWriteOptions flat;
  flat.organised = false;
  if (Status s = WritePly(Unorganise(result.scan, keep), dir + "/scan_unorganised.ply", flat);
      !s.ok())
    return s;
  std::vector<uint32_t> instance(keep.size()), plane(keep.size());
  for (size_t k = 0; k < keep.size(); ++k) {
    instance[k] = result.truth.instance_label[keep[k]];
    plane[k] = result.truth.plane_label[keep[k]];
  }
  if (Status s = WriteLabels(instance, dir + "/labels_instance.bin"); !s.ok()) return s;
  if (Status s = WriteLabels(plane, dir + "/labels_plane.bin"); !s.ok()) return s;
  {
    const std::string path = dir + "/ground_truth.json";
    std::ofstream out(path + ".tmp", std::ios::binary);
    out << GroundTruthToJson(result.truth, "labels_instance.bin", "labels_plane.bin");
    out.close();
    if (!out) return DataLoss(path + ": write failed");
    std::filesystem::rename(path + ".tmp", path, ec);
    if (ec) return DataLoss(path + ": " + ec.message());
  }
  return WritePictures(result, dir);
}

std::string Summary(const SimResult& result) {
  const GroundTruth& t = result.truth;
  int boxes = 0, visible = 0, mostly = 0, sacks = 0, behind = 0;
  for (const BoxTruth& b : t.boxes) {
    if (b.kind == "sack") {
      ++sacks;
      continue;
    }
    ++boxes;
    if (b.visible_fraction > 0) ++visible;
    if (b.visible_fraction >= 0.5) {
      ++mostly;
      if (b.layer > 0) ++behind;
    }
  }
  const size_t valid = result.scan.CountValid();
  std::ostringstream o;
  o << "scene " << t.scene << " (seed " << t.seed << ")\n";
  o << "  scan      " << result.scan.rows() << " profiles x " << result.scan.cols() << " beams, "
    << valid << " valid points of " << result.scan.size() << "\n";
  o << "  cartons   " << boxes << " in the scene, " << visible << " seen at all, " << mostly
    << " with >= 50% of the front face visible (" << behind << " of them behind unloaded rows)\n";
  if (sacks) o << "  sacks     " << sacks << "\n";
  char buf[128];
  std::snprintf(buf, sizeof buf, "  timing    cast %.0f ms, ground truth %.0f ms\n", result.cast_ms,
                result.truth_ms);
  o << buf;
  return o.str();
}

}  // namespace stevedore::sim
