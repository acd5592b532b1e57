// stevedored with the live LMS4000 source: the emulator (CoLa-B over TCP on loopback) stands
// in for the sensor; Trigger must wait for a fresh sweep, assemble it and detect.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <future>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "sensors/lms4000/emulator.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "tests/support/daemon.hpp"
#include "tests/support/daemon_status.hpp"
#include "tests/support/modbus_test_client.hpp"

namespace stevedore {
namespace {

using testing::Daemon;
using testing::WriteConfig;

Scan Sweep(int profiles) {
  const sim::ScenePreset& preset = sim::DefaultPreset();
  sim::SimParams params = sim::ParamsForPreset(preset);
  params.sweep.profiles = profiles;
  return sim::Simulate(sim::BuildScene(preset, 3), params, 3).value().scan;
}

// 62 deg in 300 profiles is 0.21 deg a profile: a tolerance of 0.15 deg opens and closes the
// sweep on its first and last profile.
constexpr const char* kSweep300 =
    "source:\n  sweep:\n    tolerance: 0.15\n    expected_profiles: 300\n";

/// stevedored's arguments for the emulator `e`, with the cell configuration `yaml` written to a
/// directory named after the test, plus `extra`.
std::vector<std::string> OnEmulator(const sensors::lms4000::Lms4000Emulator& e,
                                    const std::string& name,
                                    const std::string& yaml = kSweep300,
                                    std::vector<std::string> extra = {}) {
  const auto dir = std::filesystem::temp_directory_path() / ("stevedored_lms_" + name);
  extra.insert(extra.begin(), {"--source", "lms4000:127.0.0.1:" + std::to_string(e.port()),
                               "--config", WriteConfig(dir, "cell.yaml", yaml)});
  return extra;
}

/// A PLC capture (command seq 1) on `d`'s Modbus port; expects result code scan_incomplete with
/// no objects and returns the vision block (empty when the PLC side failed).
std::vector<uint16_t> PlcCaptureExpectingScanIncomplete(const Daemon& d) {
  plc::testing::PlcClient plc_client(static_cast<uint16_t>(d.modbus_port()));
  EXPECT_TRUE(plc_client.connected());
  if (!plc_client.Command(plc::Command::kCaptureDetect, 1, 0)) return {};
  const auto v = plc_client.PollUntil(
      [](const auto& b) { return plc::testing::At(b, plc::reg::kDoneSeq) == 1; });
  if (v.empty()) return v;
  EXPECT_EQ(plc::testing::At(v, plc::reg::kResultCode), uint16_t(plc::ResultCode::kScanIncomplete));
  EXPECT_EQ(plc::testing::At(v, plc::reg::kObjectCount), 0);
  return v;
}

TEST(Lms4000Source, TriggerAssemblesAFreshSweepAndDetects) {
  sensors::lms4000::Lms4000EmulatorParams ep;
  ep.rate_hz = 600;
  sensors::lms4000::Lms4000Emulator emulator(Sweep(300), ep);
  ASSERT_TRUE(emulator.Start().ok());
  const std::string spec = "lms4000:127.0.0.1:" + std::to_string(emulator.port());
  Daemon d(OnEmulator(emulator, "up"));  // (the default 0.5 deg suits 1200-profile sweeps)
  ASSERT_TRUE(d.running()) << d.Log();
  auto stub = d.Stub();
  for (int i = 0; i < 2; ++i) {
    grpc::ClientContext ctx;
    v1::DetectResult r;
    grpc::Status s = stub->Trigger(&ctx, v1::TriggerRequest(), &r);
    ASSERT_TRUE(s.ok()) << s.error_message() << d.Log();
    EXPECT_EQ(r.source(), "trigger:" + spec);
    EXPECT_EQ(r.rows(), 300u);
    EXPECT_EQ(r.cols(), 841u);
    EXPECT_GT(r.boxes_size(), 20);
    double acquire_ms = 0;
    for (const auto& t : r.timing_ms()) {
      if (t.stage() == "acquire") acquire_ms = t.ms();
    }
    // A fresh sweep: at 600 profiles/s, 300 profiles take 0.5 s at least.
    EXPECT_GT(acquire_ms, 400.0);
    EXPECT_TRUE(r.completeness().measured());
    EXPECT_EQ(r.completeness().rows(), 300u);
    EXPECT_EQ(r.completeness().profiles_received(), 300u);
    EXPECT_EQ(r.completeness().profiles_missing(), 0u);
    EXPECT_EQ(r.completeness().lost_telegrams(), 0u);
    EXPECT_EQ(r.scan_quality(), v1::SCAN_QUALITY_COMPLETE) << r.scan_quality_reason();
    EXPECT_EQ(r.scan_quality_reason(), "");
    EXPECT_GT(r.picks_size(), 0);
    // When the sweep was seen: 299 profile periods at 600 Hz, before the result.
    EXPECT_GT(r.acquisition_first_unix_us(), 0);
    EXPECT_NEAR(r.acquisition_last_unix_us() - r.acquisition_first_unix_us(), 498333, 100000);
    EXPECT_LE(r.acquisition_last_unix_us(), r.finished_unix_us());
  }
  grpc::ClientContext ctx;
  v1::ServiceStatus st;
  ASSERT_TRUE(stub->GetStatus(&ctx, v1::GetStatusRequest(), &st).ok());
  EXPECT_TRUE(st.source_healthy());
  EXPECT_GE(st.source_counters().at("sweeps_completed"), 2.0);
  EXPECT_GE(st.source_counters().at("profiles"), 600.0);
  EXPECT_EQ(st.source_counters().at("checksum_errors"), 0.0);
  // The emulator streams at 600 profiles/s.
  EXPECT_NEAR(st.source_counters().at("last_sweep_profile_rate_hz"), 600.0, 60.0);
  EXPECT_EQ(d.Stop(), 0);
}

using HealthStatus = grpc::health::v1::HealthCheckResponse::ServingStatus;

HealthStatus Health(const Daemon& d, const std::string& service) {
  auto health = grpc::health::v1::Health::NewStub(d.Channel());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  grpc::health::v1::HealthCheckResponse resp;
  if (!health->Check(&ctx, req, &resp).ok()) return grpc::health::v1::HealthCheckResponse::UNKNOWN;
  return resp.status();
}

// Polls detection's health until it is `want`; false after 20 s.
bool WaitForHealth(const Daemon& d, HealthStatus want) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < until) {
    if (Health(d, "stevedore.v1.Stevedore") == want) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

// A Trigger with a client deadline of 10 s, well inside source.timeout_s (30 s): a sensor that
// is known to be down must be answered before either.
grpc::Status Trigger(const Daemon& d, v1::DetectResult& r) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  return d.Stub()->Trigger(&ctx, v1::TriggerRequest(), &r);
}

TEST(Lms4000Source, LostProfilesAreCountedAndTheScanIsDegradedWithoutPicks) {
  // Every 7th telegram has a bad checksum: the driver skips it, the sweep keeps its 300 rows
  // with 42 or 43 of them empty (1 pass in 7 loses the sweep's last profile and fails). 14 %
  // missing is far over source.max_missing_fraction (1 %): degraded, no picks, for gRPC and
  // for the PLC.
  sensors::lms4000::Lms4000EmulatorParams ep;
  ep.rate_hz = 0;
  ep.corrupt_every = 7;
  sensors::lms4000::Lms4000Emulator emulator(Sweep(300), ep);
  ASSERT_TRUE(emulator.Start().ok());
  Daemon d(OnEmulator(emulator, "lost", kSweep300, {"--modbus-listen", "127.0.0.1:0"}));
  ASSERT_TRUE(d.running()) << d.Log();
  v1::DetectResult r;
  grpc::Status s = Trigger(d, r);
  ASSERT_TRUE(s.ok()) << s.error_message() << d.Log();
  EXPECT_EQ(r.scan_quality(), v1::SCAN_QUALITY_DEGRADED);
  EXPECT_THAT(r.scan_quality_reason(), ::testing::HasSubstr("source.max_missing_fraction = 0.01"));
  EXPECT_EQ(r.picks_size(), 0);
  EXPECT_EQ(r.pick_order_size(), 0);
  EXPECT_GT(r.boxes_size(), 0);  // still reported, for the operator
  for (const v1::Box& b : r.boxes()) {
    EXPECT_EQ(b.pick_rank(), 0u);
    EXPECT_THAT(b.not_pickable_reason(), ::testing::StartsWith("scan incomplete"));
  }
  EXPECT_EQ(r.rows(), 300u);
  const v1::ScanCompleteness& c = r.completeness();
  EXPECT_TRUE(c.measured());
  EXPECT_EQ(c.rows(), 300u);
  EXPECT_GE(c.profiles_missing(), 42u);
  EXPECT_LE(c.profiles_missing(), 43u);
  EXPECT_EQ(c.profiles_received() + c.profiles_missing(), 300u);
  EXPECT_NEAR(c.missing_fraction(), c.profiles_missing() / 300.0, 1e-12);
  EXPECT_EQ(c.longest_gap_profiles(), 1u);
  EXPECT_NEAR(c.longest_gap_deg(), 62.0 / 299, 1e-3);
  EXPECT_EQ(c.longest_gap_mm(), 0.0);
  EXPECT_EQ(c.lost_telegrams(), c.profiles_missing());
  EXPECT_EQ(c.bad_checksum_telegrams(), c.profiles_missing());
  const v1::ServiceStatus st = testing::StatusOf(d);
  EXPECT_EQ(st.last_scan_completeness().SerializeAsString(), c.SerializeAsString());
  EXPECT_EQ(st.last_scan_quality(), v1::SCAN_QUALITY_DEGRADED);
  EXPECT_EQ(st.last_scan_quality_reason(), r.scan_quality_reason());

  // The PLC's capture of such a sweep: "scan incomplete", no result in the block.
  const auto v = PlcCaptureExpectingScanIncomplete(d);
  ASSERT_FALSE(v.empty());
  EXPECT_EQ(plc::testing::At(v, plc::reg::kState), uint16_t(plc::State::kDoneNotOk));
  EXPECT_TRUE(plc::testing::At(v, plc::reg::kStatusBits) & plc::status_bit::kError);
  EXPECT_FALSE(plc::testing::At(v, plc::reg::kStatusBits) & plc::status_bit::kResultValid);
  EXPECT_EQ(plc::testing::At(v, plc::reg::kObjectCount), 0);
  EXPECT_EQ(d.Stop(), 0);
}

// The faults of the independent fault-proxy measurement (docs/reliability.md), now from the
// emulator itself: each used to be detected and picked from as if the wall were complete.
struct Fault {
  const char* name;
  int drop_burst;
  double drop_fraction;
  double corrupt_fraction;
  const char* limit;  ///< the limit the reason must name
};

class Lms4000Faults : public ::testing::TestWithParam<Fault> {};

TEST_P(Lms4000Faults, TheRealServiceSaysDegradedAndThePlcScanIncomplete) {
  const Fault& f = GetParam();
  sensors::lms4000::Lms4000EmulatorParams ep;
  ep.rate_hz = 0;
  ep.drop_burst = f.drop_burst;
  ep.drop_fraction = f.drop_fraction;
  ep.corrupt_fraction = f.corrupt_fraction;
  ep.fault_seed = 11;
  sensors::lms4000::Lms4000Emulator emulator(Sweep(300), ep);
  ASSERT_TRUE(emulator.Start().ok());
  Daemon d(OnEmulator(emulator, f.name, "source:\n  sweep:\n    tolerance: 0.15\n",
                      {"--modbus-listen", "127.0.0.1:0"}));
  ASSERT_TRUE(d.running()) << d.Log();
  v1::DetectResult r;
  grpc::Status s = Trigger(d, r);
  ASSERT_TRUE(s.ok()) << s.error_message() << d.Log();
  EXPECT_EQ(r.rows(), 300u);  // the lost profiles are empty rows, not a shorter scan
  EXPECT_GT(r.completeness().profiles_missing(), 0u);
  EXPECT_EQ(r.scan_quality(), v1::SCAN_QUALITY_DEGRADED);
  EXPECT_THAT(r.scan_quality_reason(), ::testing::HasSubstr(f.limit));
  EXPECT_EQ(r.picks_size(), 0);

  EXPECT_FALSE(PlcCaptureExpectingScanIncomplete(d).empty());
  EXPECT_EQ(d.Stop(), 0);
}

INSTANTIATE_TEST_SUITE_P(
    Emulator,
    Lms4000Faults,
    ::testing::Values(Fault{"burst", 60, 0, 0, "source.max_gap_deg = 0.5"},
                      Fault{"drops", 0, 0.2, 0, "source.max_missing_fraction = 0.01"},
                      Fault{"checksums", 0, 0, 0.1, "source.max_missing_fraction = 0.01"}),
    [](const ::testing::TestParamInfo<Fault>& p) { return std::string(p.param.name); });

TEST(Lms4000Source, UnreachableSensorFailsFastWithUnavailableAndHealthSaysSo) {
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_lms_down";
  // Port 1 on loopback: nothing listens, connections are refused and retried. The default
  // source.timeout_s (30 s) applies.
  Daemon d(
      {"--config", WriteConfig(dir, "cell.yaml", "source:\n  spec: \"lms4000:127.0.0.1:1\"\n")});
  ASSERT_TRUE(d.running()) << d.Log();
  EXPECT_TRUE(WaitForHealth(d, grpc::health::v1::HealthCheckResponse::NOT_SERVING));
  EXPECT_EQ(Health(d, ""), grpc::health::v1::HealthCheckResponse::SERVING);  // the process
  v1::DetectResult r;
  grpc::Status s = Trigger(d, r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  EXPECT_THAT(s.error_message(), ::testing::HasSubstr("the sensor is down: streaming: no"));
  EXPECT_THAT(s.error_message(), ::testing::HasSubstr("connect failures: "));
  grpc::ClientContext ctx2;
  v1::ServiceStatus st;
  ASSERT_TRUE(d.Stub()->GetStatus(&ctx2, v1::GetStatusRequest(), &st).ok());
  EXPECT_FALSE(st.source_healthy());
  EXPECT_GE(st.source_counters().at("connect_failures"), 1.0);
  EXPECT_FALSE(st.source_last_error().empty());
  EXPECT_EQ(st.failed(), 1u);
  EXPECT_EQ(d.Stop(), 0);
}

TEST(Lms4000Source, HealthFollowsTheSensorDownAndBack) {
  sensors::lms4000::Lms4000EmulatorParams ep;
  ep.rate_hz = 600;
  auto emulator = std::make_unique<sensors::lms4000::Lms4000Emulator>(Sweep(300), ep);
  ASSERT_TRUE(emulator->Start().ok());
  const uint16_t port = emulator->port();
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_lms_back";
  // A short reconnect back-off so that the sensor's return is seen soon.
  Daemon d({"--source", "lms4000:127.0.0.1:" + std::to_string(port), "--config",
            WriteConfig(dir, "cell.yaml",
                        "source:\n  lms4000:\n    reconnect_max_ms: 200\n"
                        "  sweep:\n    tolerance: 0.15\n    expected_profiles: 300\n")});
  ASSERT_TRUE(d.running()) << d.Log();
  ASSERT_TRUE(WaitForHealth(d, grpc::health::v1::HealthCheckResponse::SERVING)) << d.Log();
  v1::DetectResult r;
  grpc::Status s = Trigger(d, r);
  ASSERT_TRUE(s.ok()) << s.error_message();

  emulator->Stop();  // the sensor goes away (power, cable)
  EXPECT_TRUE(WaitForHealth(d, grpc::health::v1::HealthCheckResponse::NOT_SERVING)) << d.Log();
  s = Trigger(d, r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  EXPECT_THAT(s.error_message(), ::testing::HasSubstr("the sensor is down"));
  grpc::ClientContext ctx;
  v1::ServiceStatus st;
  ASSERT_TRUE(d.Stub()->GetStatus(&ctx, v1::GetStatusRequest(), &st).ok());
  EXPECT_FALSE(st.source_healthy());

  ep.port = port;  // it comes back where it was
  emulator = std::make_unique<sensors::lms4000::Lms4000Emulator>(Sweep(300), ep);
  ASSERT_TRUE(emulator->Start().ok());
  EXPECT_TRUE(WaitForHealth(d, grpc::health::v1::HealthCheckResponse::SERVING)) << d.Log();
  s = Trigger(d, r);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(r.rows(), 300u);
  EXPECT_EQ(d.Stop(), 0);
}

TEST(Lms4000Source, ASensorThatStallsEverySweepIsUnhealthyThoughItReconnects) {
  // Each connection streams 250 telegrams, then nothing for 0.7 s (beyond the driver's 0.5 s
  // receive timeout): the driver reconnects every time and streams most of the while, but no
  // 300-profile sweep ever completes (each connection cuts one).
  sensors::lms4000::Lms4000EmulatorParams ep;
  ep.rate_hz = 600;
  ep.stall_after_telegrams = 250;
  ep.stall_ms = 700;
  ep.stall_connections = 1000000;
  sensors::lms4000::Lms4000Emulator emulator(Sweep(300), ep);
  ASSERT_TRUE(emulator.Start().ok());
  Daemon d(OnEmulator(emulator, "stall"));
  ASSERT_TRUE(d.running()) << d.Log();
  auto status = [&] { return testing::StatusOf(d); };
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (status().source_counters().at("sweeps_failed") < 2.0) {
    ASSERT_LT(std::chrono::steady_clock::now(), until) << d.Log();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // Health follows within its 0.1 s polling period; from then on it stays NOT_SERVING, also
  // while the driver is connected and streaming: sampled over more than a reconnect cycle
  // (~1 s).
  ASSERT_TRUE(WaitForHealth(d, grpc::health::v1::HealthCheckResponse::NOT_SERVING));
  for (int i = 0; i < 25; ++i) {
    const v1::ServiceStatus st = status();
    EXPECT_FALSE(st.source_healthy()) << "sample " << i;
    EXPECT_NE(Health(d, "stevedore.v1.Stevedore"), grpc::health::v1::HealthCheckResponse::SERVING)
        << "sample " << i;
    EXPECT_EQ(st.source_counters().at("sweeps_completed"), 0.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_GE(status().source_counters().at("connects"), 2.0);  // it did reconnect meanwhile
  EXPECT_EQ(d.Stop(), 0);
}

TEST(Lms4000Source, GetStatusAnswersWhileATriggerWaitsForItsSweep) {
  // 200 profiles/s: a 300-profile sweep takes 1.5 s, and a Trigger waits for the next sweep
  // that starts after it (1.5 to 3 s), longer than GetStatus's 1 s deadline here. Monitoring
  // must not wait with it.
  sensors::lms4000::Lms4000EmulatorParams ep;
  ep.rate_hz = 200;
  sensors::lms4000::Lms4000Emulator emulator(Sweep(300), ep);
  ASSERT_TRUE(emulator.Start().ok());
  Daemon d(OnEmulator(emulator, "busy"));
  ASSERT_TRUE(d.running()) << d.Log();
  ASSERT_TRUE(WaitForHealth(d, grpc::health::v1::HealthCheckResponse::SERVING)) << d.Log();
  auto trigger = std::async(std::launch::async, [&] {
    v1::DetectResult r;
    return Trigger(d, r);
  });
  auto status = [&](v1::ServiceStatus& st) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(1));
    return d.Stub()->GetStatus(&ctx, v1::GetStatusRequest(), &st);
  };
  int answered_while_acquiring = 0;
  for (;;) {
    v1::ServiceStatus st;
    grpc::Status s = status(st);
    ASSERT_TRUE(s.ok()) << s.error_message();
    if (st.running() == 1) {
      EXPECT_TRUE(st.source_healthy());
      if (++answered_while_acquiring == 5) break;
    }
    ASSERT_NE(trigger.wait_for(std::chrono::milliseconds(20)), std::future_status::ready)
        << "the trigger ended before GetStatus saw it acquire";
  }
  grpc::Status s = trigger.get();
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(d.Stop(), 0);
}

}  // namespace
}  // namespace stevedore
