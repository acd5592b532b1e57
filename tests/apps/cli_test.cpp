// The stevedore binary as a user runs it: exit codes, one-line errors, reproducible output.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <sstream>
#include <string>

#include "tests/support/cli_runner.hpp"
#include "vision/pictures.hpp"

namespace {

using stevedore::testing::CliRun;

CliRun Stevedore(const std::string& args) { return stevedore::testing::RunStevedore(args); }

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

int Lines(const std::string& s) { return stevedore::testing::CountLines(s); }

TEST(Cli, NoCommandIsUsageError) {
  EXPECT_EQ(Stevedore("").exit_code, 2);
  const CliRun r = Stevedore("frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.out), 1) << r.out;
}

TEST(Cli, HelpAndVersion) {
  for (const char* args : {"help", "--help", "-h"}) {
    const CliRun r = Stevedore(args);
    EXPECT_EQ(r.exit_code, 0) << args << ": " << r.out;
    EXPECT_EQ(r.out.rfind("usage: stevedore <command>", 0), 0u) << args << ": " << r.out;
    for (const char* command : {"demo", "detect", "replay", "record-info", "help"})
      EXPECT_NE(r.out.find("\n  " + std::string(command) + " "), std::string::npos)
          << command << " missing from " << args << ": " << r.out;
  }
  // The version is CMake's project(VERSION), the one recordings and GetStatus carry.
  EXPECT_TRUE(std::regex_match(STEVEDORE_VERSION, std::regex(R"(\d+\.\d+\.\d+)")));
  for (const std::string& binary :
       {stevedore::testing::StevedoreBinary(), stevedore::testing::StevedoredBinary()}) {
    const CliRun r = stevedore::testing::RunProgram(binary, "--version");
    const std::string name = std::filesystem::path(binary).filename().string();
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.out;
    EXPECT_EQ(r.out, name + " " + STEVEDORE_VERSION + "\n");
  }
}

TEST(Cli, StevedoredHelpDescribesEveryFlag) {
  const CliRun r = stevedore::testing::RunProgram(stevedore::testing::StevedoredBinary(), "--help");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  // Every flag main() accepts, each on its own line with a description after it.
  for (const char* flag :
       {"--config", "--listen", "--modbus-listen", "--source", "--log-level", "--ready-file",
        "--print-default-config", "--parameters-markdown", "--version", "--help"}) {
    const std::regex line("(^|\n)  " + std::string(flag) + "( [A-Z:|a-z.]+)?  +[A-Za-z][^\n]+");
    EXPECT_TRUE(std::regex_search(r.out, line)) << flag << " not described in:\n" << r.out;
  }
  // A ready file that cannot be written is refused before the server starts: scripts that
  // wait for it would otherwise wait forever (timeout 20: a daemon that runs fails the test).
  namespace fs = std::filesystem;
  const fs::path base = fs::temp_directory_path() / "stevedore_cli_ready";
  fs::remove_all(base);
  fs::create_directories(base);
  std::ofstream(base / "a_file") << "x";
  const std::string ready = (base / "a_file" / "port").string();
  const CliRun refused =
      stevedore::testing::RunProgram("timeout 20 " + stevedore::testing::StevedoredBinary(),
                                     "--listen 127.0.0.1:0 --ready-file " + ready);
  EXPECT_EQ(refused.exit_code, 2) << refused.out;
  EXPECT_EQ(Lines(refused.out), 1) << refused.out;
  EXPECT_NE(refused.out.find("--ready-file " + ready), std::string::npos) << refused.out;
  fs::remove_all(base);
  const CliRun bad =
      stevedore::testing::RunProgram(stevedore::testing::StevedoredBinary(), "--bogus");
  EXPECT_EQ(bad.exit_code, 2) << bad.out;
  EXPECT_EQ(bad.out, "stevedored: unknown option --bogus (see --help)\n");
}

TEST(Cli, SegmentersRunInTheSiblingAndAMissingSiblingIsOneLine) {
  namespace fs = std::filesystem;
  // Through stevedore, the segmenter commands behave as they always did (the sibling
  // stevedore-segmenters runs them, apps/stevedore/segmenters_exec.hpp) ...
  const CliRun list = Stevedore("segment --list");
  ASSERT_EQ(list.exit_code, 0) << list.out;
  EXPECT_NE(list.out.find("region_growing"), std::string::npos) << list.out;
  const CliRun bad = Stevedore("eval --scene touching --method nope");
  EXPECT_EQ(bad.exit_code, 2) << bad.out;
  EXPECT_EQ(Lines(bad.out), 1) << bad.out;
  EXPECT_NE(bad.out.find("stevedore eval: unknown segmenter 'nope'"), std::string::npos) << bad.out;
  // ... and a stevedore without its sibling says so in one line, exit code 1, while every
  // other command still works.
  const fs::path dir = fs::temp_directory_path() / "stevedore_cli_alone";
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy_file(stevedore::testing::StevedoreBinary(), dir / "stevedore");
  const std::string alone = (dir / "stevedore").string();
  FILE* p = popen((alone + " segment --list 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = pclose(p);
  EXPECT_EQ(WEXITSTATUS(status), 1) << out;
  EXPECT_EQ(Lines(out), 1) << out;
  EXPECT_NE(out.find("stevedore segment: cannot run " + (dir / "stevedore-segmenters").string()),
            std::string::npos)
      << out;
  EXPECT_EQ(std::system((alone + " simulate --list > /dev/null").c_str()), 0);
  fs::remove_all(dir);
}

TEST(Cli, SimulateListsPresets) {
  const CliRun r = Stevedore("simulate --list");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* name :
       {"standard", "uniform_large", "uniform_medium", "uniform_small", "mixed_sizes", "touching",
        "rotated", "sparse_far_corner", "unloaded_rows", "misaligned_column", "sacks"})
    EXPECT_NE(r.out.find(name), std::string::npos) << name;
}

TEST(Cli, SimulateSameSeedGivesIdenticalFiles) {
  namespace fs = std::filesystem;
  const fs::path base = fs::temp_directory_path() / "stevedore_cli_sim";
  fs::remove_all(base);
  const CliRun a =
      Stevedore("simulate --scene rotated --seed 42 --profiles 200 --out " + (base / "a").string());
  ASSERT_EQ(a.exit_code, 0) << a.out;
  const CliRun b =
      Stevedore("simulate --scene rotated --seed 42 --profiles 200 --threads 1 --out " +
                (base / "b").string());
  ASSERT_EQ(b.exit_code, 0) << b.out;
  const CliRun c =
      Stevedore("simulate --scene rotated --seed 43 --profiles 200 --out " + (base / "c").string());
  ASSERT_EQ(c.exit_code, 0) << c.out;
  for (const char* f :
       {"scan.ply", "scan_unorganised.ply", "ground_truth.json", "labels_instance.bin",
        "labels_plane.bin", "range.png", "intensity.png", "truth.png"}) {
    const std::string fa = Slurp(base / "a" / f);
    EXPECT_FALSE(fa.empty()) << f;
    EXPECT_EQ(fa, Slurp(base / "b" / f)) << f << " differs between two runs with one seed";
  }
  EXPECT_NE(Slurp(base / "a" / "scan.ply"), Slurp(base / "c" / "scan.ply"));
  const CliRun info = Stevedore("info " + (base / "a" / "scan.ply").string());
  EXPECT_EQ(info.exit_code, 0) << info.out;
  EXPECT_NE(info.out.find("200 rows x 841 cols"), std::string::npos) << info.out;
  fs::remove_all(base);
}

TEST(Cli, BadArgumentsGiveOneLineAndExit2) {
  for (const char* args : {"simulate --scene nowhere", "simulate --seed x", "simulate --bogus 1",
                           "simulate --profiles 0", "simulate extra", "info",
                           "info /nonexistent/scan.ply", "info /etc/hostname"}) {
    const CliRun r = Stevedore(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.out;
    EXPECT_EQ(Lines(r.out), 1) << args << ": " << r.out;
  }
}

TEST(Cli, AnUnknownOptionIsNamedEvenWhenItIsLast) {
  // A trailing unknown flag is not taken for a known one that lacks its value.
  for (const char* args : {"detect x --bogus", "detect x --bogus 1", "replay x --bogus",
                           "simulate --bogus", "record-info --bogus"}) {
    const CliRun r = Stevedore(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.out;
    EXPECT_EQ(Lines(r.out), 1) << args << ": " << r.out;
    EXPECT_NE(r.out.find("unknown option --bogus"), std::string::npos) << args << ": " << r.out;
  }
  // A known flag without its value still says so.
  const CliRun r = Stevedore("detect x --json");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_EQ(r.out, "stevedore detect: --json needs a value\n");
}

TEST(Cli, BadScanFilesGiveOneLineAndExit2) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "stevedore_cli_bad";
  fs::create_directories(dir);
  const std::pair<const char*, const char*> cases[] = {
      {"truncated.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n\x01\x02\x03"},
      {"noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n"},
      {"empty.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\n"
       "HEIGHT 1\nPOINTS 0\nDATA ascii\n"},
      {"nan.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\n"
       "HEIGHT 1\nPOINTS 1\nDATA ascii\nnan nan nan\n"},
      {"absurd.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
       "property float x\nproperty float y\nproperty float z\nend_header\n"},
  };
  for (const auto& [name, text] : cases) {
    std::ofstream(dir / name, std::ios::binary) << text;
    const CliRun r = Stevedore("info " + (dir / name).string());
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.out;
    EXPECT_EQ(Lines(r.out), 1) << name << ": " << r.out;
    EXPECT_NE(r.out.find(name), std::string::npos) << "the message must name the file: " << r.out;
  }
  fs::remove_all(dir);
}

TEST(Cli, DetectWritesTheJsonContractAndThePictures) {
  namespace fs = std::filesystem;
  const fs::path base = fs::temp_directory_path() / "stevedore_cli_detect";
  fs::remove_all(base);
  ASSERT_EQ(Stevedore("simulate --scene standard --seed 3 --profiles 600 --out " +
                      (base / "sim").string())
                .exit_code,
            0);
  const std::string scan = (base / "sim" / "scan.ply").string();
  const CliRun r = Stevedore("detect " + scan + " --json " + (base / "det.json").string() +
                             " --debug-dir " + (base / "debug").string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(Slurp(base / "det.json"));
  EXPECT_EQ(j.at("schema"), "stevedore.detections/v1");
  EXPECT_EQ(j.at("frame"), "sensor");
  EXPECT_EQ(j.at("input"), scan);
  EXPECT_GT(j.at("num_points").get<int>(), 100000);
  ASSERT_GT(j.at("boxes").size(), 20u);
  for (const auto& b : j.at("boxes")) {
    for (const char* key : {"center", "normal", "x_axis", "rpy_deg"})
      EXPECT_EQ(b.at(key).size(), 3u) << key;
    EXPECT_EQ(b.at("size").size(), 2u);
    EXPECT_GT(b.at("num_points").get<int>(), 0);
    EXPECT_GE(b.at("confidence").get<double>(), 0.0);
    EXPECT_LE(b.at("confidence").get<double>(), 1.0);
    // The refined pose fields.
    ASSERT_EQ(b.at("quaternion_wxyz").size(), 4u);
    EXPECT_GE(b.at("quaternion_wxyz")[0].get<double>(), 0.0);
    EXPECT_TRUE(b.at("refined").get<bool>());
    EXPECT_GT(b.at("inlier_count").get<int>(), 0);
    EXPECT_GT(b.at("coverage").get<double>(), 0.5);
    EXPECT_EQ(b.at("depth_source"), "unknown");
    EXPECT_FALSE(b.contains("depth"));
    EXPECT_EQ(b.at("pose").at("zyx_kuka_abc_deg").size(), 3u);
  }
  // Picks: the order is a list of box ids, each with its sensor pose; no base without a
  // calibration.
  ASSERT_GT(j.at("pick_order").size(), 0u);
  ASSERT_EQ(j.at("picks").size(), j.at("pick_order").size());
  EXPECT_EQ(j.at("picks")[0].at("rank"), 1);
  EXPECT_EQ(j.at("picks")[0].at("box_id"), j.at("pick_order")[0]);
  EXPECT_FALSE(j.at("picks")[0].contains("base"));
  EXPECT_FALSE(j.contains("T_base_sensor"));
  for (const char* stage : {"total", "normals", "projection", "watershed"})
    EXPECT_TRUE(j.at("timing_ms").contains(stage)) << stage;
  for (const char* f : {"znormal.png", "edges.png", "binary.png", "distance.png", "markers.png",
                        "watershed.png", "regions.png", "boxes.png", "labels.ply"})
    EXPECT_TRUE(fs::exists(base / "debug" / f)) << f;
  // Unorganised input, another point order: the same command works and finds as many boxes.
  const CliRun flat =
      Stevedore("detect " + (base / "sim" / "scan_unorganised.ply").string() + " --json -");
  ASSERT_EQ(flat.exit_code, 0);
  const auto jf = nlohmann::json::parse(flat.out);
  EXPECT_NEAR(static_cast<double>(jf.at("boxes").size()), static_cast<double>(j.at("boxes").size()),
              2.0);
  // A calibration gives base-frame picks; a catalogue the depth and entry of matching boxes.
  std::ofstream(base / "catalogue.json") << R"({"catalogue": [{"name": "wide", "width_m": 0.38,
      "height_m": 0.29, "depth_m": 0.50, "tolerance_m": 0.015}]})";
  const CliRun cal = Stevedore("detect " + scan +
                               " --json - --set calibration.enabled=true --set calibration.z_m=1.25"
                               " --set picks.policy=nearest_first --catalogue " +
                               (base / "catalogue.json").string());
  ASSERT_EQ(cal.exit_code, 0) << cal.out;
  const auto jc = nlohmann::json::parse(cal.out);
  ASSERT_GT(jc.at("picks").size(), 0u);
  for (const auto& p : jc.at("picks")) {
    ASSERT_TRUE(p.contains("base"));
    EXPECT_NEAR(p.at("base").at("position")[2].get<double>(),
                p.at("sensor").at("position")[2].get<double>() + 1.25, 1e-9);
  }
  for (const auto& b : jc.at("boxes")) {
    EXPECT_EQ(b.at("catalogue_entry"), "wide");
    EXPECT_EQ(b.at("depth_source"), "catalogue");
    EXPECT_DOUBLE_EQ(b.at("depth").get<double>(), 0.50);
  }
  bool catalogue_rejected = false;
  for (const auto& rej : jc.at("rejected"))
    catalogue_rejected |=
        rej.at("reason").get<std::string>().find("catalogue") != std::string::npos;
  EXPECT_TRUE(catalogue_rejected) << "the standard scene also has 0.29 x 0.255 cartons";
  EXPECT_NE(Stevedore("detect " + scan + " --catalogue /nonexistent.json").exit_code, 0);
  fs::remove_all(base);
}

TEST(Cli, OutputsThatCannotBeWrittenFailBeforeTheWork) {
  namespace fs = std::filesystem;
  const fs::path base = fs::temp_directory_path() / "stevedore_cli_outputs";
  fs::remove_all(base);
  ASSERT_EQ(Stevedore("simulate --scene standard --seed 3 --profiles 200 --out " +
                      (base / "sim").string())
                .exit_code,
            0);
  const std::string scan = (base / "sim" / "scan.ply").string();
  // Under a regular file no directory can be made, even by root.
  std::ofstream(base / "a_file") << "x";
  const std::string blocked = (base / "a_file" / "sub").string();
  const std::string dir = base.string();  // a directory where a file is expected
  for (const std::string& args :
       {"detect " + scan + " --json " + blocked + "/a.json", "detect " + scan + " --json " + dir,
        "detect " + scan + " --record " + blocked + "/a.stvrec",
        "detect " + scan + " --record " + dir, "detect " + scan + " --debug-dir " + blocked,
        "detect " + scan + " --debug-dir " + (base / "a_file").string(),
        "simulate --profiles 50 --out " + blocked, "demo --out " + blocked,
        "replay " + scan + " --out " + blocked,
        "segment --method region_growing " + scan + " --out " + blocked}) {
    const CliRun r = Stevedore(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.out;
    // One line and nothing else: no table, summary or progress, so no work was done.
    EXPECT_EQ(Lines(r.out), 1) << args << ": " << r.out;
    const std::string named = args.substr(args.rfind(' ') + 1);
    EXPECT_NE(r.out.find(named), std::string::npos) << "must name " << named << ": " << r.out;
  }
  // Missing directories are made, for files as for --out directories.
  const CliRun made = Stevedore("detect " + scan + " --json " + (base / "new/j/a.json").string() +
                                " --record " + (base / "new/r/a.stvrec").string());
  EXPECT_EQ(made.exit_code, 0) << made.out;
  EXPECT_TRUE(fs::exists(base / "new/j/a.json"));
  EXPECT_TRUE(fs::exists(base / "new/r/a.stvrec"));
  EXPECT_EQ(Stevedore("record-info " + (base / "new/r/a.stvrec").string()).exit_code, 0);
  fs::remove_all(base);
}

// Pixels of exactly `colour` in `image` (BGR).
int CountColour(const cv::Mat3b& image, cv::Vec3b colour) {
  int n = 0;
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c) n += image(r, c) == colour;
  return n;
}

TEST(Cli, DemoRunsTheMainJobOnTheDefaultScene) {
  namespace fs = std::filesystem;
  const fs::path out = fs::temp_directory_path() / "stevedore_cli_demo";
  fs::remove_all(out);
  const CliRun r = Stevedore("demo --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("scene standard (seed 1)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cartons found at IoU >= 0.8"), std::string::npos) << r.out;
  // The table names its frame and gives each box its pick rank; the order follows it.
  EXPECT_NE(r.out.find("boxes of scene standard, seed 1 (sensor frame [m]"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("\n id  pick   center x"), std::string::npos) << r.out;
  EXPECT_TRUE(std::regex_search(r.out, std::regex(R"(\n +\d+ +1  [ -]\d\.\d{3} )"))) << r.out;
  EXPECT_TRUE(std::regex_search(r.out, std::regex(R"(\npick order \(box ids\):( \d+){40,}\n)")))
      << r.out;
  EXPECT_TRUE(fs::exists(out / "scene" / "ground_truth.json"));

  // boxes.png: a legend with a swatch for each state (in the strip below the picture) and the
  // outline of the next pick in its colour.
  const cv::Mat3b boxes = cv::imread((out / "detection" / "boxes.png").string(), cv::IMREAD_COLOR);
  const cv::Mat3b znormal = cv::imread((out / "detection" / "znormal.png").string());
  ASSERT_FALSE(boxes.empty());
  ASSERT_GT(boxes.rows, znormal.rows + 40) << "no title or legend strip";
  const cv::Mat3b legend = boxes(cv::Rect(0, boxes.rows - 30, boxes.cols, 30));
  for (auto state : {stevedore::PickState::kNext, stevedore::PickState::kLater,
                     stevedore::PickState::kBlocked, stevedore::PickState::kRejected})
    EXPECT_GE(CountColour(legend, stevedore::PickStateColour(state)), 100)
        << "no legend swatch for state " << static_cast<int>(state);
  EXPECT_GE(CountColour(boxes, stevedore::PickStateColour(stevedore::PickState::kNext)), 500);
  // regions.png shows the final boxes' regions, not the watershed's again.
  EXPECT_NE(Slurp(out / "detection" / "regions.png"), Slurp(out / "detection" / "watershed.png"));
  // range.png: a colour bar beside the picture holding the whole map (index 1..255).
  const cv::Mat3b range = cv::imread((out / "scene" / "range.png").string());
  const cv::Mat3b intensity = cv::imread((out / "scene" / "intensity.png").string());
  ASSERT_GT(range.cols, intensity.cols + 40) << "no colour bar";
  const cv::Mat3b bar = range(cv::Rect(intensity.cols, 0, range.cols - intensity.cols, range.rows));
  cv::Mat1b index(1, 255);
  for (int i = 0; i < 255; ++i) index(0, i) = static_cast<uint8_t>(i + 1);
  cv::Mat3b turbo;
  cv::applyColorMap(index, turbo, cv::COLORMAP_TURBO);
  int shown = 0;
  for (int i = 0; i < 255; ++i) shown += CountColour(bar, turbo(0, i)) > 0;
  EXPECT_GE(shown, 250);

  EXPECT_EQ(Stevedore("demo --scene nowhere").exit_code, 2);
  fs::remove_all(out);
}

TEST(Cli, DetectBadInputAndBadParameters) {
  EXPECT_EQ(Stevedore("detect").exit_code, 2);
  const CliRun missing = Stevedore("detect /nonexistent/scan.ply");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_EQ(Lines(missing.out), 1) << missing.out;
  const CliRun bad_param =
      Stevedore("detect /nonexistent/scan.ply --set projection.footprint_px=4");
  EXPECT_EQ(bad_param.exit_code, 2);
  EXPECT_NE(bad_param.out.find("projection.footprint_px = 4"), std::string::npos) << bad_param.out;
  EXPECT_EQ(Stevedore("detect x.ply --params nope").exit_code, 2);
  // A scan with no pile: exit 0, no boxes, the reason in the JSON.
  namespace fs = std::filesystem;
  const fs::path ply = fs::temp_directory_path() / "stevedore_cli_nopile.ply";
  {
    std::ofstream out(ply);
    out << "ply\nformat ascii 1.0\nelement vertex 400\nproperty float x\nproperty float y\n"
           "property float z\nend_header\n";
    for (int i = 0; i < 20; ++i)
      for (int k = 0; k < 20; ++k) out << -1.0 << " " << i * 0.01 << " " << k * 0.01 << "\n";
  }
  const CliRun none = Stevedore("detect " + ply.string() + " --json -");
  EXPECT_EQ(none.exit_code, 0) << none.out;
  const auto j = nlohmann::json::parse(none.out);
  EXPECT_TRUE(j.at("boxes").empty());
  EXPECT_NE(j.at("status").get<std::string>().find("behind the sensor"), std::string::npos);
  fs::remove_all(ply);
}

TEST(Cli, EvalExplainNamesTheMissedBoxesAndTheExtraDetections) {
  // rotated seed 2 without the slit split: a half-visible groove merges boxes 11 and 12 into
  // one 0.51 m tall detection (docs/detection.md); --explain names both and the merged face.
  const CliRun merged =
      Stevedore("eval --scene rotated --seed 2 --explain --set post.split_min_gap=1");
  ASSERT_EQ(merged.exit_code, 0) << merged.out;
  EXPECT_NE(merged.out.find("  miss: box 11, 0.290 x 0.255 m"), std::string::npos) << merged.out;
  EXPECT_NE(merged.out.find("  miss: box 12, 0.290 x 0.255 m"), std::string::npos) << merged.out;
  EXPECT_NE(merged.out.find("  extra: detection 0.29"), std::string::npos) << merged.out;
  EXPECT_NE(merged.out.find(" x 0.51"), std::string::npos) << merged.out;
  // With the split (the default) every box is found: nothing to explain.
  const CliRun split = Stevedore("eval --scene rotated --seed 2 --explain");
  ASSERT_EQ(split.exit_code, 0) << split.out;
  EXPECT_EQ(split.out.find("  miss:"), std::string::npos) << split.out;
  EXPECT_EQ(split.out.find("  extra:"), std::string::npos) << split.out;
}

}  // namespace
