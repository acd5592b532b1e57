// Emulator + driver + sweep assembler over real loopback TCP.
#include "sensors/lms4000/driver.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <vector>

#include "sensors/lms4000/emulator.hpp"
#include "sensors/lms4000/sweep.hpp"
#include "tests/support/lms4000_test_support.hpp"

namespace stevedore::sensors::lms4000 {
namespace {

using testing::ExpectMatchesSim;
using testing::SimScan;

constexpr int kWaitMs = 20000;  ///< upper bound of every wait; tests normally finish in < 1 s

SweepParams TestSweep() {
  SweepParams p;
  p.start = testing::kSweepStartDeg;
  p.end = testing::kSweepEndDeg;
  p.tolerance = 0.2;  // the 200-profile sweep steps 0.31 deg
  return p;
}

/// Driver callbacks -> assembler -> recorded outcomes, with waits on a condition variable.
class Pipeline {
 public:
  Pipeline(uint16_t port, const SweepParams& sweep, int receive_timeout_ms = 1000)
      : assembler_(sweep),
        driver_(
            [&] {
              Lms4000DriverParams p;
              p.host = "127.0.0.1";
              p.port = port;
              p.receive_timeout_ms = receive_timeout_ms;
              p.reconnect_min_ms = 10;
              p.reconnect_max_ms = 100;
              return p;
            }(),
            [this](const LmdScanData& t, int64_t host_us) { OnProfile(t, host_us); },
            [this](const Status& why) { OnInterrupted(why); }) {}
  ~Pipeline() { driver_.Stop(); }

  Status Start() { return driver_.Start(); }
  Lms4000Driver& driver() { return driver_; }

  /// Waits until `scans` sweeps completed; false on timeout.
  bool WaitForScans(size_t scans) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::milliseconds(kWaitMs),
                        [&] { return scans_.size() >= scans; });
  }
  bool WaitForFailures(size_t failures) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::milliseconds(kWaitMs),
                        [&] { return failures_.size() >= failures; });
  }
  std::vector<Scan> scans() {
    std::lock_guard lock(mutex_);
    return scans_;
  }
  std::vector<Status> failures() {
    std::lock_guard lock(mutex_);
    return failures_;
  }
  std::vector<SweepCompleteness> completeness() {
    std::lock_guard lock(mutex_);
    return completeness_;
  }
  std::vector<Status> interruptions() {
    std::lock_guard lock(mutex_);
    return interruptions_;
  }

 private:
  void OnProfile(const LmdScanData& t, int64_t host_us) {
    auto outcome = assembler_.Add(t, host_us);
    if (!outcome) return;
    {
      std::lock_guard lock(mutex_);
      if (outcome->ok()) {
        scans_.push_back(std::move(outcome->value()));
        completeness_.push_back(assembler_.last_completeness());
      } else {
        failures_.push_back(outcome->status());
      }
    }
    cv_.notify_all();
  }
  void OnInterrupted(const Status& why) {
    auto failed = assembler_.Interrupt(why);
    {
      std::lock_guard lock(mutex_);
      interruptions_.push_back(why);
      if (failed) failures_.push_back(*failed);
    }
    cv_.notify_all();
  }

  SweepAssembler assembler_;  // driver thread only
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Scan> scans_;
  std::vector<SweepCompleteness> completeness_;  ///< one per scan
  std::vector<Status> failures_;
  std::vector<Status> interruptions_;
  Lms4000Driver driver_;  // last: stopped (in ~Pipeline) before the members above go
};

TEST(Lms4000Driver, DefaultParamsValidate) {
  EXPECT_TRUE(Lms4000DriverParams{}.Validate().ok());
  Lms4000DriverParams p;
  p.host = "not-an-ip";
  EXPECT_EQ(p.Validate().code(), StatusCode::kInvalidArgument);
  p = {};
  p.reconnect_max_ms = 1;
  EXPECT_FALSE(p.Validate().ok());
  EXPECT_TRUE(SweepParams{}.Validate().ok());
  SweepParams s;
  s.end = s.start;
  EXPECT_FALSE(s.Validate().ok());
}

