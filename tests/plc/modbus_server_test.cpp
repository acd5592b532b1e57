// The real ModbusServer on a loopback port, driven by a libmodbus client (the PLC) and by raw
// sockets where the exact bytes on the wire matter.
#include "plc/modbus_server.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <atomic>
#include <cmath>
#include <thread>

#include "plc/codec.hpp"
#include "tests/support/fake_backend.hpp"
#include "tests/support/modbus_test_client.hpp"

namespace stevedore::plc {
namespace {

using testing::At;
using testing::FakeBackend;
using testing::PlcClient;
using testing::RawSocket;
using testing::ReadRequest;

ModbusServerConfig LoopbackConfig() {
  ModbusServerConfig c;
  c.listen_host = "127.0.0.1";
  c.listen_port = 0;
  return c;
}

std::unique_ptr<ModbusServer> StartServer(PlcBackend* backend,
                                          ModbusServerConfig config = LoopbackConfig()) {
  auto s = ModbusServer::Start(config, backend);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? std::move(*s) : nullptr;
}

/// The pose slots an independent encoder would write: round half away from zero of um / mdeg.
PoseSlots ExpectedSlots(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d abc = ZyxFromRotation(T.linear()) * (180000.0 / M_PI);
  const Eigen::Vector3d t = T.translation() * 1e6;
  return {static_cast<int32_t>(std::llround(t.x())),
          static_cast<int32_t>(std::llround(t.y())),
          static_cast<int32_t>(std::llround(t.z())),
          static_cast<int32_t>(std::llround(abc[0])),
          static_cast<int32_t>(std::llround(abc[1])),
          static_cast<int32_t>(std::llround(abc[2])),
          0};
}

TEST(ModbusServerConfigTest, DefaultsValidateAndErrorsNameTheField) {
  EXPECT_TRUE(ModbusServerConfig{}.Validate().ok());
  ModbusServerConfig c;
  c.listen_port = 70000;
  EXPECT_NE(c.Validate().message().find("modbus.listen_port = 70000"), std::string::npos);
  c = {};
  c.listen_host = "plc.local";
  EXPECT_NE(c.Validate().message().find("listen_host"), std::string::npos);
  c = {};
  c.max_connections = 0;
  EXPECT_NE(c.Validate().message().find("max_connections"), std::string::npos);
  c = {};
  c.handshake.objects_per_page = 0;
  EXPECT_NE(c.Validate().message().find("objects_per_page"), std::string::npos);
  c = {};
  c.frame_timeout_ms = 0;
  EXPECT_NE(c.Validate().message().find("modbus.frame_timeout_ms = 0"), std::string::npos);
  c = {};
  c.evict_idle_ms = -1;
  EXPECT_NE(c.Validate().message().find("modbus.evict_idle_ms"), std::string::npos);
  for (const char* bad : {"plc.local", "10.0.0.0/33", "10.0.0.0/", "10.0.0.1/x", ""}) {
    c = {};
    c.allowed_peers = {"10.0.0.5", bad};
    EXPECT_NE(c.Validate().message().find("modbus.allowed_peers: '" + std::string(bad) + "'"),
              std::string::npos)
        << bad;
  }
  c = {};
  c.allowed_peers = {"10.0.0.5", "192.168.0.0/16", "0.0.0.0/0"};
  EXPECT_TRUE(c.Validate().ok());
}

TEST(ModbusServerConfigTest, ListenAddressFromHostPort) {
  ModbusServerConfig c;
  ASSERT_TRUE(SetListenAddress("127.0.0.1:1502", &c).ok());
  EXPECT_EQ(c.listen_host, "127.0.0.1");
  EXPECT_EQ(c.listen_port, 1502);
  EXPECT_TRUE(c.Validate().ok());
  ASSERT_TRUE(SetListenAddress("0.0.0.0:99999", &c).ok());
  EXPECT_FALSE(c.Validate().ok()) << "port range is Validate's job";
  for (const char* bad : {"", "502", ":502", "host:", "127.0.0.1:x", "127.0.0.1:-1"})
    EXPECT_FALSE(SetListenAddress(bad, &c).ok()) << bad;
}

TEST(ModbusServerConfigTest, FrameNamesRoundTrip) {
  for (Frame f : {Frame::kSensor, Frame::kRobotBase}) EXPECT_EQ(*ParseFrame(FrameName(f)), f);
  EXPECT_FALSE(ParseFrame("world").ok());
  // No container calibration exists to express poses in: the name is refused, not accepted
  // and then answered in another frame.
  EXPECT_EQ(ParseFrame("container").status().message(),
            "frame 'container', must be sensor or robot_base");
}

TEST(ModbusServerTest, BusyPortIsUnavailable) {
  FakeBackend backend;
  auto first = StartServer(&backend);
  ModbusServerConfig c = LoopbackConfig();
  c.listen_port = first->port();
  auto second = ModbusServer::Start(c, &backend);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), StatusCode::kUnavailable);
}

