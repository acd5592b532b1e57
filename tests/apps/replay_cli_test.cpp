// Record and replay end to end: a detection written as a recording replays to bit-identical
// results (in process and through `stevedore replay --compare`); a directory of simulator scans
// replays to a report with ground-truth metrics; `--compare-to` catches a changed parameter.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "proto/convert.hpp"
#include "record/recording.hpp"
#include "sim/ground_truth.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "tests/support/cli_runner.hpp"
#include "tests/support/record_test_support.hpp"
#include "vision/detect/detect.hpp"
#include "vision/detect/detect_params.hpp"

namespace stevedore {
namespace {

namespace fs = std::filesystem;
using testing::CliRun;
using testing::RunStevedore;
using testing::TempDir;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A simulated sweep (few profiles, to stay fast) detected with a non-default parameter, as the
/// service would record it.
record::CycleRecord RecordedCycle(uint64_t seed, DetectParams* used) {
  auto preset = sim::FindPreset("standard");
  EXPECT_TRUE(preset.ok());
  sim::SimParams sp = sim::ParamsForPreset(*preset);
  sp.sweep.profiles = 300;
  auto sim = sim::Simulate(sim::BuildScene(*preset, seed), sp, seed);
  EXPECT_TRUE(sim.ok()) << sim.status().ToString();
  DetectParams params;
  // Not the default: replay must use the stored parameters, not its own defaults.
  EXPECT_TRUE(SetDetectParam(params, "geometry.max_plane_rmse_m", "0.0041").ok());
  const Detection det = DetectBoxes(sim->scan, params);
  EXPECT_TRUE(det.status.ok()) << det.status.ToString();
  EXPECT_GT(det.boxes.size(), 20u);
  record::CycleRecord c;
  c.header.set_source("trigger:simulator:standard");
  c.header.set_sequence(seed);
  wire::ScanToProto(sim->scan, &c.scan);
  for (const DetectParamInfo& p : ListDetectParams(params))
    c.detect_params.push_back(p.name + "=" + p.value);
  c.config_yaml = "detect:\n  geometry: {max_plane_rmse_m: 0.0041}\n";
  c.has_result = true;
  wire::DetectionToProto(det, sim->scan, {}, &c.result);
  c.ground_truth_json = sim::GroundTruthToJson(sim->truth, "", "");
  if (used) *used = params;
  return c;
}

TEST(Replay, ARecordedDetectionReplaysBitIdentically) {
  TempDir dir("replay_identical");
  const std::string path = dir.File("cycle.stvrec");
  ASSERT_TRUE(record::WriteRecording(path, RecordedCycle(1, nullptr)).ok());

  // In process: the stored scan and parameters give the stored result, byte for byte (all but
  // the timings).
  auto rec = record::ReadRecording(path);
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  auto scan = record::ScanOf(*rec);
  ASSERT_TRUE(scan.ok());
  DetectParams params;
  ASSERT_TRUE(ApplyDetectOverrides(params, rec->detect_params).ok());
  EXPECT_EQ(params.geometry.max_plane_rmse_m, 0.0041);
  params.normals.threads = 1;  // the replay runs two scans at a time, one thread each
  v1::DetectResult again;
  wire::DetectionToProto(DetectBoxes(*scan, params), *scan, {}, &again);
  v1::DetectResult stored = rec->result;
  stored.clear_timing_ms();
  again.clear_timing_ms();
  EXPECT_EQ(again.boxes_size(), stored.boxes_size());
  EXPECT_EQ(again.SerializeAsString(), stored.SerializeAsString());

  // Through the CLI, with zero tolerance.
  const CliRun r = RunStevedore("replay " + path +
                                " --compare --tolerance-mm 0 --tolerance-deg 0 "
                                "--no-pictures --out " +
                                dir.File("out"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("0 of 1 scans beyond tolerance, 1 bit-identical"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("| cycle | recording |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("ground truth on 1 scans"), std::string::npos) << r.out;
  const auto summary = nlohmann::json::parse(Slurp(dir.File("out/summary.json")));
  EXPECT_TRUE(summary.at("scans").at(0).at("compare").at("identical").get<bool>());

  // The same recording replayed with its parameter changed back to the default differs.
  const CliRun changed = RunStevedore("replay " + path +
                                      " --compare --no-pictures --set "
                                      "geometry.max_plane_rmse_m=0.0012 --out " +
                                      dir.File("out2"));
  EXPECT_EQ(changed.exit_code, 3) << changed.out;
  EXPECT_NE(changed.out.find("changed beyond tolerance: cycle"), std::string::npos) << changed.out;

  // Without --out the report goes to out/replay/ (ignored by git, beside out/demo/).
  fs::create_directories(dir.File("cwd"));
  const CliRun fallback =
      testing::RunProgram("cd " + dir.File("cwd") + " && " + testing::StevedoreBinary(),
                          "replay " + path + " --no-pictures");
  ASSERT_EQ(fallback.exit_code, 0) << fallback.out;
  EXPECT_TRUE(fs::exists(dir.File("cwd/out/replay/report.md")));
  EXPECT_FALSE(fs::exists(dir.File("cwd/replay_out")));
}

TEST(Replay, ADirectoryOfSimulatorScansGivesAReportAndCompareCatchesAChange) {
  TempDir dir("replay_sim");
  for (int seed = 1; seed <= 3; ++seed) {
    const CliRun s =
        RunStevedore("simulate --scene standard --profiles 300 --seed " + std::to_string(seed) +
                     " --out " + dir.File("scans/seed" + std::to_string(seed)));
    ASSERT_EQ(s.exit_code, 0) << s.out;
  }
  const std::string scans = dir.File("scans");
  const CliRun base = RunStevedore("replay " + scans + " --jobs 2 --out " + dir.File("base"));
  ASSERT_EQ(base.exit_code, 0) << base.out;
  EXPECT_NE(base.out.find("[3/3] 100%"), std::string::npos) << "progress: " << base.out;
  const std::string md = Slurp(dir.File("base/report.md"));
  for (const char* needle : {"3 scans", "ground truth on 3 scans", "F1@0.8", "| seed1 | ply |",
                             "| seed2 | ply |", "| seed3 | ply |", "| normals |", "| total |"})
    EXPECT_NE(md.find(needle), std::string::npos) << needle << " missing from\n" << md;
  const std::string html = Slurp(dir.File("base/report.html"));
  EXPECT_NE(html.find("<img src=\"scans/seed1/boxes.png\">"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir.File("base/scans/seed1/boxes.png")));
  const auto detect_json = nlohmann::json::parse(Slurp(dir.File("base/scans/seed2/result.json")));
  EXPECT_EQ(detect_json.at("schema"), "stevedore.detections/v1");
  const auto summary = nlohmann::json::parse(Slurp(dir.File("base/summary.json")));
  EXPECT_EQ(summary.at("overall").at("scans"), 3);
  EXPECT_GT(summary.at("overall").at("f1").get<double>(), 0.5);  // seeds 1-3 score 0.70-0.90
  EXPECT_LE(summary.at("overall").at("f1").get<double>(), 1.0);

  // Same parameters: nothing changed, exit 0.
  const CliRun same = RunStevedore("replay " + scans + " --no-pictures --out " + dir.File("same") +
                                   " --compare-to " + dir.File("base"));
  EXPECT_EQ(same.exit_code, 0) << same.out;
  EXPECT_NE(same.out.find("0 of 3 scans beyond tolerance, 3 bit-identical"), std::string::npos)
      << same.out;

  // A deliberately changed parameter: a flatter-face threshold rejects some boxes.
  const CliRun changed =
      RunStevedore("replay " + scans + " --no-pictures --out " + dir.File("changed") +
                   " --compare-to " + dir.File("base") + " --set geometry.max_plane_rmse_m=0.0012");
  EXPECT_EQ(changed.exit_code, 3) << changed.out;
  const auto cs = nlohmann::json::parse(Slurp(dir.File("changed/summary.json")));
  std::string names;
  int removed = 0;
  for (const auto& s : cs.at("scans"))
    if (s.at("compare").at("exceeded").get<bool>()) {
      names += " " + s.at("name").get<std::string>();
      removed += s.at("compare").at("removed").get<int>();
    }
  ASSERT_FALSE(names.empty());
  EXPECT_GT(removed, 0);
  EXPECT_NE(changed.out.find("changed beyond tolerance:" + names), std::string::npos)
      << changed.out;
  // The same change through a cell YAML's detect: mapping gives the same results.
  std::ofstream(dir.File("cell.yaml")) << "detect:\n  geometry: {max_plane_rmse_m: 0.0012}\n";
  const CliRun yaml =
      RunStevedore("replay " + scans + " --no-pictures --out " + dir.File("yaml") +
                   " --compare-to " + dir.File("changed") + " --config " + dir.File("cell.yaml"));
  EXPECT_EQ(yaml.exit_code, 0) << yaml.out;
  EXPECT_NE(yaml.out.find("3 bit-identical"), std::string::npos) << yaml.out;
  // `detect --record` makes a recording (with the ground truth beside the scan) that replays
  // to the same boxes, bit for bit.
  const CliRun rec =
      RunStevedore("detect " + scans + "/seed2/scan.ply --record " + dir.File("seed2.stvrec"));
  ASSERT_EQ(rec.exit_code, 0) << rec.out;
  const CliRun replayed = RunStevedore("replay " + dir.File("seed2.stvrec") +
                                       " --no-pictures --compare "
                                       "--tolerance-mm 0 --tolerance-deg 0 --out " +
                                       dir.File("rec"));
  EXPECT_EQ(replayed.exit_code, 0) << replayed.out;
  EXPECT_NE(replayed.out.find("1 bit-identical"), std::string::npos) << replayed.out;
  EXPECT_NE(replayed.out.find("ground truth on 1 scans"), std::string::npos) << replayed.out;
  // --record makes the directories it needs, as --out does; where it cannot, it fails before
  // the detection with the one-line reason.
  const CliRun nested = RunStevedore("detect " + scans + "/seed2/scan.ply --record " +
                                     dir.File("new/sub/seed2.stvrec"));
  EXPECT_EQ(nested.exit_code, 0) << nested.out;
  EXPECT_TRUE(std::filesystem::exists(dir.File("new/sub/seed2.stvrec")));
  const CliRun blocked = RunStevedore("detect " + scans + "/seed2/scan.ply --record " +
                                      dir.File("seed2.stvrec") + "/x.stvrec");
  EXPECT_EQ(blocked.exit_code, 2) << blocked.out;
  EXPECT_EQ(testing::CountLines(blocked.out), 1) << blocked.out;
  EXPECT_NE(blocked.out.find("cannot create directory"), std::string::npos) << blocked.out;
  // A detection gated by a box catalogue (a list, not a "stage.field" parameter) replays to
  // the same boxes too: the recording stores the catalogue with the parameters.
  std::ofstream(dir.File("catalogue.json")) << R"({"catalogue": [{"name": "wide", "width_m": 0.38,
      "height_m": 0.29, "depth_m": 0.50, "tolerance_m": 0.015}]})";
  const CliRun gated =
      RunStevedore("detect " + scans + "/seed2/scan.ply --catalogue " + dir.File("catalogue.json") +
                   " --record " + dir.File("gated.stvrec"));
  ASSERT_EQ(gated.exit_code, 0) << gated.out;
  const CliRun gated_replay = RunStevedore("replay " + dir.File("gated.stvrec") +
                                           " --no-pictures --compare --tolerance-mm 0 "
                                           "--tolerance-deg 0 --out " +
                                           dir.File("gated"));
  EXPECT_EQ(gated_replay.exit_code, 0) << gated_replay.out;
  EXPECT_NE(gated_replay.out.find("1 bit-identical"), std::string::npos) << gated_replay.out;
  // A tolerance that admits the change passes the gate.
  const CliRun tolerant = RunStevedore(
      "replay " + scans + " --no-pictures --out " + dir.File("tol") + " --compare-to " +
      dir.File("base") + " --set geometry.max_plane_rmse_m=0.0012 --tolerance-boxes 100");
  EXPECT_EQ(tolerant.exit_code, 0) << tolerant.out;
}

TEST(Replay, BadInputIsOneLineAndExitTwo) {
  TempDir dir("replay_bad");
  const std::string path = dir.File("small.stvrec");
  ASSERT_TRUE(record::WriteRecording(path, testing::SmallCycle()).ok());
  auto bytes = record::SerializeRecording(testing::SmallCycle());
  ASSERT_TRUE(bytes.ok());
  std::ofstream(dir.File("cut.stvrec"), std::ios::binary) << bytes->substr(0, bytes->size() - 10);

  CliRun r = RunStevedore("replay " + dir.File("cut.stvrec") + " --out " + dir.File("o"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.out, "stevedore replay: " + dir.File("cut.stvrec") +
                       ": truncated: frame 7 (end) announces 16 payload bytes + 4 checksum bytes, "
                       "10 remain\n");
  r = RunStevedore("replay " + dir.File("missing") + " --out " + dir.File("o"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(testing::CountLines(r.out), 1) << r.out;
  r = RunStevedore("replay " + path + " --set watershed.nope=1 --out " + dir.File("o"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(testing::CountLines(r.out), 1) << r.out;
  EXPECT_NE(r.out.find("watershed.nope"), std::string::npos) << r.out;
  std::ofstream(dir.File("cell.yaml")) << "detect:\n  projection: {footprint_px: zero}\n";
  r = RunStevedore("replay " + path + " --config " + dir.File("cell.yaml") + " --out " +
                   dir.File("o"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("detect.projection.footprint_px"), std::string::npos) << r.out;

  r = RunStevedore("record-info " + path);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("checksums OK: 7 frames"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("source 'trigger:simulator:standard', sequence 42"), std::string::npos)
      << r.out;
  std::string flipped = *bytes;
  flipped[flipped.size() / 2] ^= 0x10;
  std::ofstream(dir.File("flip.stvrec"), std::ios::binary) << flipped;
  r = RunStevedore("record-info " + dir.File("flip.stvrec"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("checksum mismatch in frame"), std::string::npos) << r.out;
  // A file whose header cannot be read (missing, empty, a directory, not a recording): one
  // line, the error, and no empty header ("format version 0, 0 bytes") before it.
  std::ofstream(dir.File("empty.stvrec"), std::ios::binary).flush();
  std::ofstream(dir.File("text.stvrec"), std::ios::binary) << "not a recording at all\n";
  for (const auto& [name, error] :
       {std::pair<std::string, std::string>{"missing.stvrec", "no such file"},
        {"empty.stvrec", "truncated: the file header needs 16 bytes"},
        {"text.stvrec", "not a Stevedore recording"},
        {"", "Is a directory"}}) {
    r = RunStevedore("record-info " + dir.File(name));
    EXPECT_EQ(r.exit_code, 2) << name;
    EXPECT_EQ(testing::CountLines(r.out), 1) << name << ": " << r.out;
    EXPECT_NE(r.out.find(error), std::string::npos) << name << ": " << r.out;
    EXPECT_EQ(r.out.find("format version"), std::string::npos) << name << ": " << r.out;
  }
}

}  // namespace
}  // namespace stevedore
