// `stevedore segment` as a user runs it: the method list, one-line errors with exit code 2,
// ground truth from a PCD label field and the files --out writes.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/support/cli_runner.hpp"
#include "tests/vision/segmenters_synthetic.hpp"
#include "vision/io/scan_io.hpp"
#include "vision/segmenters/registry.hpp"

namespace stevedore {
namespace {

using testing::CliRun;

CliRun Segment(const std::string& args) { return testing::RunStevedore("segment " + args); }

int Lines(const std::string& s) { return testing::CountLines(s); }

class SegmentCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::filesystem::temp_directory_path() / "stevedore_segment_cli_test";
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    auto scene = testing::MakeSyntheticScene(60, 80);
    scene.scan.label = scene.truth;
    ASSERT_TRUE(WritePcd(scene.scan, (dir_ / "scene.pcd").string()).ok());
    points_ = scene.scan.size();
  }
  static std::filesystem::path dir_;
  static size_t points_;
};
std::filesystem::path SegmentCli::dir_;
size_t SegmentCli::points_ = 0;

TEST_F(SegmentCli, ListShowsEveryMethodWithParametersAndDefaults) {
  const CliRun r = Segment("--list");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const auto& m : ListSegmenters()) {
    EXPECT_NE(r.out.find(m.name), std::string::npos) << m.name;
    for (const auto& p : m.params) EXPECT_NE(r.out.find(p.name), std::string::npos) << p.name;
  }
  // Unit and source have their own columns.
  EXPECT_NE(r.out.find("distance_threshold         double m      default 0.03 "), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("source [Paper001] sec. 3.1"), std::string::npos) << r.out;
}

TEST_F(SegmentCli, BadParameterIsOneLineAndExitTwo) {
  const std::string scan = (dir_ / "scene.pcd").string();
  CliRun r = Segment("--method ransac " + scan + " --param distance_threshold=-1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.out, "stevedore segment: ransac.distance_threshold = -1, must be > 0\n");
  r = Segment("--method ransac " + scan + " --param nope=1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.out), 1) << r.out;
  r = Segment("--method ransac " + scan + " --param distance_threshold");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.out), 1) << r.out;
  r = Segment("--method no_such_method " + scan);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.out), 1) << r.out;
  r = Segment(scan);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.out), 1) << r.out;
  r = Segment("--method ransac " + (dir_ / "missing.pcd").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.out), 1) << r.out;
}

TEST_F(SegmentCli, ColourMethodOnColourlessScanIsOneLine) {
  const CliRun r = Segment("--method graph_segmentation " +
                           testing::RealDataFile("table_scene_lms400_downsampled.pcd"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.out), 1) << r.out;
  EXPECT_NE(r.out.find("needs colour"), std::string::npos) << r.out;
}

TEST_F(SegmentCli, MetricsFromThePcdLabelFieldAndOutputFiles) {
  const std::string scan = (dir_ / "scene.pcd").string();
  const auto out = dir_ / "out";
  const CliRun r = Segment("--method grg " + scan + " --gt " + scan + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("point-wise accuracy"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Table II"), std::string::npos) << r.out;
  ASSERT_TRUE(std::filesystem::exists(out / "labels.bin"));
  EXPECT_EQ(std::filesystem::file_size(out / "labels.bin"), 4 * points_);
  EXPECT_TRUE(std::filesystem::exists(out / "segments.ply"));
  EXPECT_TRUE(std::filesystem::exists(out / "segments.png"));
  std::ifstream in(out / "segments.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["method"], "grg");
  EXPECT_EQ(j["num_points"], points_);
  ASSERT_FALSE(j["segments"].empty());
  EXPECT_EQ(j["segments"][0]["label"], 1);
  EXPECT_EQ(j["segments"][0]["normal"].size(), 3u);
  EXPECT_TRUE(j["segments"][0].contains("hull"));
  EXPECT_TRUE(j["timing_ms"].contains("total"));
}

}  // namespace
}  // namespace stevedore
