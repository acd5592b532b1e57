// The PLC bridge inside the real stevedored: a libmodbus client plays the PLC on loopback,
// runs the handshake, pages through the result, and the poses it reads must equal the gRPC
// result of the same cycle to the last micrometre and millidegree.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <csignal>
#include <future>
#include <thread>

#include "plc/codec.hpp"
#include "tests/support/daemon.hpp"
#include "tests/support/daemon_status.hpp"
#include "tests/support/modbus_test_client.hpp"
#include "tests/support/stand_in_plc.hpp"
#include "vision/pose/orientation.hpp"

namespace stevedore {
namespace {

using plc::Command;
using plc::testing::At;
using plc::testing::PlcClient;
using testing::Daemon;
using testing::WriteConfig;
namespace reg = plc::reg;
namespace bit = plc::status_bit;

Eigen::Isometry3d FromProto(const v1::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const auto& q = p.orientation();
  T.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position_m().x(), p.position_m().y(), p.position_m().z());
  return T;
}

class PlcBridge : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto dir = std::filesystem::temp_directory_path() / "stevedored_plc";
    // Poses in the robot base frame through a calibration; the parameter set "coarse" is
    // number 1 for the PLC.
    const std::string cfg = WriteConfig(dir, "cell.yaml",
                                        "plc:\n  frame: robot_base\n  orientation: zyx_kuka_abc\n"
                                        "detect:\n  calibration:\n    enabled: true\n"
                                        "    x_m: 0.5\n    z_m: 1.2\n    qw: 0.9238795\n"
                                        "    qz: 0.3826834\n"
                                        "parameter_sets:\n  coarse:\n    watershed:\n"
                                        "      gaussian_px: 5\n");
    daemon_ = std::make_unique<Daemon>(std::vector<std::string>{
        "--config", cfg, "--modbus-listen", "127.0.0.1:0", "--source", "simulator:standard"});
    ASSERT_TRUE(daemon_->running()) << daemon_->Log();
    ASSERT_GT(daemon_->modbus_port(), 0);
  }
  void TearDown() override { EXPECT_EQ(daemon_->Stop(), 0) << daemon_->Log(); }
  std::unique_ptr<Daemon> daemon_;
};