TEST(ModbusServerTest, FullHandshakeCycleAndPosesToTheMicrometre) {
  FakeBackend backend(6);
  auto server = StartServer(&backend);
  PlcClient plc(server->port());
  ASSERT_TRUE(plc.connected());
  backend.Hold();
  ASSERT_TRUE(plc.Command(Command::kCaptureDetect, 1, 2));
  auto v = plc.PollUntil([](const auto& b) { return At(b, reg::kAckSeq) == 1; });
  EXPECT_TRUE(At(v, reg::kStatusBits) & status_bit::kAck);
  EXPECT_TRUE(At(v, reg::kStatusBits) & status_bit::kBusy);
  EXPECT_EQ(At(v, reg::kState), static_cast<uint16_t>(State::kBusy));
  EXPECT_EQ(At(v, reg::kDoneSeq), 0);
  backend.Release();
  v = plc.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 1; });
  EXPECT_EQ(At(v, reg::kState), static_cast<uint16_t>(State::kDoneOk));
  EXPECT_EQ(At(v, reg::kResultCode), static_cast<uint16_t>(ResultCode::kOk));
  EXPECT_TRUE(At(v, reg::kStatusBits) & status_bit::kResultValid);
  EXPECT_EQ(At(v, reg::kObjectCount), 6);
  EXPECT_EQ(At(v, reg::kObjectsInPage), 4);
  EXPECT_EQ(At(v, reg::kActiveParameterSet), 2);

  const std::vector<PlcResult> sent = backend.results();
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(GetU32(&v[reg::kResultId - kVisionBlockStart], WordOrder::kAbcd), sent[0].id);
  auto check_page = [&](const std::vector<uint16_t>& b, int first, int count) {
    for (int slot = 0; slot < count; ++slot) {
      const PlcObject& o = sent[0].objects[first + slot];
      EXPECT_EQ(At(b, ObjectAddress(slot, reg::kObjRank)), o.rank);
      EXPECT_EQ(At(b, ObjectAddress(slot, reg::kObjScore)), std::lround(o.score * 1e4));
      const PoseSlots got =
          GetPose(&b[ObjectAddress(slot, reg::kObjPose) - kVisionBlockStart], WordOrder::kAbcd);
      EXPECT_EQ(got, ExpectedSlots(o.pose)) << "object " << first + slot;
      EXPECT_EQ(
          GetI32(&b[ObjectAddress(slot, reg::kObjSize) - kVisionBlockStart], WordOrder::kAbcd),
          std::llround(o.size_m.x() * 1e6));
    }
  };
  check_page(v, 0, 4);

  ASSERT_TRUE(plc.Command(Command::kNextPage, 2));
  v = plc.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 2; });
  EXPECT_EQ(At(v, reg::kPageIndex), 1);
  EXPECT_EQ(At(v, reg::kObjectsInPage), 2);
  EXPECT_EQ(At(v, reg::kObjectsRemaining), 0);
  check_page(v, 4, 2);
  EXPECT_EQ(At(v, ObjectAddress(2, reg::kObjRank)), 0);

  ASSERT_TRUE(plc.Write(reg::kResultAckSeq, {At(v, reg::kResultSeq)}));
  v = plc.PollUntil(
      [](const auto& b) { return !(At(b, reg::kStatusBits) & status_bit::kResultValid); });
  EXPECT_EQ(At(v, reg::kState), static_cast<uint16_t>(State::kReady));
}