TEST(Lms4000Driver, StreamedSweepEqualsTheSimulatorScan) {
  const Scan& sim = SimScan();
  ASSERT_EQ(sim.rows(), testing::kProfiles);
  Lms4000EmulatorParams ep;
  ep.rate_hz = 600;  // the device rate: 200 profiles take 1/3 s
  Lms4000Emulator emulator(sim, ep);
  ASSERT_TRUE(emulator.Start().ok());
  SweepParams sweep = TestSweep();
  sweep.expected_profiles = testing::kProfiles;
  Pipeline pipeline(emulator.port(), sweep);
  ASSERT_TRUE(pipeline.Start().ok());
  ASSERT_TRUE(pipeline.WaitForScans(1));
  pipeline.driver().Stop();

  const Scan scan = pipeline.scans().front();
  ASSERT_EQ(scan.rows(), sim.rows());
  EXPECT_EQ(ExpectMatchesSim(scan, sim), sim.rows());
  // Rows in order and the first sweep on the device clock of the simulator.
  for (int k = 0; k < sim.rows(); ++k)
    EXPECT_EQ(scan.profiles[static_cast<size_t>(k)].encoder_ticks,
              sim.profiles[static_cast<size_t>(k)].encoder_ticks);
  EXPECT_EQ(scan.profiles[0].device_time_us, sim.profiles[0].device_time_us);
  EXPECT_EQ(scan.CountValid(), sim.CountValid());
  const Lms4000DriverHealth h = pipeline.driver().health();
  EXPECT_EQ(h.connects, 1u);
  EXPECT_EQ(h.dropped_telegrams, 0u);
  EXPECT_EQ(h.checksum_errors, 0u);
  EXPECT_TRUE(pipeline.failures().empty());
}

TEST(Lms4000Driver, DisconnectMidSweepFailsTheSweepAndTheNextOneSucceeds) {
  Lms4000EmulatorParams ep;
  ep.rate_hz = 0;
  ep.drop_after_telegrams = 120;  // the first connection dies 120 profiles into sweep 1
  Lms4000Emulator emulator(SimScan(), ep);
  ASSERT_TRUE(emulator.Start().ok());
  SweepParams sweep = TestSweep();
  sweep.expected_profiles = testing::kProfiles;
  Pipeline pipeline(emulator.port(), sweep);
  ASSERT_TRUE(pipeline.Start().ok());
  ASSERT_TRUE(pipeline.WaitForScans(1));
  pipeline.driver().Stop();

  const auto failures = pipeline.failures();
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_EQ(failures[0].code(), StatusCode::kUnavailable) << failures[0].ToString();
  EXPECT_NE(failures[0].message().find("after 120 profiles"), std::string::npos)
      << failures[0].message();
  ASSERT_FALSE(pipeline.interruptions().empty());
  const auto scans = pipeline.scans();
  ASSERT_GE(scans.size(), 1u);
  EXPECT_EQ(scans[0].rows(), testing::kProfiles);  // no partial scan was published
  ExpectMatchesSim(scans[0], SimScan());
  const Lms4000DriverHealth h = pipeline.driver().health();
  EXPECT_GE(h.connects, 2u);
  EXPECT_GE(h.disconnects, 1u);
  EXPECT_EQ(emulator.stats().drops, 1u);
}