TEST_F(PlcBridge, HandshakePagesAndPosesEqualTheGrpcResult) {
  PlcClient plc_client(static_cast<uint16_t>(daemon_->modbus_port()));
  ASSERT_TRUE(plc_client.connected());
  auto v = plc_client.PollUntil(
      [](const auto& b) { return At(b, reg::kState) == uint16_t(plc::State::kReady); });
  EXPECT_TRUE(At(v, reg::kStatusBits) & bit::kSensorOk);

  // Trigger: capture + detect with parameter set 0.
  ASSERT_TRUE(plc_client.Command(Command::kCaptureDetect, 1, 0));
  v = plc_client.PollUntil([](const auto& b) { return At(b, reg::kAckSeq) == 1; });
  EXPECT_TRUE(At(v, reg::kStatusBits) & bit::kAck);
  v = plc_client.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 1; });
  ASSERT_EQ(At(v, reg::kState), uint16_t(plc::State::kDoneOk));
  ASSERT_EQ(At(v, reg::kResultCode), uint16_t(plc::ResultCode::kOk));
  EXPECT_TRUE(At(v, reg::kStatusBits) & bit::kResultValid);
  const int count = At(v, reg::kObjectCount);
  ASSERT_GT(count, plc::kObjectSlots) << "the test pages: it needs more than one page";
  EXPECT_EQ(At(v, reg::kFrame), uint16_t(plc::Frame::kRobotBase));
  const uint32_t result_id =
      plc::GetU32(&v[reg::kResultId - plc::kVisionBlockStart], plc::WordOrder::kAbcd);

  // The same cycle over gRPC.
  auto stub = daemon_->Stub();
  grpc::ClientContext ctx;
  v1::GetResultRequest g;
  g.set_result_id(result_id);
  v1::DetectResult r;
  ASSERT_TRUE(stub->GetResult(&ctx, g, &r).ok()) << "result_id " << result_id;
  ASSERT_EQ(r.picks_size(), count);
  EXPECT_EQ(r.source(), "trigger:simulator:standard");

  // Page 0, then every next page, each object against the gRPC pick of the same rank.
  int seen = 0;
  uint16_t seq = 1;
  for (int page = 0; seen < count; ++page) {
    if (page > 0) {
      ASSERT_TRUE(plc_client.Command(Command::kNextPage, ++seq, 0));
      v = plc_client.PollUntil([&](const auto& b) { return At(b, reg::kAckSeq) == seq; });
    }
    EXPECT_EQ(At(v, reg::kPageIndex), page);
    const int in_page = At(v, reg::kObjectsInPage);
    ASSERT_GT(in_page, 0);
    for (int k = 0; k < in_page; ++k, ++seen) {
      const uint16_t* slot =
          &v[reg::kFirstObject - plc::kVisionBlockStart + k * plc::kObjectSlotSize];
      const v1::PickTarget& pick = r.picks(seen);
      EXPECT_EQ(slot[reg::kObjRank], pick.rank());
      ASSERT_TRUE(pick.has_base());
      const plc::PoseSlots got = plc::GetPose(slot + reg::kObjPose, plc::WordOrder::kAbcd);
      const plc::PoseSlots want =
          plc::EncodePose(FromProto(pick.pose_base()), EulerConvention::kZyxKukaAbc);
      EXPECT_EQ(got, want) << "object rank " << pick.rank();
      // Positions in micrometres, the first three slots.
      EXPECT_NEAR(got[0], pick.pose_base().position_m().x() * 1e6, 0.5);
      // Angles in millidegrees equal the gRPC Euler angles.
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(got[3 + a], pick.euler_deg(a) * 1000, 0.5);
    }
    EXPECT_EQ(At(v, reg::kObjectsRemaining), count - seen);
  }
  EXPECT_EQ(seen, count);

  // Acknowledge: result_valid drops.
  ASSERT_TRUE(plc_client.Write(reg::kResultAckSeq, {At(v, reg::kResultSeq)}));
  v = plc_client.PollUntil(
      [](const auto& b) { return !(At(b, reg::kStatusBits) & bit::kResultValid); });

  // An unknown parameter set: NACK with "bad parameter", the service keeps the result intact.
  ASSERT_TRUE(plc_client.Command(Command::kCaptureDetect, ++seq, 7));
  v = plc_client.PollUntil(
      [&](const auto& b) { return At(b, reg::kAckSeq) == seq && At(b, reg::kDoneSeq) == seq; });
  EXPECT_EQ(At(v, reg::kResultCode), uint16_t(plc::ResultCode::kBadParameter));
  grpc::ClientContext ctx2;
  v1::DetectResult again;
  ASSERT_TRUE(stub->GetResult(&ctx2, g, &again).ok());
  EXPECT_EQ(again.SerializeAsString(), r.SerializeAsString());

  // Detect again on the last capture with parameter set 1 ("coarse"): a new result on the same
  // scan.
  ASSERT_TRUE(plc_client.Command(Command::kDetectLast, ++seq, 1));
  v = plc_client.PollUntil([&](const auto& b) { return At(b, reg::kDoneSeq) == seq; });
  EXPECT_EQ(At(v, reg::kResultCode), uint16_t(plc::ResultCode::kOk));
  const uint32_t second =
      plc::GetU32(&v[reg::kResultId - plc::kVisionBlockStart], plc::WordOrder::kAbcd);
  EXPECT_GT(second, result_id);
  grpc::ClientContext ctx3;
  g.set_result_id(second);
  v1::DetectResult coarse;
  ASSERT_TRUE(stub->GetResult(&ctx3, g, &coarse).ok());
  EXPECT_EQ(coarse.parameter_set(), "coarse");
  EXPECT_EQ(coarse.num_points(), r.num_points());
  EXPECT_THAT(coarse.source(), ::testing::HasSubstr("(again)"));
}

// The default configuration has no calibration: its PLC poses follow that (sensor frame), so
// a PLC cycle on the defaults finds boxes instead of "not calibrated, 0 objects".
TEST(PlcBridgeCalibration, TheDefaultConfigurationServesSensorPoses) {
  Daemon d({"--modbus-listen", "127.0.0.1:0"});
  ASSERT_TRUE(d.running()) << d.Log();
  PlcClient plc_client(static_cast<uint16_t>(d.modbus_port()));
  ASSERT_TRUE(plc_client.connected());
  ASSERT_TRUE(plc_client.Command(Command::kCaptureDetect, 1, 0));
  auto v = plc_client.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 1; });
  EXPECT_EQ(At(v, reg::kResultCode), uint16_t(plc::ResultCode::kOk));
  EXPECT_EQ(At(v, reg::kState), uint16_t(plc::State::kDoneOk));
  EXPECT_GT(At(v, reg::kObjectCount), 0);
  EXPECT_EQ(At(v, reg::kFrame), uint16_t(plc::Frame::kSensor));
  EXPECT_EQ(d.Stop(), 0);
}

// Asking for robot-base poses without a calibration cannot work: refused at start, one line
// naming both fields, instead of a bridge whose every cycle fails.
TEST(PlcBridgeCalibration, RobotBaseFrameWithoutCalibrationIsRefusedAtStart) {
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_plc_nocal";
  Daemon d({"--config", WriteConfig(dir, "cell.yaml", "plc:\n  frame: robot_base\n"),
            "--modbus-listen", "127.0.0.1:0"});
  ASSERT_FALSE(d.running()) << d.Log();  // (a running daemon is stopped, not waited for)
  EXPECT_EQ(d.Wait(), 2);
  const std::string log = d.Log();
  EXPECT_THAT(log, ::testing::HasSubstr("plc.frame"));
  EXPECT_THAT(log, ::testing::HasSubstr("detect.calibration.enabled"));
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
}