TEST(ModbusServerTest, WireBytesOfA32BitValueAbcdAndCdab) {
  for (WordOrder order : {WordOrder::kAbcd, WordOrder::kCdab}) {
    FakeBackend backend;
    ModbusServerConfig c = LoopbackConfig();
    c.handshake.word_order = order;
    auto server = StartServer(&backend, c);
    PlcResult r;
    r.code = ResultCode::kOk;
    r.id = 0x12345678;
    PlcObject o;
    o.pose.translation() = Eigen::Vector3d(-0.000002, 0, 0);  // -2 um = 0xFFFFFFFE
    r.objects.push_back(o);
    server->PublishResult(r);
    RawSocket sock(server->port());
    ASSERT_TRUE(sock.connected());
    ASSERT_TRUE(sock.Send(ReadRequest(0x0102, reg::kResultId, 2)));
    const std::vector<uint8_t> want_abcd = {0x01, 0x02, 0,    0,    0,    7,   1,
                                            0x03, 4,    0x12, 0x34, 0x56, 0x78};
    const std::vector<uint8_t> want_cdab = {0x01, 0x02, 0,    0,    0,    7,   1,
                                            0x03, 4,    0x56, 0x78, 0x12, 0x34};
    EXPECT_EQ(sock.Recv(13), order == WordOrder::kAbcd ? want_abcd : want_cdab);
    ASSERT_TRUE(sock.Send(ReadRequest(0x0103, ObjectAddress(0, reg::kObjPose), 2)));
    const std::vector<uint8_t> want_x = {0x01, 0x03, 0,    0,    0,    7,   1,
                                         0x03, 4,    0xFF, 0xFF, 0xFF, 0xFE};
    const std::vector<uint8_t> want_x_cdab = {0x01, 0x03, 0,    0,    0,    7,   1,
                                              0x03, 4,    0xFF, 0xFE, 0xFF, 0xFF};
    EXPECT_EQ(sock.Recv(13), order == WordOrder::kAbcd ? want_x : want_x_cdab);
  }
}

TEST(ModbusServerTest, WriteToReadOnlyBlockIsException02AndChangesNothing) {
  FakeBackend backend;
  auto server = StartServer(&backend);
  PlcClient plc(server->port());
  ASSERT_TRUE(plc.connected());
  uint16_t one = 1;
  EXPECT_EQ(modbus_write_register(plc.ctx(), reg::kState, 1), -1);
  EXPECT_EQ(errno, EMBXILADD);
  ASSERT_TRUE(plc.Write(30, {7, 8}));
  // A write straddling the boundary 31/32 is refused as a whole.
  const uint16_t vals[3] = {1, 2, 3};
  EXPECT_EQ(modbus_write_registers(plc.ctx(), 30, 3, vals), -1);
  EXPECT_EQ(errno, EMBXILADD);
  EXPECT_EQ(plc.Read(30, 2), (std::vector<uint16_t>{7, 8}));
  EXPECT_EQ(modbus_write_registers(plc.ctx(), 219, 1, &one), -1);
  EXPECT_EQ(errno, EMBXILADD);
  // Read/write FC23 whose write part hits the read-only block.
  uint16_t out[2];
  EXPECT_EQ(modbus_write_and_read_registers(plc.ctx(), 100, 1, &one, 0, 2, out), -1);
  EXPECT_EQ(errno, EMBXILADD);
  // The test pattern after the vision block is constant and read-only.
  const auto pattern = TestPatternRegisters(WordOrder::kAbcd);
  EXPECT_EQ(plc.Read(kTestPatternStart, kTestPatternSize),
            std::vector<uint16_t>(pattern.begin(), pattern.end()));
  EXPECT_EQ(modbus_write_registers(plc.ctx(), reg::kTestInt, 1, &one), -1);
  EXPECT_EQ(errno, EMBXILADD);
  // Past the map: also 02; and the connection still serves.
  EXPECT_TRUE(plc.Read(kRegisterCount, 1).empty());
  EXPECT_EQ(errno, EMBXILADD);
  EXPECT_EQ(At(plc.ReadVision(), reg::kInterfaceVersionReg), kInterfaceVersion);
  EXPECT_EQ(server->stats().read_only_rejections, 5u);
}

