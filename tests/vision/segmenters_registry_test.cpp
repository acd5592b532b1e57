#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <set>
#include <string>

#include "tests/field_count.hpp"
#include "vision/segmenters/color_region_growing.hpp"
#include "vision/segmenters/conditional_euclidean.hpp"
#include "vision/segmenters/difference_of_normals.hpp"
#include "vision/segmenters/graph_segmentation.hpp"
#include "vision/segmenters/grg.hpp"
#include "vision/segmenters/ransac.hpp"
#include "vision/segmenters/region_growing.hpp"
#include "vision/segmenters/registry.hpp"
#include "vision/segmenters/segment_growing.hpp"
#include "vision/segmenters/supervoxel.hpp"

namespace stevedore {
namespace {

TEST(SegmenterRegistry, ListsMethodsInOrderWithDescribedParams) {
  const auto& list = ListSegmenters();
  ASSERT_GE(list.size(), 4u);
  std::set<std::string> names;
  int last = 0;
  for (const auto& m : list) {
    EXPECT_TRUE(names.insert(m.name).second) << "duplicate " << m.name;
    EXPECT_GT(m.number, last) << m.name;
    last = m.number;
    EXPECT_FALSE(m.summary.empty()) << m.name;
    EXPECT_FALSE(m.source.empty()) << m.name;
    EXPECT_FALSE(m.params.empty()) << m.name;
    for (const auto& p : m.params) {
      EXPECT_FALSE(p.name.empty());
      EXPECT_TRUE(p.type == "double" || p.type == "int" || p.type == "bool") << p.type;
      EXPECT_FALSE(p.default_value.empty()) << m.name << "." << p.name;
      EXPECT_FALSE(p.range.empty()) << m.name << "." << p.name;
      EXPECT_FALSE(p.description.empty()) << m.name << "." << p.name;
      EXPECT_FALSE(p.source.empty()) << m.name << "." << p.name;
    }
  }
  for (const char* n : {"ransac", "region_growing", "graph_segmentation", "segment_growing"})
    EXPECT_TRUE(names.count(n)) << n;
}

template <typename P>
size_t Members(const ParamTable<P>& table) {
  std::set<std::string> out;
  for (const ParamRow<P>& r : table) out.insert(r.member);
  return out.size();
}

// A field added to a Params struct without a row makes FieldCount exceed the rows.
TEST(SegmenterRegistry, EveryFieldHasARow) {
  using testing::FieldCount;
  EXPECT_EQ(Members(RansacParamTable()), FieldCount<RansacParams>());
  EXPECT_EQ(Members(RegionGrowingParamTable()), FieldCount<RegionGrowingParams>());
  EXPECT_EQ(Members(ConditionalEuclideanParamTable()), FieldCount<ConditionalEuclideanParams>());
  EXPECT_EQ(Members(DifferenceOfNormalsParamTable()), FieldCount<DifferenceOfNormalsParams>());
  EXPECT_EQ(Members(SupervoxelParamTable()), FieldCount<SupervoxelParams>());
  EXPECT_EQ(Members(ColorRegionGrowingParamTable()), FieldCount<ColorRegionGrowingParams>());
  EXPECT_EQ(Members(GrgParamTable()), FieldCount<GrgParams>());
  EXPECT_EQ(Members(GraphSegmentationParamTable()), FieldCount<GraphSegmentationParams>());
  EXPECT_EQ(Members(SegmentGrowingParamTable()), FieldCount<SegmentGrowingParams>());
}

TEST(SegmenterRegistry, DefaultsValidateAndRoundTripAsText) {
  EXPECT_TRUE(RansacParams{}.Validate().ok());
  EXPECT_TRUE(RegionGrowingParams{}.Validate().ok());
  EXPECT_TRUE(GraphSegmentationParams{}.Validate().ok());
  EXPECT_TRUE(SegmentGrowingParams{}.Validate().ok());
  for (const auto& m : ListSegmenters()) {
    EXPECT_TRUE(CheckSegmenterParams(m.name, {}).ok()) << m.name;
    ParamOverrides all;
    for (const auto& p : m.params) all.emplace_back(p.name, p.default_value);
    const Status s = CheckSegmenterParams(m.name, all);
    EXPECT_TRUE(s.ok()) << m.name << ": " << s.ToString();
  }
}

TEST(SegmenterRegistry, DefaultsFromTheTextMatchTheStructs) {
  // The registry reads defaults from Params{}; spot-check the papers' values made it through.
  auto value = [](const std::string& method, const std::string& param) {
    const auto info = FindSegmenter(method);
    for (const auto& p : info->params)
      if (p.name == param) return p.default_value;
    return std::string("?");
  };
  EXPECT_EQ(value("ransac", "distance_threshold"), "0.03");
  EXPECT_EQ(value("region_growing", "neighbours"), "30");
  EXPECT_EQ(value("region_growing", "smoothness_deg"), "3");
  EXPECT_EQ(value("region_growing", "curvature_threshold"), "1");
  EXPECT_EQ(value("graph_segmentation", "k_rgb"), "9000");
  EXPECT_EQ(value("graph_segmentation", "k_norm"), "10");
  EXPECT_EQ(value("graph_segmentation", "edge_cut_m"), "0.25");
  EXPECT_EQ(value("graph_segmentation", "min_size"), "100");
  EXPECT_EQ(value("segment_growing", "znormal_threshold"), "0.9");
  EXPECT_EQ(value("segment_growing", "neighbours"), "30");
}

TEST(SegmenterRegistry, OutOfRangeNamesFieldValueAndBound) {
  const Status s = CheckSegmenterParams("ransac", {{"distance_threshold", "-1"}});
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_EQ(s.message(), "ransac.distance_threshold = -1, must be > 0");
  RegionGrowingParams rg;
  rg.smoothness_deg = 120;
  EXPECT_EQ(rg.Validate().message(), "region_growing.smoothness_deg = 120, must be in (0, 90]");
  rg = {};
  rg.max_segment_size = 10;
  EXPECT_NE(rg.Validate().message().find("region_growing.max_segment_size = 10"),
            std::string::npos);
}

TEST(SegmenterRegistry, EveryBoundedParamRejectsAValueOutsideItsRange) {
  for (const auto& m : ListSegmenters()) {
    for (const auto& p : m.params) {
      if (p.type == "bool") continue;
      // Range text is "[lo, hi]" / "(lo, hi)"; pick a value just below lo or above hi.
      const auto comma = p.range.find(',');
      const std::string lo = p.range.substr(1, comma - 1);
      const std::string hi = p.range.substr(comma + 2, p.range.size() - comma - 3);
      std::string bad;
      if (lo != "-inf")
        bad = p.type == "int" ? std::to_string(std::stoll(lo) - 1)
                              : std::to_string(std::strtod(lo.c_str(), nullptr) - 1.0);
      else if (hi != "inf")
        bad = p.type == "int" ? std::to_string(std::stoll(hi) + 1)
                              : std::to_string(std::strtod(hi.c_str(), nullptr) + 1.0);
      else
        continue;
      const Status s = CheckSegmenterParams(m.name, {{p.name, bad}});
      EXPECT_EQ(s.code(), StatusCode::kOutOfRange) << m.name << "." << p.name << " = " << bad;
      EXPECT_EQ(s.message().rfind(m.name + "." + p.name + " = ", 0), 0u) << s.message();
    }
  }
}

TEST(SegmenterRegistry, UnknownAndMalformed) {
  EXPECT_EQ(FindSegmenter("nope").status().code(), StatusCode::kNotFound);
  EXPECT_NE(FindSegmenter("nope").status().message().find("region_growing"), std::string::npos);
  const Status unknown_key = CheckSegmenterParams("ransac", {{"distance", "0.1"}});
  EXPECT_EQ(unknown_key.code(), StatusCode::kNotFound);
  EXPECT_NE(unknown_key.message().find("distance_threshold"), std::string::npos);
  EXPECT_EQ(CheckSegmenterParams("ransac", {{"distance_threshold", "abc"}}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(CheckSegmenterParams("ransac", {{"max_iterations", "1.5"}}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(CheckSegmenterParams("ransac", {{"refit", "maybe"}}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_TRUE(CheckSegmenterParams("ransac", {{"refit", "false"}}).ok());
  const PlaneSegmentation r = RunSegmenter("nope", Scan{});
  EXPECT_EQ(r.status.code(), StatusCode::kNotFound);
  const PlaneSegmentation bad = RunSegmenter("ransac", Scan{}, {{"distance_threshold", "0"}});
  EXPECT_EQ(bad.status.code(), StatusCode::kOutOfRange);
  EXPECT_TRUE(bad.labels.empty());
}

TEST(SegmenterRegistry, ParseOverride) {
  auto kv = ParseOverride("a=1");
  ASSERT_TRUE(kv.ok());
  EXPECT_EQ(kv->first, "a");
  EXPECT_EQ(kv->second, "1");
  EXPECT_TRUE(ParseOverride("a=").ok());
  EXPECT_FALSE(ParseOverride("a").ok());
  EXPECT_FALSE(ParseOverride("=1").ok());
}

TEST(SegmenterRegistry, DefaultResultSaysNotRun) {
  const PlaneSegmentation r;
  EXPECT_FALSE(r.status.ok());
  EXPECT_TRUE(r.labels.empty());
  EXPECT_EQ(r.StageMs("total"), 0.0);
}

}  // namespace
}  // namespace stevedore