TEST(Lms4000Driver, CorruptedFramesAreCountedAndSkipped) {
  Lms4000EmulatorParams ep;
  ep.rate_hz = 0;
  ep.corrupt_every = 7;  // telegrams 7, 14, ..., 196 of the first sweep: rows 6, 13, ..., 195
  Lms4000Emulator emulator(SimScan(), ep);
  ASSERT_TRUE(emulator.Start().ok());
  Pipeline pipeline(emulator.port(), TestSweep());  // any profile count
  ASSERT_TRUE(pipeline.Start().ok());
  ASSERT_TRUE(pipeline.WaitForScans(1));
  pipeline.driver().Stop();

  // The lost profiles leave empty rows at their place; every other row stays where the
  // simulator put it (before, each loss shifted the rest of the sweep up by a row).
  const Scan scan = pipeline.scans().front();
  ASSERT_EQ(scan.rows(), testing::kProfiles);
  ExpectMatchesSim(scan, SimScan());
  const size_t cols = static_cast<size_t>(scan.cols());
  for (int k = 0; k < testing::kProfiles; ++k) {
    const ProfileInfo& info = scan.profiles[static_cast<size_t>(k)];
    const ProfileInfo& sim = SimScan().profiles[static_cast<size_t>(k)];
    EXPECT_NEAR(info.sweep_angle_rad, sim.sweep_angle_rad, 1e-6) << "row " << k;
    if (k % 7 != 6) {
      EXPECT_EQ(info.encoder_ticks, sim.encoder_ticks) << "row " << k;
      continue;
    }
    EXPECT_EQ(info.host_time_us, 0) << "row " << k << " is a lost profile";
    size_t valid = 0;
    for (size_t c = 0; c < cols; ++c) valid += scan.IsValid(static_cast<size_t>(k) * cols + c);
    EXPECT_EQ(valid, 0u) << "row " << k;
  }
  const SweepCompleteness done = pipeline.completeness().front();
  EXPECT_EQ(done.rows, testing::kProfiles);
  EXPECT_EQ(done.missing, testing::kProfiles / 7);
  EXPECT_EQ(done.longest_gap_profiles, 1);
  EXPECT_NEAR(done.longest_gap, 62.0 / (testing::kProfiles - 1), 1e-3);
  EXPECT_EQ(done.lost_telegrams, static_cast<uint64_t>(testing::kProfiles / 7));
  const Lms4000DriverHealth h = pipeline.driver().health();
  EXPECT_GE(h.checksum_errors, static_cast<uint64_t>(testing::kProfiles / 7));
  // Every skipped frame shows up as a gap of the telegram counter (the last may be pending).
  EXPECT_LE(h.dropped_telegrams, h.checksum_errors);
  EXPECT_GE(h.dropped_telegrams + 1, h.checksum_errors);
  EXPECT_EQ(h.parse_errors, 0u);
}

TEST(Lms4000Driver, ABurstOfDroppedTelegramsIsOneGapAtItsPlace) {
  Lms4000EmulatorParams ep;
  ep.rate_hz = 0;
  ep.drop_burst = 60;  // rows 70..129 of every pass
  Lms4000Emulator emulator(SimScan(), ep);
  ASSERT_TRUE(emulator.Start().ok());
  Pipeline pipeline(emulator.port(), TestSweep());
  ASSERT_TRUE(pipeline.Start().ok());
  ASSERT_TRUE(pipeline.WaitForScans(1));
  pipeline.driver().Stop();
  const Scan scan = pipeline.scans().front();
  ASSERT_EQ(scan.rows(), testing::kProfiles);
  EXPECT_EQ(ExpectMatchesSim(scan, SimScan()), testing::kProfiles - 60);
  for (int k = 70; k < 130; ++k) EXPECT_EQ(scan.profiles[static_cast<size_t>(k)].host_time_us, 0);
  const SweepCompleteness c = pipeline.completeness().front();
  EXPECT_EQ(c.missing, 60);
  EXPECT_EQ(c.longest_gap_profiles, 60);
  EXPECT_NEAR(c.longest_gap, 60 * 62.0 / (testing::kProfiles - 1), 1e-3);
  EXPECT_EQ(c.lost_telegrams, 60u);
  EXPECT_EQ(pipeline.driver().health().checksum_errors, 0u);
  EXPECT_GE(emulator.stats().dropped, 60u);
}

TEST(Lms4000Driver, RandomDropsAndBadChecksumsAreSeededAndAllAccountedFor) {
  auto run = [](uint64_t seed) {
    Lms4000EmulatorParams ep;
    ep.rate_hz = 0;
    ep.drop_fraction = 0.2;
    ep.corrupt_fraction = 0.1;
    ep.fault_seed = seed;
    Lms4000Emulator emulator(SimScan(), ep);
    EXPECT_TRUE(emulator.Start().ok());
    Pipeline pipeline(emulator.port(), TestSweep());
    EXPECT_TRUE(pipeline.Start().ok());
    EXPECT_TRUE(pipeline.WaitForScans(1));
    pipeline.driver().Stop();
    const Scan scan = pipeline.scans().front();
    EXPECT_EQ(scan.rows(), testing::kProfiles);
    ExpectMatchesSim(scan, SimScan());
    return pipeline.completeness().front();
  };
  const SweepCompleteness a = run(5);
  // About 28 % of 200 lost (0.2 + 0.8 x 0.1); every loss is an empty row and a counter gap.
  EXPECT_GT(a.missing, 35);
  EXPECT_LT(a.missing, 80);
  EXPECT_EQ(a.lost_telegrams, static_cast<uint64_t>(a.missing));
  EXPECT_EQ(a.rows, testing::kProfiles);
  const SweepCompleteness b = run(5);
  EXPECT_EQ(b.missing, a.missing);  // the same seed loses the same telegrams
  EXPECT_EQ(b.longest_gap_profiles, a.longest_gap_profiles);
}