TEST(ModbusServerTest, OversizeReadIsException03OnTheWire) {
  FakeBackend backend;
  auto server = StartServer(&backend);
  RawSocket sock(server->port());
  ASSERT_TRUE(sock.Send(ReadRequest(9, 100, 126)));
  EXPECT_EQ(sock.Recv(9), (std::vector<uint8_t>{0, 9, 0, 0, 0, 3, 1, 0x83, 0x03}));
  ASSERT_TRUE(sock.Send(ReadRequest(10, 100, 0)));
  EXPECT_EQ(sock.Recv(9), (std::vector<uint8_t>{0, 10, 0, 0, 0, 3, 1, 0x83, 0x03}));
  // Write of 124 registers (limit 123) in a legal-size frame (byte count 246): 03, answered
  // before libmodbus would sleep and flush.
  std::vector<uint8_t> big = {0, 12, 0, 0, 0, 0, 1, 0x10, 0, 0, 0, 124, 246};
  big.resize(big.size() + 246, 0);
  big[4] = static_cast<uint8_t>((big.size() - 6) >> 8);
  big[5] = static_cast<uint8_t>(big.size() - 6);
  ASSERT_TRUE(sock.Send(big));
  EXPECT_EQ(sock.Recv(9), (std::vector<uint8_t>{0, 12, 0, 0, 0, 3, 1, 0x90, 0x03}));
  // A function code nobody implements: 01.
  ASSERT_TRUE(sock.Send({0, 13, 0, 0, 0, 2, 1, 0x41}));
  EXPECT_EQ(sock.Recv(9), (std::vector<uint8_t>{0, 13, 0, 0, 0, 3, 1, 0xC1, 0x01}));
  ASSERT_TRUE(sock.Send(ReadRequest(11, 100, 120)));  // the whole block: fine
  const auto ok = sock.Recv(9 + 240);
  ASSERT_EQ(ok.size(), 249u);
  EXPECT_EQ(ok[8], 240);
  EXPECT_EQ(ok[9] << 8 | ok[10], kInterfaceVersion);
}

TEST(ModbusServerTest, FrameLongerThanTheModbusTcpMaximumClosesTheConnection) {
  // 124 registers with byte count 248: a 261-byte ADU, over Modbus TCP's 260.
  FakeBackend backend;
  auto server = StartServer(&backend);
  RawSocket sock(server->port());
  std::vector<uint8_t> big = {0, 1, 0, 0, 0x00, 0xFF, 1, 0x10, 0, 0, 0, 124, 248};
  big.resize(big.size() + 248, 0);
  ASSERT_TRUE(sock.Send(big));
  EXPECT_TRUE(sock.ClosedByPeer());
  EXPECT_EQ(server->stats().connections_dropped, 1u);
  PlcClient plc(server->port());
  EXPECT_FALSE(plc.ReadVision().empty());
}

TEST(ModbusServerTest, GarbageDropsThatConnectionOnlyAndTruncatedFramesTimeOut) {
  FakeBackend backend;
  auto server = StartServer(&backend);
  PlcClient good(server->port());
  ASSERT_TRUE(good.connected());
  {
    RawSocket bad(server->port());
    ASSERT_TRUE(bad.Send({'G', 'E', 'T', ' ', '/', ' ', 'H', 'T', 'T', 'P', '/', '1', '.', '1',
                          '\r', '\n', '\r', '\n'}));
    EXPECT_TRUE(bad.ClosedByPeer());
  }
  {
    // MBAP length field lying about the PDU size.
    RawSocket bad(server->port());
    std::vector<uint8_t> req = ReadRequest(1, 100, 1);
    req[5] = 60;
    ASSERT_TRUE(bad.Send(req));
    EXPECT_TRUE(bad.ClosedByPeer());
  }
  {
    RawSocket stalled(server->port());
    ASSERT_TRUE(stalled.Send({0, 1, 0, 0, 0, 6, 1, 0x03}));  // then nothing
    EXPECT_TRUE(stalled.ClosedByPeer());
  }
  EXPECT_EQ(At(good.ReadVision(), reg::kInterfaceVersionReg), kInterfaceVersion);
  EXPECT_EQ(server->stats().connections_dropped, 3u);
}

