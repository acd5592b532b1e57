// The handshake state machine without sockets: every rule of plc/handshake.hpp with explicit
// times.
#include "plc/handshake.hpp"

#include <gtest/gtest.h>

#include <array>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

#include "plc/backend_worker.hpp"

namespace stevedore::plc {
namespace {

using Clock = Handshake::Clock;
using std::chrono::milliseconds;

struct Plc {
  std::array<uint16_t, kPlcBlockSize> regs{};
  void Command(Command code, uint16_t seq, uint16_t param = 0) {
    regs[reg::kCommandCode] = static_cast<uint16_t>(code);
    regs[reg::kParameterSet] = param;
    regs[reg::kRequestPage] = param;
    regs[reg::kCommandSeq] = seq;
  }
};

PlcResult ResultWith(int n) {
  PlcResult r;
  r.code = ResultCode::kOk;
  for (int i = 0; i < n; ++i) {
    PlcObject o;
    o.score = 0.5;
    o.pose.translation() = Eigen::Vector3d(0.001 * (i + 1), 0, 0);
    r.objects.push_back(o);
  }
  return r;
}

class HandshakeTest : public ::testing::Test {
 protected:
  HandshakeTest() : t0_(Clock::now()), hs_(HandshakeConfig{}, t0_) { hs_.SetSensorOk(true); }
  uint16_t R(int address) const { return hs_.Register(address); }
  bool Bit(uint16_t bit) const { return (R(reg::kStatusBits) & bit) != 0; }
  State St() const { return static_cast<State>(R(reg::kState)); }
  ResultCode Code() const { return static_cast<ResultCode>(R(reg::kResultCode)); }
  std::optional<Work> Write() { return hs_.OnPlcBlock(plc_.regs.data(), t0_); }