class Lms4000DriverChunking : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(Lms4000DriverChunking, SplitAndMergedFramesGiveTheSameScan) {
  Lms4000EmulatorParams ep;
  ep.rate_hz = 0;
  ep.split_bytes = GetParam().first;
  ep.merge_frames = GetParam().second;
  Lms4000Emulator emulator(SimScan(), ep);
  ASSERT_TRUE(emulator.Start().ok());
  SweepParams sweep = TestSweep();
  sweep.expected_profiles = testing::kProfiles;
  Pipeline pipeline(emulator.port(), sweep);
  ASSERT_TRUE(pipeline.Start().ok());
  ASSERT_TRUE(pipeline.WaitForScans(1));
  pipeline.driver().Stop();
  EXPECT_EQ(ExpectMatchesSim(pipeline.scans().front(), SimScan()), testing::kProfiles);
  EXPECT_EQ(pipeline.driver().health().checksum_errors, 0u);
  EXPECT_EQ(pipeline.driver().health().dropped_telegrams, 0u);
  EXPECT_TRUE(pipeline.failures().empty());
}

// split bytes (0 = whole), frames per write: tiny chunks, a chunk size coprime to the frame
// size, several frames in one write, and both at once.
INSTANTIATE_TEST_SUITE_P(
    Chunks,
    Lms4000DriverChunking,
    ::testing::Values(std::pair{7, 1}, std::pair{997, 1}, std::pair{0, 8}, std::pair{1500, 5}));

TEST(Lms4000Driver, StalledDeviceIsReportedAsTimeout) {
  Lms4000EmulatorParams ep;
  ep.rate_hz = 0;
  ep.stall_after_telegrams = 50;
  ep.stall_ms = 3000;  // far longer than the driver's receive timeout
  Lms4000Emulator emulator(SimScan(), ep);
  ASSERT_TRUE(emulator.Start().ok());
  SweepParams sweep = TestSweep();
  sweep.expected_profiles = testing::kProfiles;
  Pipeline pipeline(emulator.port(), sweep, /*receive_timeout_ms=*/200);
  ASSERT_TRUE(pipeline.Start().ok());
  ASSERT_TRUE(pipeline.WaitForFailures(1));
  const Status failure = pipeline.failures().front();
  EXPECT_EQ(failure.code(), StatusCode::kDeadlineExceeded) << failure.ToString();
  EXPECT_NE(failure.message().find("200 ms"), std::string::npos) << failure.message();
  // The driver reconnects (the emulator notices the close and accepts again) and recovers.
  ASSERT_TRUE(pipeline.WaitForScans(1));
  pipeline.driver().Stop();
  const Lms4000DriverHealth h = pipeline.driver().health();
  EXPECT_GE(h.timeouts, 1u);
  EXPECT_GE(h.connects, 2u);
  EXPECT_EQ(h.last_error.code(), StatusCode::kDeadlineExceeded);
  ExpectMatchesSim(pipeline.scans().front(), SimScan());
}

TEST(Lms4000Driver, NoDeviceGivesConnectFailuresNotACrash) {
  // Bind and close a listener to get a port that refuses connections.
  uint16_t port = 0;
  {
    Lms4000Emulator emulator(SimScan());
    ASSERT_TRUE(emulator.Start().ok());
    port = emulator.port();
  }
  Pipeline pipeline(port, TestSweep());
  ASSERT_TRUE(pipeline.Start().ok());
  // Wait for the health to show two failed attempts (back-off between them).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(kWaitMs);
  while (pipeline.driver().health().connect_failures < 2 &&
         std::chrono::steady_clock::now() < deadline)
    pipeline.driver().WaitForProfiles(1, 20);  // a bounded wait on the driver's condition
  pipeline.driver().Stop();
  const Lms4000DriverHealth h = pipeline.driver().health();
  EXPECT_GE(h.connect_failures, 2u);
  EXPECT_EQ(h.connects, 0u);
  EXPECT_EQ(h.last_error.code(), StatusCode::kUnavailable) << h.last_error.ToString();
  EXPECT_TRUE(pipeline.failures().empty());
}