TEST(ModbusServerTest, UnknownCommandIsNackedWithResultCodeNotAFault) {
  FakeBackend backend;
  auto server = StartServer(&backend);
  PlcClient plc(server->port());
  ASSERT_TRUE(plc.Command(static_cast<Command>(77), 5));
  auto v = plc.PollUntil([](const auto& b) { return At(b, reg::kAckSeq) == 5; });
  EXPECT_TRUE(At(v, reg::kStatusBits) & status_bit::kNack);
  EXPECT_EQ(At(v, reg::kResultCode), static_cast<uint16_t>(ResultCode::kUnknownCommand));
  // Still serves commands.
  ASSERT_TRUE(plc.Command(Command::kCaptureDetect, 6));
  v = plc.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 6; });
  EXPECT_EQ(At(v, reg::kResultCode), static_cast<uint16_t>(ResultCode::kOk));
}

TEST(ModbusServerTest, CommandWhileBusyIsNackedBusy) {
  FakeBackend backend;
  auto server = StartServer(&backend);
  PlcClient plc(server->port());
  backend.Hold();
  ASSERT_TRUE(plc.Command(Command::kCaptureDetect, 1));
  plc.PollUntil([](const auto& b) { return At(b, reg::kAckSeq) == 1; });
  ASSERT_TRUE(plc.Command(Command::kCaptureDetect, 2));
  auto v = plc.PollUntil([](const auto& b) { return At(b, reg::kAckSeq) == 2; });
  EXPECT_TRUE(At(v, reg::kStatusBits) & status_bit::kNack);
  EXPECT_TRUE(At(v, reg::kStatusBits) & status_bit::kOverrun);
  EXPECT_EQ(At(v, reg::kResultCode), static_cast<uint16_t>(ResultCode::kBusy));
  backend.Release();
  v = plc.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 1; });
  EXPECT_EQ(backend.results().size(), 1u);
}

TEST(ModbusServerTest, SeqWrapsAt65535OverTheWire) {
  FakeBackend backend;
  auto server = StartServer(&backend);
  PlcClient plc(server->port());
  ASSERT_TRUE(plc.Command(Command::kCaptureDetect, 65535));
  plc.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 65535; });
  ASSERT_TRUE(plc.Command(Command::kCaptureDetect, 0));
  auto v = plc.PollUntil(
      [](const auto& b) { return At(b, reg::kDoneSeq) == 0 && At(b, reg::kResultSeq) == 2; });
  EXPECT_EQ(At(v, reg::kAckSeq), 0);
  EXPECT_EQ(backend.results().size(), 2u);
}

TEST(ModbusServerTest, PlcDisappearingMidCommandFindsTheResultOnReconnect) {
  FakeBackend backend;
  auto server = StartServer(&backend);
  backend.Hold();
  {
    PlcClient plc(server->port());
    ASSERT_TRUE(plc.Command(Command::kCaptureDetect, 9));
    plc.PollUntil([](const auto& b) { return At(b, reg::kAckSeq) == 9; });
  }  // the PLC is gone while the capture runs
  backend.Release();
  PlcClient again(server->port());
  ASSERT_TRUE(again.connected());
  auto v = again.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 9; });
  EXPECT_EQ(At(v, reg::kObjectCount), 6);
  EXPECT_EQ(GetU32(&v[reg::kResultId - kVisionBlockStart], WordOrder::kAbcd),
            backend.results().at(0).id);
}

/// Reconnects until one read succeeds (a PLC's reconnect loop), for up to 10 s.
bool ConnectAndRead(modbus_t* ctx) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  uint16_t v = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    modbus_close(ctx);
    if (modbus_connect(ctx) == 0 &&
        modbus_read_registers(ctx, reg::kInterfaceVersionReg, 1, &v) == 1)
      return v == kInterfaceVersion;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // the PLC's retry period
  }
  return false;
}

