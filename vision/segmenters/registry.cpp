#include "vision/segmenters/registry.hpp"

#include <algorithm>

#include "vision/segmenters/entries.hpp"

namespace stevedore {

namespace {

const std::vector<segmenters::Entry>& Entries() {
  static const std::vector<segmenters::Entry> entries = [] {
    std::vector<segmenters::Entry> e = {
        segmenters::RansacEntry(),
        segmenters::RegionGrowingEntry(),
        segmenters::ConditionalEuclideanEntry(),
        segmenters::DifferenceOfNormalsEntry(),
        segmenters::SupervoxelEntry(),
        segmenters::ColorRegionGrowingEntry(),
        segmenters::GrgEntry(),
        segmenters::GraphSegmentationEntry(),
        segmenters::SegmentGrowingEntry(),
    };
    std::sort(e.begin(), e.end(),
              [](const auto& a, const auto& b) { return a.info.number < b.info.number; });
    return e;
  }();
  return entries;
}

const segmenters::Entry* Find(const std::string& name) {
  for (const auto& e : Entries())
    if (e.info.name == name) return &e;
  return nullptr;
}

Status UnknownMethod(const std::string& name) {
  std::string known;
  for (const auto& e : Entries()) known += (known.empty() ? "" : ", ") + e.info.name;
  return NotFound("unknown segmenter '" + name + "' (known: " + known + ")");
}

}  // namespace

const std::vector<SegmenterInfo>& ListSegmenters() {
  static const std::vector<SegmenterInfo> list = [] {
    std::vector<SegmenterInfo> out;
    for (const auto& e : Entries()) out.push_back(e.info);
    return out;
  }();
  return list;
}

Expected<SegmenterInfo> FindSegmenter(const std::string& name) {
  const auto* e = Find(name);
  if (!e) return UnknownMethod(name);
  return e->info;
}

Status CheckSegmenterParams(const std::string& name, const ParamOverrides& overrides) {
  const auto* e = Find(name);
  if (!e) return UnknownMethod(name);
  return e->check(overrides);
}

PlaneSegmentation RunSegmenter(const std::string& name,
                               const Scan& scan,
                               const ParamOverrides& overrides) {
  const auto* e = Find(name);
  if (!e) {
    PlaneSegmentation r;
    r.method = name;
    r.status = UnknownMethod(name);
    return r;
  }
  return e->run(scan, overrides);
}

Expected<std::pair<std::string, std::string>> ParseOverride(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    return InvalidArgument("parameter '" + text + "' is not of the form key=value");
  return std::make_pair(text.substr(0, eq), text.substr(eq + 1));
}

}  // namespace stevedore