TEST(SweepAssembler, ClassifiesRawValuesAndNeedsAnEncoder) {
  LmdScanData t;
  t.encoders.push_back({static_cast<uint32_t>(-240000), 0});
  t.channels16.push_back({"DIST1", 0.1F, 0.0F, 550000, 833, {0, 1, 5, 20000, 1}});
  t.channels16.push_back({"RSSI1", 1.0F, 0.0F, 550000, 833, {0, 0xFFFF, 3, 900, 7}});
  auto row = ConvertProfile(t, 42, SweepParams{});
  ASSERT_TRUE(row.ok()) << row.status().ToString();
  EXPECT_EQ(row->status[0], ReturnStatus::kNoEcho);
  EXPECT_EQ(row->status[1], ReturnStatus::kDazzled);
  EXPECT_EQ(row->status[2], ReturnStatus::kInvalid);
  EXPECT_EQ(row->status[3], ReturnStatus::kValid);
  EXPECT_EQ(row->status[4], ReturnStatus::kInvalid);
  EXPECT_TRUE(std::isnan(row->points[0].x));
  EXPECT_EQ(row->intensity[1], 0.0F);  // invalid cells carry intensity 0
  EXPECT_EQ(row->intensity[3], 900.0F);
  EXPECT_EQ(row->info.encoder_ticks, -240000);
  EXPECT_NEAR(row->info.sweep_angle_rad, -24.0 * M_PI / 180, 1e-12);
  EXPECT_EQ(row->info.host_time_us, 42);
  // Beam 3 at device 55.2499 deg = sensor -34.7501 deg, r = 2 m, tilted up by 24 deg.
  const double theta = (55.2499 - 90) * M_PI / 180, phi = -24 * M_PI / 180;
  EXPECT_NEAR(row->points[3].x, 2 * std::cos(theta) * std::cos(phi), 1e-6);
  EXPECT_NEAR(row->points[3].y, 2 * std::sin(theta), 1e-6);
  EXPECT_NEAR(row->points[3].z, -2 * std::cos(theta) * std::sin(phi), 1e-6);
  EXPECT_GT(row->points[3].z, 0);  // negative phi tilts the fan up

  t.encoders.clear();
  EXPECT_EQ(ConvertProfile(t, 0, SweepParams{}).status().code(), StatusCode::kDataLoss);
}

TEST(SweepAssembler, AReversingAxisFailsTheSweepAndInterruptOutsideASweepIsSilent) {
  SweepParams p;
  p.start = 0;
  p.end = 10;
  p.tolerance = 0.5;
  SweepAssembler a(p);
  EXPECT_FALSE(a.Interrupt(Status(StatusCode::kUnavailable, "x")).has_value());
  auto telegram = [](double deg) {
    LmdScanData t;
    t.encoders.push_back({static_cast<uint32_t>(static_cast<int32_t>(deg * 10000)), 0});
    t.channels16.push_back({"DIST1", 0.1F, 0.0F, 550000, 833, {10000}});
    return t;
  };
  EXPECT_FALSE(a.Add(telegram(5), 0).has_value());  // mid-sweep: waits for the start
  EXPECT_FALSE(a.in_sweep());
  EXPECT_FALSE(a.Add(telegram(0), 0).has_value());
  EXPECT_FALSE(a.Add(telegram(4), 0).has_value());
  auto failed = a.Add(telegram(2), 0);  // turned back
  ASSERT_TRUE(failed.has_value());
  EXPECT_FALSE(failed->ok());
  EXPECT_FALSE(a.Add(telegram(0.2), 0).has_value());
  EXPECT_FALSE(a.Add(telegram(5), 0).has_value());
  auto done = a.Add(telegram(9.8), 0);
  ASSERT_TRUE(done.has_value());
  ASSERT_TRUE(done->ok());
  EXPECT_EQ(done->value().rows(), 3);
  EXPECT_EQ(done->value().cols(), 1);
  EXPECT_EQ(a.completed(), 1u);
  EXPECT_EQ(a.failed(), 1u);
}