TEST(ModbusServerTest, ReconnectAfterDropAndConnectionCap) {
  FakeBackend backend;
  ModbusServerConfig c = LoopbackConfig();
  c.max_connections = 2;
  auto server = StartServer(&backend, c);
  auto a = std::make_unique<PlcClient>(server->port());
  PlcClient b(server->port());
  ASSERT_FALSE(a->ReadVision().empty());
  ASSERT_FALSE(b.ReadVision().empty());
  {
    RawSocket third(server->port());  // over the cap: accepted, then closed
    EXPECT_TRUE(third.ClosedByPeer());
  }
  EXPECT_EQ(server->stats().connections_refused, 1u);
  a->Close();  // the slot frees once the server sees the close
  PlcClient c2(server->port());
  ASSERT_TRUE(ConnectAndRead(c2.ctx()));
  EXPECT_GE(server->stats().connections_accepted, 3u);
  ASSERT_EQ(modbus_connect(a->ctx()), 0);  // the same client reconnects
  EXPECT_TRUE(a->ReadVision().empty()) << "cap is 2: b and c2 hold the slots";
  b.Close();
  EXPECT_TRUE(ConnectAndRead(a->ctx())) << "a retry gets the freed slot";
}

TEST(ModbusServerTest, DescriptorAboveFdSetsizeIsRefusedNotCorrupting) {
  // The service process may hold many descriptors; select() must never see fd >= FD_SETSIZE.
  FakeBackend backend;
  auto server = StartServer(&backend);
  rlimit lim{};
  ::getrlimit(RLIMIT_NOFILE, &lim);
  if (lim.rlim_cur < FD_SETSIZE + 64 && lim.rlim_max >= FD_SETSIZE + 64) {
    lim.rlim_cur = FD_SETSIZE + 64;
    ::setrlimit(RLIMIT_NOFILE, &lim);
  }
  std::vector<int> filler;
  while (true) {
    const int fd = ::dup(0);
    if (fd < 0) break;  // RLIMIT_NOFILE below FD_SETSIZE: the guard cannot be reached
    filler.push_back(fd);
    if (fd >= FD_SETSIZE + 4) break;
  }
  ASSERT_GE(filler.back(), FD_SETSIZE) << "need RLIMIT_NOFILE > " << FD_SETSIZE;
  // Free nothing below FD_SETSIZE: the next accept gets a descriptor above it.
  {
    RawSocket sock(server->port());
    EXPECT_TRUE(sock.ClosedByPeer());
  }
  EXPECT_EQ(server->stats().connections_refused, 1u);
  for (int fd : filler) ::close(fd);
  PlcClient plc(server->port());
  EXPECT_FALSE(plc.ReadVision().empty());
}

TEST(ModbusServerTest, SilentConnectionIsClosedAfterTheIdleTimeout) {
  // A PLC that lost power leaves a half-open socket; it must not hold a slot forever.
  FakeBackend backend;
  ModbusServerConfig c = LoopbackConfig();
  c.idle_timeout_ms = 100;
  c.max_connections = 1;
  auto server = StartServer(&backend, c);
  {
    RawSocket silent(server->port());
    ASSERT_TRUE(silent.connected());
    EXPECT_TRUE(silent.ClosedByPeer());
  }
  EXPECT_EQ(server->stats().connections_dropped, 1u);
  PlcClient plc(server->port());
  EXPECT_FALSE(plc.ReadVision().empty()) << "the slot is free again";
}

TEST(ModbusServerTest, WatchdogFlagRisesAndClearsServerKeepsServing) {
  FakeBackend backend;
  ModbusServerConfig c = LoopbackConfig();
  c.handshake.watchdog_ms = 100;
  auto server = StartServer(&backend, c);
  PlcClient plc(server->port());
  plc.PollUntil(
      [](const auto& b) { return (At(b, reg::kStatusBits) & status_bit::kWatchdogLost) != 0; });
  ASSERT_TRUE(plc.Write(reg::kPlcHeartbeat, {1}));
  auto v = plc.ReadVision();
  EXPECT_FALSE(At(v, reg::kStatusBits) & status_bit::kWatchdogLost);
  ASSERT_TRUE(plc.Command(Command::kCaptureDetect, 1));
  plc.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 1; });
}