  Clock::time_point t0_;
  Handshake hs_;
  Plc plc_;
};

TEST(HandshakeConfigTest, DefaultsValidateAndBadFieldsAreNamed) {
  EXPECT_TRUE(HandshakeConfig{}.Validate().ok());
  HandshakeConfig c;
  c.objects_per_page = 5;
  EXPECT_NE(c.Validate().message().find("objects_per_page = 5"), std::string::npos);
  c = {};
  c.heartbeat_period_ms = 2000;
  EXPECT_NE(c.Validate().message().find("heartbeat_period_ms"), std::string::npos);
  c = {};
  c.watchdog_ms = 5;
  EXPECT_NE(c.Validate().message().find("watchdog_ms"), std::string::npos);
}

TEST_F(HandshakeTest, InitialBlockSaysReadyWithNoResult) {
  EXPECT_EQ(R(reg::kInterfaceVersionReg), kInterfaceVersion);
  EXPECT_EQ(St(), State::kReady);
  EXPECT_TRUE(Bit(status_bit::kReady));
  EXPECT_TRUE(Bit(status_bit::kSensorOk));
  EXPECT_FALSE(Bit(status_bit::kResultValid));
  EXPECT_EQ(R(reg::kResultSeq), 0);
  EXPECT_EQ(Code(), ResultCode::kNone);
}

TEST_F(HandshakeTest, FullCycleTriggerAckBusyDonePagesAck) {
  plc_.Command(Command::kCaptureDetect, 1, 3);
  plc_.regs[reg::kMaxObjects] = 0;
  auto work = Write();
  ASSERT_TRUE(work.has_value());
  EXPECT_EQ(work->command, Command::kCaptureDetect);
  EXPECT_EQ(work->parameter_set, 3);
  EXPECT_EQ(R(reg::kAckSeq), 1);
  EXPECT_TRUE(Bit(status_bit::kAck));
  EXPECT_TRUE(Bit(status_bit::kBusy));
  EXPECT_FALSE(Bit(status_bit::kReady));
  EXPECT_EQ(St(), State::kBusy);
  EXPECT_EQ(R(reg::kDoneSeq), 0);

  PlcResult r = ResultWith(6);
  r.parameter_set = 3;
  hs_.OnWorkDone(*work, r, t0_);
  EXPECT_EQ(R(reg::kDoneSeq), 1);
  EXPECT_EQ(St(), State::kDoneOk);
  EXPECT_EQ(Code(), ResultCode::kOk);
  EXPECT_TRUE(Bit(status_bit::kResultValid));
  EXPECT_EQ(R(reg::kResultSeq), 1);
  EXPECT_EQ(R(reg::kObjectCount), 6);
  EXPECT_EQ(R(reg::kPageIndex), 0);
  EXPECT_EQ(R(reg::kObjectsInPage), 4);
  EXPECT_EQ(R(reg::kObjectsRemaining), 2);
  EXPECT_EQ(R(reg::kActiveParameterSet), 3);
  EXPECT_EQ(R(ObjectAddress(0, reg::kObjRank)), 1);
  EXPECT_EQ(R(ObjectAddress(3, reg::kObjRank)), 4);
  EXPECT_EQ(R(ObjectAddress(0, reg::kObjScore)), 5000);

  plc_.Command(Command::kNextPage, 2);
  EXPECT_FALSE(Write().has_value());
  EXPECT_EQ(R(reg::kAckSeq), 2);
  EXPECT_EQ(R(reg::kDoneSeq), 2);
  EXPECT_EQ(R(reg::kPageIndex), 1);
  EXPECT_EQ(R(reg::kObjectsInPage), 2);
  EXPECT_EQ(R(reg::kObjectsRemaining), 0);
  EXPECT_EQ(R(ObjectAddress(0, reg::kObjRank)), 5);
  EXPECT_EQ(R(ObjectAddress(1, reg::kObjRank)), 6);
  EXPECT_EQ(R(ObjectAddress(2, reg::kObjRank)), 0);  // empty slots are all zero

  plc_.Command(Command::kNextPage, 3);  // past the last page
  Write();
  EXPECT_TRUE(Bit(status_bit::kNack));
  EXPECT_EQ(Code(), ResultCode::kBadParameter);
  EXPECT_EQ(R(reg::kPageIndex), 1);
  EXPECT_EQ(R(reg::kDoneSeq), 2);

  plc_.Command(Command::kGetPage, 4, 0);
  Write();
  EXPECT_TRUE(Bit(status_bit::kAck));
  EXPECT_EQ(R(reg::kPageIndex), 0);

  plc_.regs[reg::kResultAckSeq] = 1;
  Write();
  EXPECT_FALSE(Bit(status_bit::kResultValid));
  EXPECT_EQ(St(), State::kReady);
  EXPECT_EQ(R(reg::kObjectCount), 6);  // still readable after the ack
}

TEST(HandshakePageSize, PageSizeOneIsNextObject) {
  // Pickit-style: one object per page, "next page" walks the objects in pick order.
  HandshakeConfig c;
  c.objects_per_page = 1;
  Handshake hs(c, Handshake::Clock::now());
  hs.Publish(ResultWith(3), {});
  Plc plc;
  for (uint16_t seq = 1; seq <= 3; ++seq) {
    EXPECT_EQ(hs.Register(reg::kPageSize), 1);
    EXPECT_EQ(hs.Register(reg::kObjectsInPage), 1);
    EXPECT_EQ(hs.Register(ObjectAddress(0, reg::kObjRank)), seq);
    EXPECT_EQ(hs.Register(ObjectAddress(1, reg::kObjRank)), 0) << "slots past the page size";
    EXPECT_EQ(hs.Register(reg::kObjectsRemaining), 3 - seq);
    plc.Command(Command::kNextPage, seq);
    hs.OnPlcBlock(plc.regs.data(), {});
  }
  EXPECT_TRUE(hs.Register(reg::kStatusBits) & status_bit::kNack) << "no 4th object";
  EXPECT_EQ(hs.Register(ObjectAddress(0, reg::kObjRank)), 3);
}

TEST_F(HandshakeTest, CommandWhileBusyIsNackedAndDoesNotDisturbTheRunningOne) {
  plc_.Command(Command::kCaptureDetect, 10);
  auto work = Write();
  ASSERT_TRUE(work);
  plc_.Command(Command::kCaptureDetect, 11);
  EXPECT_FALSE(Write().has_value());
  EXPECT_EQ(R(reg::kAckSeq), 11);
  EXPECT_TRUE(Bit(status_bit::kNack));
  EXPECT_TRUE(Bit(status_bit::kOverrun));
  EXPECT_EQ(Code(), ResultCode::kBusy);
  EXPECT_EQ(St(), State::kBusy);
  hs_.OnWorkDone(*work, ResultWith(1), t0_);
  EXPECT_EQ(R(reg::kDoneSeq), 10);
  EXPECT_EQ(Code(), ResultCode::kOk);
}

TEST_F(HandshakeTest, UnknownCommandIsNackedWithResultCode) {
  plc_.Command(static_cast<Command>(99), 5);
  EXPECT_FALSE(Write().has_value());
  EXPECT_EQ(R(reg::kAckSeq), 5);
  EXPECT_TRUE(Bit(status_bit::kNack));
  EXPECT_FALSE(Bit(status_bit::kAck));
  EXPECT_EQ(Code(), ResultCode::kUnknownCommand);
  EXPECT_EQ(R(reg::kDoneSeq), 0);
  EXPECT_TRUE(Bit(status_bit::kReady));
}

TEST_F(HandshakeTest, SameSeqDoesNotRetrigger) {
  plc_.Command(Command::kCaptureDetect, 7);
  auto w = Write();
  ASSERT_TRUE(w);
  hs_.OnWorkDone(*w, ResultWith(1), t0_);
  EXPECT_FALSE(Write().has_value());  // heartbeat-only rewrite of the same block
  EXPECT_EQ(R(reg::kResultSeq), 1);
}

TEST_F(HandshakeTest, CommandSeqWrapsAt65535) {
  plc_.Command(Command::kCaptureDetect, 65535);
  auto w = Write();
  ASSERT_TRUE(w);
  hs_.OnWorkDone(*w, ResultWith(1), t0_);
  EXPECT_EQ(R(reg::kDoneSeq), 65535);
  plc_.Command(Command::kCaptureDetect, 0);
  w = Write();
  ASSERT_TRUE(w) << "65535 -> 0 is a change";
  EXPECT_EQ(R(reg::kAckSeq), 0);
  hs_.OnWorkDone(*w, ResultWith(1), t0_);
  EXPECT_EQ(R(reg::kDoneSeq), 0);
}

TEST_F(HandshakeTest, ResultSeqWrapsTo1NotZero) {
  for (int i = 0; i < 65535; ++i) hs_.Publish(ResultWith(1), t0_);
  EXPECT_EQ(R(reg::kResultSeq), 65535);
  hs_.Publish(ResultWith(1), t0_);
  EXPECT_EQ(R(reg::kResultSeq), 1);
}

TEST_F(HandshakeTest, UnackedResultReplacedSetsOverrunAckClearsIt) {
  hs_.Publish(ResultWith(1), t0_);
  EXPECT_FALSE(Bit(status_bit::kOverrun));
  hs_.Publish(ResultWith(2), t0_);
  EXPECT_TRUE(Bit(status_bit::kOverrun));
  plc_.regs[reg::kResultAckSeq] = 1;  // stale ack: ignored
  Write();
  EXPECT_TRUE(Bit(status_bit::kResultValid));
  plc_.regs[reg::kResultAckSeq] = 2;
  Write();
  EXPECT_FALSE(Bit(status_bit::kOverrun));
  EXPECT_FALSE(Bit(status_bit::kResultValid));
}

TEST_F(HandshakeTest, FailedCaptureLeavesNoResultEmptyOneIsValid) {
  hs_.Publish(ResultWith(2), t0_);
  plc_.Command(Command::kCaptureDetect, 1);
  auto w = Write();
  PlcResult failed;
  failed.code = ResultCode::kCaptureFailed;
  hs_.OnWorkDone(*w, failed, t0_);
  EXPECT_EQ(R(reg::kResultSeq), 0);
  EXPECT_EQ(R(reg::kObjectCount), 0);
  EXPECT_EQ(St(), State::kDoneNotOk);
  EXPECT_TRUE(Bit(status_bit::kError));
  EXPECT_FALSE(Bit(status_bit::kResultValid));

  plc_.Command(Command::kCaptureDetect, 2);
  w = Write();
  hs_.OnWorkDone(*w, ResultWith(0), t0_);
  EXPECT_EQ(Code(), ResultCode::kNoObjects);
  EXPECT_NE(R(reg::kResultSeq), 0);
  EXPECT_TRUE(Bit(status_bit::kResultValid));
  EXPECT_FALSE(Bit(status_bit::kError));
}

TEST_F(HandshakeTest, PublishedFailureClearsTheResultAndSetsTheErrorBit) {
  hs_.Publish(ResultWith(2), t0_);
  PlcResult failed;
  failed.code = ResultCode::kNotCalibrated;
  hs_.Publish(failed, t0_);
  EXPECT_EQ(R(reg::kResultSeq), 0);
  EXPECT_EQ(Code(), ResultCode::kNotCalibrated);
  EXPECT_TRUE(Bit(status_bit::kError));
  hs_.Publish(ResultWith(1), t0_);
  EXPECT_FALSE(Bit(status_bit::kError));
  EXPECT_EQ(R(reg::kResultSeq), 2);
}

TEST_F(HandshakeTest, MaxObjectsTruncates) {
  plc_.Command(Command::kCaptureDetect, 1);
  plc_.regs[reg::kMaxObjects] = 2;
  auto w = Write();
  hs_.OnWorkDone(*w, ResultWith(6), t0_);
  EXPECT_EQ(R(reg::kObjectCount), 2);
}

TEST_F(HandshakeTest, SelectParameterSet) {
  plc_.Command(Command::kSelectParameterSet, 1, 4);
  auto w = Write();
  ASSERT_TRUE(w);
  EXPECT_EQ(w->command, Command::kSelectParameterSet);
  PlcResult ok;
  ok.code = ResultCode::kOk;
  hs_.OnWorkDone(*w, ok, t0_);
  EXPECT_EQ(R(reg::kActiveParameterSet), 4);
  EXPECT_EQ(R(reg::kDoneSeq), 1);
}

TEST_F(HandshakeTest, ClearResults) {
  hs_.Publish(ResultWith(3), t0_);
  plc_.Command(Command::kClearResults, 1);
  EXPECT_FALSE(Write().has_value());
  EXPECT_EQ(R(reg::kResultSeq), 0);
  EXPECT_EQ(R(reg::kObjectCount), 0);
  EXPECT_EQ(R(ObjectAddress(0, reg::kObjRank)), 0);
  EXPECT_EQ(R(reg::kDoneSeq), 1);
  plc_.Command(Command::kGetPage, 2, 0);
  Write();
  EXPECT_TRUE(Bit(status_bit::kNack)) << "no result to page through";
}

TEST_F(HandshakeTest, StoppingRefusesBackendCommandsButStillPages) {
  hs_.Publish(ResultWith(6), t0_);
  hs_.RefuseBackendCommands();
  uint16_t seq = 0;
  for (Command c : {Command::kCaptureDetect, Command::kDetectLast, Command::kSelectParameterSet}) {
    plc_.Command(c, ++seq);
    EXPECT_FALSE(Write().has_value()) << int(c);
    EXPECT_EQ(R(reg::kAckSeq), seq);
    EXPECT_TRUE(Bit(status_bit::kNack));
    EXPECT_EQ(Code(), ResultCode::kShuttingDown);
    EXPECT_FALSE(hs_.busy());
  }
  EXPECT_STREQ(ResultCodeName(ResultCode::kShuttingDown), "shutting_down");
  plc_.Command(Command::kNextPage, ++seq);
  Write();
  EXPECT_TRUE(Bit(status_bit::kAck)) << "the last result can still be read";
  EXPECT_EQ(R(reg::kPageIndex), 1);
}

// A fake backend whose capture blocks until released, so that a second command can be
// submitted while the first runs.
class BlockingBackend final : public PlcBackend {
 public:
  PlcResult CaptureAndDetect(int) override {
    std::unique_lock lock(mu_);
    ++started_;
    cv_.notify_all();
    cv_.wait(lock, [&] { return released_; });
    return ResultWith(2);
  }
  PlcResult DetectLast(int) override { return ResultWith(1); }
  Status SelectParameterSet(int) override { return {}; }
  bool SensorOk() override { return true; }
  void WaitStarted(int n) {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return started_ >= n; });
  }
  void Release() {
    std::lock_guard lock(mu_);
    released_ = true;
    cv_.notify_all();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  int started_ = 0;
  bool released_ = false;
};

TEST(BackendWorkerStop, ACommandSubmittedBeforeStopIsRunNotDropped) {
  BlockingBackend backend;
  std::mutex mu;
  Handshake hs(HandshakeConfig{}, Clock::now());
  BackendWorker worker(&backend, &mu, &hs, 1000);
  Work first;
  first.command = Command::kCaptureDetect;
  first.seq = 1;
  {
    std::lock_guard lock(mu);
    worker.Submit(first);
  }
  backend.WaitStarted(1);
  // Queued behind the running one (the handshake would refuse it, the worker must not lose
  // what it was given), then the stop.
  Work second;
  second.command = Command::kDetectLast;
  second.seq = 2;
  {
    std::lock_guard lock(mu);
    worker.Submit(second);
  }
  std::thread stopper([&] { worker.Stop(); });
  backend.Release();
  stopper.join();
  std::lock_guard lock(mu);
  EXPECT_EQ(worker.commands_run(), 2u);
  EXPECT_EQ(hs.Register(reg::kDoneSeq), 2);
  EXPECT_EQ(hs.Register(reg::kResultCode), uint16_t(ResultCode::kOk));
}

TEST_F(HandshakeTest, WatchdogRaisesFlagAndClearsOnHeartbeat) {
  hs_.Tick(t0_ + milliseconds(2999));
  EXPECT_FALSE(Bit(status_bit::kWatchdogLost));
  hs_.Tick(t0_ + milliseconds(3000));
  EXPECT_TRUE(Bit(status_bit::kWatchdogLost));
  // The flag never blocks commands.
  plc_.Command(Command::kCaptureDetect, 1);
  EXPECT_TRUE(hs_.OnPlcBlock(plc_.regs.data(), t0_ + milliseconds(3001)).has_value());
  plc_.regs[reg::kPlcHeartbeat] = 1;
  hs_.OnPlcBlock(plc_.regs.data(), t0_ + milliseconds(3100));
  EXPECT_FALSE(Bit(status_bit::kWatchdogLost));
  hs_.Tick(t0_ + milliseconds(6099));
  EXPECT_FALSE(Bit(status_bit::kWatchdogLost));
  hs_.Tick(t0_ + milliseconds(6100));
  EXPECT_TRUE(Bit(status_bit::kWatchdogLost));
}

TEST_F(HandshakeTest, VisionHeartbeatTicksPerPeriodAndResultAgeCounts) {
  hs_.Publish(ResultWith(1), t0_);
  hs_.Tick(t0_ + milliseconds(1250));
  EXPECT_EQ(R(reg::kVisionHeartbeat), 2);
  EXPECT_EQ(GetU32(&hs_.vision()[reg::kResultAgeMs - kVisionBlockStart], WordOrder::kAbcd), 1250u);
}

TEST_F(HandshakeTest, SensorNotOkShowsErrorStateAndNotReady) {
  hs_.SetSensorOk(false);
  EXPECT_EQ(St(), State::kError);
  EXPECT_FALSE(Bit(status_bit::kReady));
  EXPECT_FALSE(Bit(status_bit::kSensorOk));
}

TEST_F(HandshakeTest, RobotPoseIsLatchedWithTheCommand) {
  plc_.regs[reg::kRobotPoseValid] = 1;
  PutPose(PoseSlots{1, 2, 3, 4, 5, 6, 0}, WordOrder::kAbcd, plc_.regs.data() + reg::kRobotPose);
  plc_.Command(Command::kCaptureDetect, 1);
  Write();
  ASSERT_TRUE(hs_.latched_robot_pose().has_value());
  EXPECT_EQ(*hs_.latched_robot_pose(), (PoseSlots{1, 2, 3, 4, 5, 6, 0}));
}

TEST_F(HandshakeTest, AdoptedBlockIsNotReplayed) {
  plc_.Command(Command::kCaptureDetect, 42);
  hs_.AdoptPlcBlock(plc_.regs.data());
  EXPECT_FALSE(Write().has_value());
}

}  // namespace
}  // namespace stevedore::plc