TEST(SweepAssembler, MissingProfilesLeaveEmptyRowsAtTheirMeasuredAngle) {
  SweepParams p;
  p.start = 0;
  p.end = 20;
  p.tolerance = 0.4;
  SweepAssembler a(p);
  auto telegram = [](double deg, uint16_t counter) {
    LmdScanData t;
    t.telegram_counter = counter;
    t.encoders.push_back({static_cast<uint32_t>(static_cast<int32_t>(deg * 10000)), 0});
    t.channels16.push_back({"DIST1", 0.1F, 0.0F, 550000, 833, {10000}});
    return t;
  };
  // One profile a degree; 3, 4 and 9..13 never arrive, and profile 2 comes 0.1 deg late.
  std::optional<Expected<Scan>> done;
  for (int k = 0; k <= 20; ++k) {
    if (k == 3 || k == 4 || (k >= 9 && k <= 13)) continue;
    done = a.Add(telegram(k == 2 ? 2.1 : k, static_cast<uint16_t>(65530 + k)), 1000 + k);
    if (k < 20) {
      ASSERT_FALSE(done.has_value()) << k;
    }
  }
  ASSERT_TRUE(done.has_value() && done->ok());
  const Scan& scan = done->value();
  ASSERT_EQ(scan.rows(), 21);
  for (int k = 0; k <= 20; ++k) {
    const ProfileInfo& info = scan.profiles[static_cast<size_t>(k)];
    const bool missing = k == 3 || k == 4 || (k >= 9 && k <= 13);
    EXPECT_EQ(scan.IsValid(static_cast<size_t>(k)), !missing) << k;
    EXPECT_EQ(info.host_time_us, missing ? 0 : 1000 + k) << k;
    EXPECT_NEAR(info.sweep_angle_rad * 180 / M_PI, k == 2 ? 2.1 : k, missing ? 0.1 : 1e-9) << k;
  }
  const SweepCompleteness& c = a.last_completeness();
  EXPECT_EQ(c.rows, 21);
  EXPECT_EQ(c.received, 14);
  EXPECT_EQ(c.missing, 7);
  EXPECT_NEAR(c.missing_fraction(), 7.0 / 21, 1e-12);
  EXPECT_EQ(c.longest_gap_profiles, 5);
  EXPECT_NEAR(c.longest_gap, 5.0, 1e-9);
  EXPECT_NEAR(c.step, 1.0, 1e-9);
  EXPECT_EQ(c.lost_telegrams, 7u);  // across the wrap of the 16-bit counter

  // A complete sweep says so.
  for (int k = 0; k <= 20; ++k) done = a.Add(telegram(k, static_cast<uint16_t>(k)), 1);
  ASSERT_TRUE(done.has_value() && done->ok());
  EXPECT_EQ(done->value().rows(), 21);
  EXPECT_EQ(a.last_completeness().missing, 0);
  EXPECT_EQ(a.last_completeness().longest_gap, 0.0);
  EXPECT_EQ(a.last_completeness().lost_telegrams, 0u);
}

TEST(SweepAssembler, DeviceClockIsUnwrappedAcrossItsThirtyTwoBitWrap) {
  SweepParams p;
  p.start = 0;
  p.end = 10;
  p.tolerance = 0.5;
  SweepAssembler a(p);
  auto telegram = [](double deg, uint32_t device_us) {
    LmdScanData t;
    t.encoders.push_back({static_cast<uint32_t>(static_cast<int32_t>(deg * 10000)), 0});
    t.channels16.push_back({"DIST1", 0.1F, 0.0F, 550000, 833, {10000}});
    t.time_since_startup_us = device_us;
    return t;
  };
  // 71.6 min after start-up the 32-bit microsecond clock wraps in the middle of a sweep.
  EXPECT_FALSE(a.Add(telegram(0, 4294966000u), 0).has_value());
  EXPECT_FALSE(a.Add(telegram(5, 4294967000u), 0).has_value());
  auto done = a.Add(telegram(10, 704u), 0);
  ASSERT_TRUE(done.has_value() && done->ok());
  const auto& prof = done->value().profiles;
  ASSERT_EQ(prof.size(), 3u);
  EXPECT_EQ(prof[0].device_time_us, 4294966000);
  EXPECT_EQ(prof[1].device_time_us, 4294967000);
  EXPECT_EQ(prof[2].device_time_us, 4294967296 + 704);
  EXPECT_GT(prof[2].device_time_us, prof[1].device_time_us);
  // A lost connection (maybe a device restart) starts the unwrapping afresh.
  a.Interrupt(Status(StatusCode::kUnavailable, "closed"));
  EXPECT_FALSE(a.Add(telegram(0, 100u), 0).has_value());
  EXPECT_FALSE(a.Add(telegram(5, 2000u), 0).has_value());
  done = a.Add(telegram(10, 3000u), 0);
  ASSERT_TRUE(done.has_value() && done->ok());
  EXPECT_EQ(done->value().profiles.front().device_time_us, 100);
}