TEST(ModbusServerTest, VisionHeartbeatAdvances) {
  FakeBackend backend;
  ModbusServerConfig c = LoopbackConfig();
  c.handshake.heartbeat_period_ms = 10;
  auto server = StartServer(&backend, c);
  PlcClient plc(server->port());
  const uint16_t h0 = At(plc.ReadVision(), reg::kVisionHeartbeat);
  plc.PollUntil([h0](const auto& b) { return At(b, reg::kVisionHeartbeat) != h0; });
}

TEST(ModbusServerTest, RobotPoseIsLatchedWithTheCapture) {
  FakeBackend backend;
  auto server = StartServer(&backend);
  PlcClient plc(server->port());
  std::vector<uint16_t> pose(14);
  PutPose(PoseSlots{100, -200, 300, 1000, 2000, -3000, 0}, WordOrder::kAbcd, pose.data());
  std::vector<uint16_t> block = {1};
  block.insert(block.end(), pose.begin(), pose.end());
  ASSERT_TRUE(plc.Write(reg::kRobotPoseValid, block));
  ASSERT_TRUE(plc.Command(Command::kCaptureDetect, 1));
  plc.PollUntil([](const auto& b) { return At(b, reg::kDoneSeq) == 1; });
  ASSERT_TRUE(server->LatchedRobotPose().has_value());
  EXPECT_EQ(*server->LatchedRobotPose(), (PoseSlots{100, -200, 300, 1000, 2000, -3000, 0}));
}

/// A TCP connection to 127.0.0.1:port from the loopback address `source` (any 127.x works on
/// Linux), so that the allow-list sees another peer; -1 when it cannot connect.
int ConnectFrom(const char* source, uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  inet_pton(AF_INET, source, &a.sin_addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) return ::close(fd), -1;
  a.sin_port = htons(port);
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) return ::close(fd), -1;
  timeval tv{3, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  return fd;
}