// Push mode: stevedored is the Modbus client and writes into a PLC that cannot poll (the
// stand-in PLC: a plain libmodbus mapping server, as the PLC's own Modbus server is to us).
TEST(PlcBridgeStop, ACaptureQueuedAtSigtermIsFinishedAndReadBeforeTheExit) {
  // The only detection worker runs a gRPC Trigger; the PLC's capture waits in the queue behind
  // it when SIGTERM arrives. The stop must finish it and let the PLC read its answer.
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_plc_stop";
  Daemon d({"--modbus-listen", "127.0.0.1:0", "--source", "simulator:standard", "--config",
            WriteConfig(dir, "cell.yaml", "server:\n  workers: 1\n  queue_depth: 4\n")});
  ASSERT_TRUE(d.running()) << d.Log();
  auto status = [&] { return testing::StatusOf(d); };
  auto wait_for = [](auto pred) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (!pred()) {
      if (std::chrono::steady_clock::now() > until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return true;
  };
  auto trigger = std::async(std::launch::async, [&] {
    grpc::ClientContext ctx;
    v1::DetectResult r;
    return d.Stub()->Trigger(&ctx, v1::TriggerRequest(), &r);
  });
  ASSERT_TRUE(wait_for([&] { return status().running() == 1; }));
  PlcClient plc_client(static_cast<uint16_t>(d.modbus_port()));
  ASSERT_TRUE(plc_client.connected());
  ASSERT_TRUE(plc_client.Command(Command::kCaptureDetect, 1, 0));
  ASSERT_TRUE(wait_for([&] { return status().queued() == 1; })) << "the capture is not queued";
  ASSERT_EQ(::kill(d.pid(), SIGTERM), 0);

  // The PLC keeps polling, as it would, until its capture is done or the server is gone.
  std::vector<uint16_t> v;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < until) {
    std::vector<uint16_t> now = plc_client.ReadVision();
    if (now.empty()) break;  // closed
    v = std::move(now);
    if (At(v, reg::kDoneSeq) == 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_FALSE(v.empty());
  EXPECT_EQ(At(v, reg::kDoneSeq), 1)
      << "the queued capture was dropped: result_code " << At(v, reg::kResultCode);
  EXPECT_EQ(At(v, reg::kResultCode), uint16_t(plc::ResultCode::kOk));
  EXPECT_GT(At(v, reg::kObjectCount), 0);
  EXPECT_TRUE(trigger.get().ok());
  EXPECT_EQ(d.Wait(), 0) << d.Log();
}

TEST(PlcBridgePush, StevedoredWritesResultsIntoThePlcsRegisters) {
  plc::testing::StandInPlc plc_program;
  ASSERT_TRUE(plc_program.ok());
  constexpr int kCmd = 500, kRes = 600;
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_plc_push";
  Daemon d(
      {"--config", WriteConfig(dir, "cell.yaml",
                               "plc:\n  push: \"127.0.0.1:" + std::to_string(plc_program.port()) +
                                   "\"\n  frame: sensor\n  push_command_address: 500\n"
                                   "  push_result_address: 600\n  push_cycle_ms: 10\n")});
  ASSERT_TRUE(d.running()) << d.Log();
  auto res = [&](int vision_address) {
    return plc_program.Get(kRes + vision_address - plc::kVisionBlockStart, 1)[0];
  };
  ASSERT_TRUE(plc_program.WaitFor([&](auto&) {
    return res(reg::kInterfaceVersionReg) == plc::kInterfaceVersion;
  })) << d.Log();
  plc_program.Set(kCmd, {uint16_t(Command::kCaptureDetect), 1, 0, 0});
  ASSERT_TRUE(plc_program.WaitFor([&](auto&) { return res(reg::kDoneSeq) == 1; })) << d.Log();
  ASSERT_EQ(res(reg::kResultCode), uint16_t(plc::ResultCode::kOk));
  const int count = res(reg::kObjectCount);
  ASSERT_GT(count, 0);
  const auto id_regs = plc_program.Get(kRes + reg::kResultId - plc::kVisionBlockStart, 2);
  const uint32_t id = plc::GetU32(id_regs.data(), plc::WordOrder::kAbcd);
  auto stub = d.Stub();
  grpc::ClientContext ctx;
  v1::GetResultRequest g;
  g.set_result_id(id);
  v1::DetectResult r;
  ASSERT_TRUE(stub->GetResult(&ctx, g, &r).ok());
  ASSERT_EQ(r.picks_size(), count);
  const auto slot =
      plc_program.Get(kRes + plc::ObjectAddress(0, reg::kObjPose) - plc::kVisionBlockStart, 14);
  EXPECT_EQ(plc::GetPose(slot.data(), plc::WordOrder::kAbcd),
            plc::EncodePose(FromProto(r.picks(0).pose_sensor()), EulerConvention::kZyxKukaAbc));
  EXPECT_EQ(d.Stop(), 0);
}

}  // namespace
}  // namespace stevedore