namespace stevedore::plc {
namespace {

TEST(HandshakeObjects, AnUnknownDepthSetsTheSizeUnknownBit) {
  PlcResult r = ResultWith(2);
  r.objects[0].size_m = Eigen::Vector3d(0.4, 0.3, 0.0);  // depth not measured
  r.objects[1].size_m = Eigen::Vector3d(0.4, 0.3, 0.25);
  Handshake hs(HandshakeConfig{}, {});
  hs.Publish(r, {});
  EXPECT_TRUE(hs.Register(ObjectAddress(0, reg::kObjFlags)) & object_flag::kSizeUnknown);
  EXPECT_FALSE(hs.Register(ObjectAddress(1, reg::kObjFlags)) & object_flag::kSizeUnknown);
}

TEST(HandshakeResult, NonePickableShowsTheCountAndTheReason) {
  PlcResult r;
  r.code = ResultCode::kNonePickable;
  r.unpickable_count = 3;
  r.unpickable_reason = UnpickableReason::kGripperFit;
  Handshake hs(HandshakeConfig{}, {});
  hs.Publish(r, {});
  EXPECT_EQ(hs.Register(reg::kResultCode), uint16_t(ResultCode::kNonePickable));
  EXPECT_EQ(hs.Register(reg::kObjectCount), 0);
  EXPECT_EQ(hs.Register(reg::kUnpickableCount), 3);
  EXPECT_EQ(hs.Register(reg::kUnpickableReason), uint16_t(UnpickableReason::kGripperFit));
  EXPECT_STREQ(ResultCodeName(ResultCode::kNonePickable), "none_pickable");
}

TEST(TestPattern, WordOrderPatternsDecodeToTheirConstants) {
  for (WordOrder wo : {WordOrder::kAbcd, WordOrder::kCdab}) {
    const auto regs = TestPatternRegisters(wo);
    EXPECT_EQ(static_cast<int32_t>(GetU32(&regs[2], wo)), kTestPatternInt);
    const uint32_t bits = GetU32(&regs[0], wo);
    float f = 0;
    std::memcpy(&f, &bits, sizeof f);
    EXPECT_EQ(f, kTestPatternFloat);
  }
  // ABCD: the high word first, as the docs show a PLC programmer.
  const auto abcd = TestPatternRegisters(WordOrder::kAbcd);
  EXPECT_EQ(abcd[2], 0x0102);
  EXPECT_EQ(abcd[3], 0x0304);
  const auto cdab = TestPatternRegisters(WordOrder::kCdab);
  EXPECT_EQ(cdab[2], 0x0304);
  EXPECT_EQ(cdab[3], 0x0102);
  for (int k = 0; k < 4; ++k) {
    bool listed = false;
    for (const RegisterEntry& e : RegisterMap())
      listed |= e.address == reg::kTestFloat + k || (e.address + 1 == reg::kTestFloat + k);
    EXPECT_TRUE(listed) << "register " << reg::kTestFloat + k << " is in the map";
  }
}

}  // namespace
}  // namespace stevedore::plc