/// Sends an FC03 read of the interface version on `fd` and says whether the answer came.
bool AnswersARead(int fd) {
  const std::vector<uint8_t> req = ReadRequest(7, reg::kInterfaceVersionReg, 1);
  if (::send(fd, req.data(), req.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(req.size()))
    return false;
  uint8_t reply[11];
  size_t have = 0;
  while (have < sizeof(reply)) {
    const ssize_t n = ::recv(fd, reply + have, sizeof(reply) - have, 0);
    if (n <= 0) return false;
    have += static_cast<size_t>(n);
  }
  return reply[7] == 0x03 && (reply[9] << 8 | reply[10]) == kInterfaceVersion;
}

TEST(ModbusServerTest, ADrippedFrameDelaysNobodyAndIsDroppedAtItsDeadline) {
  // One byte every 60 ms stays under the 100 ms byte timeout: a server that receives a frame in
  // one blocking call serves nobody else until the frame is complete (22 s for a long drip).
  FakeBackend backend;
  ModbusServerConfig c = LoopbackConfig();
  c.byte_timeout_ms = 100;
  c.frame_timeout_ms = 600;
  auto server = StartServer(&backend, c);
  PlcClient plc(server->port());
  ASSERT_TRUE(plc.connected());
  RawSocket drip(server->port());
  std::atomic<bool> dripping{true};
  std::thread dripper([&] {
    const std::vector<uint8_t> req = ReadRequest(1, 100, 1);
    for (size_t i = 0; i + 1 < req.size() && drip.Send({req[i]}); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(60));
    dripping = false;
  });
  int reads = 0;
  while (dripping && reads < 1000)
    if (!plc.ReadVision().empty()) ++reads;
  dripper.join();
  EXPECT_GE(reads, 5) << "the PLC's reads waited for the dripped frame";
  EXPECT_TRUE(drip.ClosedByPeer()) << "11 bytes over 660 ms: past the 600 ms frame deadline";
  EXPECT_EQ(server->stats().connections_dropped, 1u);
  EXPECT_FALSE(plc.ReadVision().empty());
}

TEST(ModbusServerTest, FunctionsNobodyServesGetException01AndTheConnectionStays) {
  FakeBackend backend;
  auto server = StartServer(&backend);
  RawSocket sock(server->port());
  // 0x00 and 0x07 closed the connection, 0x11 told libmodbus's version, 0x83 and 0xFF came back
  // with a wrapped function code.
  uint16_t tid = 20;
  for (const uint8_t fc : {0x00, 0x07, 0x08, 0x11, 0x2B, 0x41, 0x83, 0xFF}) {
    ++tid;
    const uint8_t hi = static_cast<uint8_t>(tid >> 8), lo = static_cast<uint8_t>(tid);
    ASSERT_TRUE(sock.Send({hi, lo, 0, 0, 0, 2, 1, fc}));
    EXPECT_EQ(sock.Recv(9),
              (std::vector<uint8_t>{hi, lo, 0, 0, 0, 3, 1, static_cast<uint8_t>(fc | 0x80), 0x01}))
        << "function " << int{fc};
  }
  // A read whose PDU stops after the function code: exception 03, not stale bytes as a count.
  ASSERT_TRUE(sock.Send({0, 40, 0, 0, 0, 2, 1, 0x03}));
  EXPECT_EQ(sock.Recv(9), (std::vector<uint8_t>{0, 40, 0, 0, 0, 3, 1, 0x83, 0x03}));
  ASSERT_TRUE(sock.Send(ReadRequest(41, 100, 120)));
  EXPECT_EQ(sock.Recv(9 + 240).size(), 249u);
  EXPECT_EQ(server->stats().connections_dropped, 0u);
}

TEST(ModbusServerTest, AtTheCapANewcomerTakesTheSlotOfTheIdlestConnection) {
  // Idle connections (a forgotten tool, or an attacker) held every slot: the PLC was locked out.
  FakeBackend backend;
  ModbusServerConfig c = LoopbackConfig();
  c.max_connections = 2;
  c.evict_idle_ms = 200;
  auto server = StartServer(&backend, c);
  RawSocket first(server->port());
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  RawSocket second(server->port());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // both idle >= 200 ms now
  PlcClient plc(server->port());
  EXPECT_TRUE(ConnectAndRead(plc.ctx()));
  EXPECT_TRUE(first.ClosedByPeer()) << "the one idle the longest goes";
  EXPECT_EQ(server->stats().connections_evicted, 1u);
  // The next newcomer takes `second`'s slot, never the PLC's, which just read.
  RawSocket third(server->port());
  EXPECT_TRUE(second.ClosedByPeer());
  EXPECT_EQ(server->stats().connections_evicted, 2u);
  EXPECT_FALSE(plc.ReadVision().empty());
}

TEST(ModbusServerTest, AnActiveConnectionIsNeverEvicted) {
  FakeBackend backend;
  ModbusServerConfig c = LoopbackConfig();
  c.max_connections = 1;
  c.evict_idle_ms = 1000;
  auto server = StartServer(&backend, c);
  PlcClient plc(server->port());
  ASSERT_FALSE(plc.ReadVision().empty());
  for (int i = 0; i < 3; ++i) {
    RawSocket newcomer(server->port());
    EXPECT_TRUE(newcomer.ClosedByPeer());
    ASSERT_FALSE(plc.ReadVision().empty());
  }
  EXPECT_EQ(server->stats().connections_refused, 3u);
  EXPECT_EQ(server->stats().connections_evicted, 0u);
}

TEST(ModbusServerTest, OnlyAllowedPeersMayConnect) {
  FakeBackend backend;
  ModbusServerConfig c = LoopbackConfig();
  c.allowed_peers = {"127.0.0.2"};
  auto server = StartServer(&backend, c);
  const int stranger = ConnectFrom("127.0.0.1", server->port());
  ASSERT_GE(stranger, 0);
  EXPECT_FALSE(AnswersARead(stranger));
  ::close(stranger);
  const int plc = ConnectFrom("127.0.0.2", server->port());
  ASSERT_GE(plc, 0);
  EXPECT_TRUE(AnswersARead(plc));
  ::close(plc);
  EXPECT_EQ(server->stats().connections_not_allowed, 1u);
  server.reset();
  c.allowed_peers = {"127.0.0.0/8"};  // a network admits every address in it
  server = StartServer(&backend, c);
  for (const char* source : {"127.0.0.1", "127.0.0.3"}) {
    const int fd = ConnectFrom(source, server->port());
    EXPECT_TRUE(AnswersARead(fd)) << source;
    ::close(fd);
  }
}

}  // namespace
}  // namespace stevedore::plc