TEST(SweepAssembler, ConstantSpeedAxisNeedsNoEncoder) {
  SweepParams p;
  p.start = -24;
  p.end = 38;
  p.speed = 31;  // deg/s: 62 deg in 2 s, 1200 profiles at 600 Hz
  p.tolerance = 0.04;
  ASSERT_TRUE(p.Validate().ok());
  SweepAssembler a(p);
  auto telegram = [](uint32_t device_us) {
    LmdScanData t;  // no encoder block
    t.channels16.push_back({"DIST1", 0.1F, 0.0F, 550000, 833, {10000}});
    t.time_since_startup_us = device_us;
    return t;
  };
  std::optional<Expected<Scan>> done;
  int k = 0;
  for (; k < 1300 && !done; ++k) {
    done = a.Add(telegram(1'000'000 + static_cast<uint32_t>(std::lround(k * 1e6 / 600))), 0);
  }
  ASSERT_TRUE(done.has_value());
  ASSERT_TRUE(done->ok()) << done->status().ToString();
  const Scan& scan = done->value();
  EXPECT_EQ(k, scan.rows());
  EXPECT_NEAR(scan.rows(), 1200, 1);
  EXPECT_NEAR(scan.profiles.front().sweep_angle_rad, -24 * M_PI / 180, 1e-9);
  EXPECT_NEAR(scan.profiles[600].sweep_angle_rad, (-24 + 31.0) * M_PI / 180, 1e-4);
  EXPECT_EQ(scan.profiles[600].encoder_ticks, 0);
  // The next profile opens the next sweep at `start` again.
  EXPECT_FALSE(a.Add(telegram(3'100'000), 0).has_value());
  EXPECT_TRUE(a.in_sweep());
  // A speed pointing away from `end` is refused.
  p.speed = -31;
  EXPECT_FALSE(p.Validate().ok());
}

TEST(SweepAssembler, LinearAxisAndAShortSweepFails) {
  SweepParams p;
  p.axis = SweepParams::Axis::kLinear;
  p.ticks_per_unit = 10000;  // ticks per metre
  p.start = 0.0;
  p.end = 1.0;
  p.tolerance = 0.05;
  p.expected_profiles = 3;
  SweepAssembler a(p);
  auto telegram = [](double m) {
    LmdScanData t;
    t.encoders.push_back({static_cast<uint32_t>(static_cast<int32_t>(m * 10000)), 0});
    // Beam 0 at device 90 deg = sensor 0 deg: straight ahead, 2 m.
    t.channels16.push_back({"DIST1", 0.1F, 0.0F, 900000, 833, {20000}});
    return t;
  };
  EXPECT_FALSE(a.Add(telegram(0.0), 0).has_value());
  auto short_sweep = a.Add(telegram(1.0), 0);  // 2 profiles, 3 expected
  ASSERT_TRUE(short_sweep.has_value());
  EXPECT_FALSE(short_sweep->ok());
  EXPECT_NE(short_sweep->status().message().find("expected_profiles = 3"), std::string::npos)
      << short_sweep->status().message();
  EXPECT_FALSE(a.Add(telegram(0.0), 0).has_value());
  EXPECT_FALSE(a.Add(telegram(0.5), 0).has_value());
  auto done = a.Add(telegram(1.0), 0);
  ASSERT_TRUE(done.has_value() && done->ok());
  const Scan& scan = done->value();
  EXPECT_EQ(scan.rows(), 3);
  EXPECT_NEAR((*scan.points)[1].x, 2.0, 1e-6);
  EXPECT_NEAR((*scan.points)[1].y, 0.0, 1e-6);
  EXPECT_NEAR((*scan.points)[1].z, 0.5, 1e-6);
  EXPECT_NEAR(scan.profiles[1].sweep_position_m, 0.5, 1e-9);
  EXPECT_TRUE(std::isnan(scan.profiles[1].sweep_angle_rad));
}

}  // namespace
}  // namespace stevedore::sensors::lms4000
