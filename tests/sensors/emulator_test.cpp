#include "sensors/lms4000/emulator.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "sensors/lms4000/cola_b.hpp"
#include "sensors/lms4000/lmd_scandata.hpp"
#include "tests/support/lms4000_test_support.hpp"

namespace stevedore::sensors::lms4000 {
namespace {

using testing::RawClient;
using testing::SimScan;

TEST(Lms4000Emulator, DefaultParamsValidate) {
  EXPECT_TRUE(Lms4000EmulatorParams{}.Validate().ok());
  Lms4000EmulatorParams p;
  p.merge_frames = 0;
  EXPECT_EQ(p.Validate().message(), "emulator.merge_frames = 0, must be >= 1");
  p = {};
  p.rate_hz = -1;
  EXPECT_FALSE(p.Validate().ok());
  p = {};
  p.drop_fraction = 1.5;
  EXPECT_EQ(p.Validate().message(), "emulator.drop_fraction = 1.500000, must be in [0, 1]");
  p = {};
  p.drop_burst_row = -2;
  EXPECT_FALSE(p.Validate().ok());
}

TEST(Lms4000Emulator, RejectsScanWithoutProfiles) {
  Lms4000Emulator emulator(Scan::Organised(3, 5));
  EXPECT_EQ(emulator.Start().code(), StatusCode::kInvalidArgument);
}

TEST(Lms4000Emulator, AnswersTheStartUpCommandsLikeTheDevice) {
  ASSERT_GT(SimScan().rows(), 0);
  Lms4000Emulator emulator(SimScan());
  ASSERT_TRUE(emulator.Start().ok());
  ASSERT_NE(emulator.port(), 0);
  RawClient client(emulator.port());
  ASSERT_TRUE(client.connected());

  // Configuration before login is refused with SOPAS error 1 (access denied).
  Reply r = client.Ask(BuildCommandPayload("sWN", "LMDscandatacfg", std::vector<uint8_t>{1, 0}));
  EXPECT_EQ(r.kind, ReplyKind::kError);
  EXPECT_EQ(r.error_code, 1);

  r = client.Ask(SetAccessModePayload(3, 0x12345678));  // wrong password
  EXPECT_EQ(r.kind, ReplyKind::kMethodAnswer);
  ASSERT_EQ(r.arguments.size(), 1u);
  EXPECT_EQ(r.arguments[0], 0);

  r = client.Ask(SetAccessModePayload());
  EXPECT_EQ(r.kind, ReplyKind::kMethodAnswer);
  EXPECT_EQ(r.name, "SetAccessMode");
  ASSERT_EQ(r.arguments.size(), 1u);
  EXPECT_EQ(r.arguments[0], 1);

  r = client.Ask(BuildCommandPayload("sRN", "LMPoutputRange"));
  EXPECT_EQ(r.kind, ReplyKind::kReadAnswer);
  ASSERT_EQ(r.arguments.size(), 14u);  // status u16, step u32, start i32, stop i32
  EXPECT_EQ(r.arguments[5], 0x41);     // step 833 = 0x0341
  r = client.Ask(BuildCommandPayload("sWN", "LMPoutputRange", r.arguments));
  EXPECT_EQ(r.kind, ReplyKind::kWriteAnswer);
  r = client.Ask(BuildCommandPayload("sWN", "LMDscandatacfg", std::vector<uint8_t>{1, 0}));
  EXPECT_EQ(r.kind, ReplyKind::kWriteAnswer);
  EXPECT_EQ(r.name, "LMDscandatacfg");
  r = client.Ask(StartMeasurementPayload());
  EXPECT_EQ(r.kind, ReplyKind::kMethodAnswer);
  ASSERT_EQ(r.arguments.size(), 1u);
  EXPECT_EQ(r.arguments[0], 0);
  r = client.Ask(RunPayload());
  EXPECT_EQ(r.name, "Run");
  ASSERT_EQ(r.arguments.size(), 1u);
  EXPECT_EQ(r.arguments[0], 1);

  r = client.Ask(BuildCommandPayload("sMN", "NoSuchMethod"));
  EXPECT_EQ(r.kind, ReplyKind::kError);
  EXPECT_EQ(r.error_code, 2);
  r = client.Ask(BuildCommandPayload("sRN", "NoSuchVariable"));
  EXPECT_EQ(r.kind, ReplyKind::kError);
  EXPECT_EQ(r.error_code, 3);

  r = client.Ask(ScanDataEventPayload(true));
  EXPECT_EQ(r.kind, ReplyKind::kEventAnswer);
  ASSERT_EQ(r.arguments.size(), 1u);
  EXPECT_EQ(r.arguments[0], 1);
  EXPECT_EQ(emulator.stats().unknown_commands, 2u);
}

TEST(Lms4000Emulator, StreamsOneTelegramPerRowWithTheDeviceLayout) {
  const Scan& sim = SimScan();
  ASSERT_GT(sim.rows(), 0);
  Lms4000EmulatorParams params;
  params.rate_hz = 0;
  Lms4000Emulator emulator(sim, params);
  ASSERT_TRUE(emulator.Start().ok());
  RawClient client(emulator.port());
  ASSERT_TRUE(client.connected());
  ASSERT_EQ(client.Ask(ScanDataEventPayload(true)).kind, ReplyKind::kEventAnswer);

  for (int k = 0; k < 3; ++k) {
    auto bytes = client.Next();
    ASSERT_FALSE(bytes.empty());
    auto t = ParseLmdScanData(bytes);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    EXPECT_EQ(t->command_type, "sSN");
    EXPECT_EQ(t->telegram_counter, k);
    EXPECT_EQ(t->scan_counter, k);
    EXPECT_EQ(t->scan_frequency, 60000u);
    const ProfileInfo& info = sim.profiles[static_cast<size_t>(k)];
    EXPECT_EQ(t->time_since_startup_us, static_cast<uint32_t>(info.device_time_us));
    ASSERT_EQ(t->encoders.size(), 1u);
    EXPECT_EQ(static_cast<int32_t>(t->encoders[0].position_ticks), info.encoder_ticks);
    const LmdChannel16* dist = t->FindChannel16("DIST1");
    const LmdChannel16* rssi = t->FindChannel16("RSSI1");
    ASSERT_NE(dist, nullptr);
    ASSERT_NE(rssi, nullptr);
    EXPECT_EQ(dist->data.size(), 841u);
    EXPECT_EQ(dist->start_angle, 550000);
    EXPECT_EQ(dist->angular_step, 833);
    EXPECT_FLOAT_EQ(dist->scale, 0.1F);
    int valid = 0;
    for (size_t c = 0; c < dist->data.size(); ++c) {
      const size_t i = static_cast<size_t>(k) * 841 + c;
      if (!sim.IsValid(i)) {
        EXPECT_EQ(dist->data[c], 0) << "col " << c;
        EXPECT_EQ(rssi->data[c], 0) << "col " << c;
        continue;
      }
      ++valid;
      const auto& p = (*sim.points)[i];
      const double range_mm =
          std::sqrt(double{p.x} * p.x + double{p.y} * p.y + double{p.z} * p.z) * 1e3;
      EXPECT_NEAR(dist->data[c] * 0.1, range_mm, 0.05 + 1e-3) << "col " << c;
      EXPECT_EQ(rssi->data[c], sim.intensity[i]) << "col " << c;
    }
    EXPECT_GT(valid, 0);
  }
}

TEST(Lms4000Emulator, CorruptsEveryNthChecksumAndDropsTheConnection) {
  Lms4000EmulatorParams params;
  params.rate_hz = 0;
  params.corrupt_every = 4;
  params.drop_after_telegrams = 10;
  Lms4000Emulator emulator(SimScan(), params);
  ASSERT_TRUE(emulator.Start().ok());
  RawClient client(emulator.port());
  ASSERT_EQ(client.Ask(ScanDataEventPayload(true)).kind, ReplyKind::kEventAnswer);
  int telegrams = 0;
  while (!client.Next().empty()) ++telegrams;  // ends when the emulator closes
  EXPECT_EQ(telegrams, 10 - 2);                // telegrams 4 and 8 fail their checksum
  EXPECT_EQ(client.framer_stats().bad_checksums, 2u);
  EXPECT_EQ(emulator.stats().drops, 1u);
  EXPECT_EQ(emulator.stats().corrupted, 2u);
}

TEST(Lms4000Emulator, StopsWhileAClientIsConnected) {
  Lms4000Emulator emulator(SimScan(), Lms4000EmulatorParams{.rate_hz = 0});
  ASSERT_TRUE(emulator.Start().ok());
  RawClient client(emulator.port());
  ASSERT_EQ(client.Ask(ScanDataEventPayload(true)).kind, ReplyKind::kEventAnswer);
  ASSERT_TRUE(emulator.WaitForTelegrams(1, 5000));
  emulator.Stop();  // the client never reads: the emulator must not block in send()
  emulator.Stop();
  SUCCEED();
}

}  // namespace
}  // namespace stevedore::sensors::lms4000
