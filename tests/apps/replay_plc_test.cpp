// `stevedore replay --plc-push`: the dry run for a PLC. A stand-in PLC (a plain libmodbus
// mapping server, as a PLC's own Modbus server is to us) runs the PLC program: it issues a
// capture command per scan, reads the result the replay pushed into its registers, checks the
// `replayed` flag and acknowledges.

#include <gtest/gtest.h>

#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <sstream>

#include "plc/codec.hpp"
#include "plc/register_map.hpp"
#include "tests/support/cli_runner.hpp"
#include "tests/support/record_test_support.hpp"
#include "tests/support/stand_in_plc.hpp"

namespace stevedore {
namespace {

using plc::testing::StandInPlc;
using testing::RunStevedore;
using testing::TempDir;
namespace reg = plc::reg;

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(ReplayPlcPush, ThePlcFetchesEveryReplayedResultFlaggedAsReplay) {
  TempDir dir("replay_plc");
  for (int seed : {1, 2}) {
    ASSERT_EQ(
        RunStevedore("simulate --scene standard --profiles 300 --seed " + std::to_string(seed) +
                     " --out " + dir.File("scans/seed" + std::to_string(seed)))
            .exit_code,
        0);
  }
  StandInPlc plc_program;
  ASSERT_TRUE(plc_program.ok());
  auto replay = std::async(std::launch::async, [&] {
    return RunStevedore("replay " + dir.File("scans") + " --no-pictures --out " + dir.File("out") +
                        " --plc-push 127.0.0.1:" + std::to_string(plc_program.port()) +
                        " --plc-word-order cdab --plc-timeout-s 120");
  });
  // The vision block lands at 100.. in the PLC's registers.
  auto vision = [&](int address) { return plc_program.Get(address, 1)[0]; };
  ASSERT_TRUE(plc_program.WaitFor([&](StandInPlc&) {
    return vision(reg::kInterfaceVersionReg) == plc::kInterfaceVersion;
  })) << "the replay never connected to the PLC";
  std::vector<int> counts;
  for (uint16_t seq = 1; seq <= 2; ++seq) {
    plc_program.Set(reg::kCommandCode, {uint16_t(plc::Command::kCaptureDetect), seq, 0, 0});
    ASSERT_TRUE(plc_program.WaitFor([&](StandInPlc&) { return vision(reg::kDoneSeq) == seq; }));
    ASSERT_EQ(vision(reg::kResultCode), uint16_t(plc::ResultCode::kOk));
    const int count = vision(reg::kObjectCount);
    ASSERT_GT(count, 0);
    counts.push_back(count);
    EXPECT_EQ(vision(reg::kFrame), uint16_t(plc::Frame::kSensor));
    const uint16_t flags = vision(plc::ObjectAddress(0, reg::kObjFlags));
    EXPECT_TRUE(flags & plc::object_flag::kReplay) << "objects of a dry run say so";
    // CDAB: the low word first. The first object's x [um] is a plausible distance ahead.
    const auto pose = plc_program.Get(plc::ObjectAddress(0, reg::kObjPose), 2);
    const int32_t x_um = plc::GetI32(pose.data(), plc::WordOrder::kCdab);
    EXPECT_GT(x_um, 500'000);
    EXPECT_LT(x_um, 4'000'000);
    plc_program.Set(reg::kResultAckSeq, {vision(reg::kResultSeq)});
  }
  const auto r = replay.get();
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("plc: 2/2 results fetched"), std::string::npos) << r.out;
  // What the PLC got is what the replay detected, scan by scan.
  const auto summary = nlohmann::json::parse(Slurp(dir.File("out/summary.json")));
  for (size_t i = 0; i < 2; ++i) {
    const std::string name = summary.at("scans").at(i).at("name");
    const auto result =
        nlohmann::json::parse(Slurp(dir.File("out/scans/" + name + "/result.json")));
    EXPECT_EQ(static_cast<int>(result.at("picks").size()), counts[i]) << name;
  }
}

TEST(ReplayPlcPush, APlcThatNeverAsksTimesOut) {
  TempDir dir("replay_plc_idle");
  ASSERT_EQ(
      RunStevedore("simulate --scene standard --profiles 200 --out " + dir.File("scan")).exit_code,
      0);
  StandInPlc plc_program;
  const auto r = RunStevedore(
      "replay " + dir.File("scan") + " --no-pictures --out " + dir.File("out") +
      " --plc-push 127.0.0.1:" + std::to_string(plc_program.port()) + " --plc-timeout-s 1");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("the PLC fetched 0 of 1 results"), std::string::npos) << r.out;
  const auto bad = RunStevedore("replay " + dir.File("scan") + " --plc-push nowhere");
  EXPECT_EQ(bad.exit_code, 2) << bad.out;
  EXPECT_NE(bad.out.find("--plc-push = 'nowhere'"), std::string::npos) << bad.out;
}

}  // namespace
}  // namespace stevedore
