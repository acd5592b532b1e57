// stevedored against clients that hold resources and do nothing with them: upload streams that
// send a header and stop, WatchResults streams that are never read, uploads that are never
// detected. The real binary on loopback, real gRPC clients, each hostile stream on its own
// connection as a hostile client would open them.

#include <gmock/gmock.h>
#include <grpcpp/generic/generic_stub.h>
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "convert.hpp"
#include "grpc/health/v1/health.grpc.pb.h"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "tests/support/daemon.hpp"

namespace stevedore {
namespace {

using testing::Daemon;
using ::testing::HasSubstr;
using testing::WriteConfig;
using Clock = std::chrono::steady_clock;

// A channel of its own (its own TCP connection), as separate hostile clients would have.
std::shared_ptr<grpc::Channel> OwnChannel(const Daemon& d) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetMaxReceiveMessageSize(-1);
  args.SetMaxSendMessageSize(256 << 20);
  return grpc::CreateCustomChannel(d.address(), grpc::InsecureChannelCredentials(), args);
}

std::chrono::system_clock::time_point In(std::chrono::milliseconds ms) {
  return std::chrono::system_clock::now() + ms;
}

// The header of a 2000 x 2000 scan with every attribute: 4 M points, the default
// server.max_points, 28 bytes a point once stored.
v1::ScanChunk BigHeader() {
  v1::ScanChunk c;
  auto* h = c.mutable_header();
  h->set_rows(2000);
  h->set_cols(2000);
  h->set_has_intensity(true);
  h->set_has_rgb(true);
  h->set_has_label(true);
  h->set_has_status(true);
  c.set_first_point(0);
  return c;
}

// An upload stream that has sent its header and nothing else.
struct OpenUpload {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Stevedore::Stub> stub;
  grpc::ClientContext ctx;
  v1::UploadScanResponse resp;
  std::unique_ptr<grpc::ClientWriter<v1::ScanChunk>> writer;
};

std::unique_ptr<OpenUpload> StartUpload(const Daemon& d,
                                        const v1::ScanChunk& first,
                                        std::chrono::seconds deadline = std::chrono::seconds(60)) {
  auto u = std::make_unique<OpenUpload>();
  u->channel = OwnChannel(d);
  u->stub = v1::Stevedore::NewStub(u->channel);
  u->ctx.set_deadline(In(deadline));
  u->writer = u->stub->UploadScan(&u->ctx, &u->resp);
  u->writer->Write(first);
  return u;
}

struct OpenWatch {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Stevedore::Stub> stub;
  grpc::ClientContext ctx;
  std::unique_ptr<grpc::ClientReader<v1::DetectResult>> reader;
};

std::unique_ptr<OpenWatch> StartWatch(const Daemon& d) {
  auto w = std::make_unique<OpenWatch>();
  w->channel = OwnChannel(d);
  w->stub = v1::Stevedore::NewStub(w->channel);
  w->ctx.set_deadline(In(std::chrono::seconds(60)));
  w->reader = w->stub->WatchResults(&w->ctx, v1::WatchResultsRequest());
  return w;
}

grpc::Status Health(const Daemon& d, const std::string& service) {
  auto health = grpc::health::v1::Health::NewStub(d.Channel());
  grpc::ClientContext ctx;
  ctx.set_deadline(In(std::chrono::seconds(10)));
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  grpc::health::v1::HealthCheckResponse resp;
  grpc::Status s = health->Check(&ctx, req, &resp);
  if (s.ok() && resp.status() != grpc::health::v1::HealthCheckResponse::SERVING) {
    return {grpc::StatusCode::UNAVAILABLE, "health: not SERVING"};
  }
  return s;
}

grpc::Status GetStatus(const Daemon& d, v1::ServiceStatus& st) {
  grpc::ClientContext ctx;
  ctx.set_deadline(In(std::chrono::seconds(10)));
  return d.Stub()->GetStatus(&ctx, v1::GetStatusRequest(), &st);
}

// Peak resident set of a process [kB] (VmHWM: it does not fall when memory is freed).
long PeakRssKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

const Scan& SmallScan() {
  static const Scan scan = [] {
    const sim::ScenePreset preset = sim::FindPreset("standard").value();
    sim::SimParams params = sim::ParamsForPreset(preset);
    params.sweep.profiles = 250;
    return sim::Simulate(sim::BuildScene(preset, 5), params, 5).value().scan;
  }();
  return scan;
}

grpc::Status Upload(v1::Stevedore::Stub& stub, const Scan& scan, std::string& id) {
  grpc::ClientContext ctx;
  ctx.set_deadline(In(std::chrono::seconds(30)));
  v1::UploadScanResponse resp;
  auto writer = stub.UploadScan(&ctx, &resp);
  for (const auto& chunk : wire::ScanToChunks(scan, 65536)) {
    if (!writer->Write(chunk)) break;
  }
  writer->WritesDone();
  grpc::Status s = writer->Finish();
  id = resp.scan_id();
  return s;
}

grpc::Status DetectUpload(v1::Stevedore::Stub& stub, const std::string& id) {
  grpc::ClientContext ctx;
  ctx.set_deadline(In(std::chrono::seconds(60)));
  v1::DetectRequest req;
  req.set_scan_id(id);
  v1::DetectResult r;
  return stub.Detect(&ctx, req, &r);
}

TEST(IdleClients, OpenStreamsLeaveTriggerStatusAndHealthReachable) {
  // 70 header-only uploads and 70 unread watchers, more than the 64 threads the server had:
  // every other call must still be served, and the streams beyond the limits are refused at
  // once with the limit's name.
  Daemon d({"--source", "simulator:default"});
  ASSERT_TRUE(d.running()) << d.Log();
  constexpr int kStreams = 70;
  std::vector<std::unique_ptr<OpenUpload>> uploads;
  std::vector<std::unique_ptr<OpenWatch>> watches;
  for (int i = 0; i < kStreams; ++i) {
    uploads.push_back(StartUpload(d, BigHeader()));
    watches.push_back(StartWatch(d));
  }
  v1::ServiceStatus st;
  grpc::Status s = GetStatus(d, st);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_TRUE(Health(d, "").ok());
  EXPECT_TRUE(Health(d, "stevedore.v1.Stevedore").ok());
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(In(std::chrono::seconds(60)));
    v1::DetectResult r;
    s = d.Stub()->Trigger(&ctx, v1::TriggerRequest(), &r);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_GT(r.boxes_size(), 0);
  }
  // The admitted watchers (all from this host: server.max_watch_streams_per_peer, 8) have the
  // trigger's result; the others were refused, naming the limit.
  int admitted = 0;
  for (auto& w : watches) {
    v1::DetectResult seen;
    if (w->reader->Read(&seen)) {
      ++admitted;
      continue;
    }
    s = w->reader->Finish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr("server.max_watch_streams"));
  }
  EXPECT_EQ(admitted, 8);
  // The last upload was refused, naming the limit.
  uploads.back()->writer->WritesDone();
  s = uploads.back()->writer->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << s.error_message();
  EXPECT_THAT(s.error_message(), HasSubstr("server.max_upload_streams"));
  ASSERT_TRUE(GetStatus(d, st).ok());
  EXPECT_GE(st.subscribers(), 1u);
  EXPECT_LT(st.subscribers(), static_cast<uint32_t>(kStreams));
  for (auto& u : uploads) u->ctx.TryCancel();
  for (auto& w : watches) w->ctx.TryCancel();
  EXPECT_EQ(d.Stop(), 0) << d.Log();
}

TEST(IdleClients, OpenReflectionStreamsLeaveGetStatusReachable) {
  // Server reflection is gRPC's own synchronous service: 70 streams that asked once and stay
  // open must not take the threads that GetStatus needs.
  Daemon d({"--source", "simulator:default"});
  ASSERT_TRUE(d.running()) << d.Log();
  grpc::CompletionQueue cq;
  struct Stream {
    std::shared_ptr<grpc::Channel> channel;
    std::unique_ptr<grpc::GenericStub> stub;
    grpc::ClientContext ctx;
    std::unique_ptr<grpc::GenericClientAsyncReaderWriter> rw;
    grpc::ByteBuffer reply;
    grpc::Status status;
  };
  // One operation at a time on the queue: each Next() returns the one just started.
  auto wait = [&cq] {
    void* tag = nullptr;
    bool ok = false;
    EXPECT_TRUE(cq.Next(&tag, &ok));
    return ok;
  };
  // ServerReflectionRequest{list_services: ""}: field 7, length-delimited, empty.
  const char kListServices[] = {0x3a, 0x00};
  grpc::Slice slice(kListServices, sizeof kListServices);
  std::vector<std::unique_ptr<Stream>> streams;
  int answered = 0;
  for (int i = 0; i < 70; ++i) {
    auto st = std::make_unique<Stream>();
    st->channel = OwnChannel(d);
    st->stub = std::make_unique<grpc::GenericStub>(st->channel);
    st->ctx.set_deadline(In(std::chrono::seconds(60)));
    st->rw = st->stub->PrepareCall(
        &st->ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
    st->rw->StartCall(st.get());
    wait();
    grpc::ByteBuffer request(&slice, 1);
    st->rw->Write(request, st.get());
    wait();
    st->rw->Read(&st->reply, st.get());
    if (wait()) ++answered;  // a server thread is now in this stream's handler
    streams.push_back(std::move(st));
  }
  EXPECT_GT(answered, 0);
  v1::ServiceStatus status;
  grpc::Status s = GetStatus(d, status);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_TRUE(Health(d, "").ok());
  for (auto& st : streams) {
    st->ctx.TryCancel();
    st->rw->Finish(&st->status, st.get());
    wait();
  }
  cq.Shutdown();
  void* tag = nullptr;
  bool ok = false;
  while (cq.Next(&tag, &ok)) {
  }
  EXPECT_EQ(d.Stop(), 0) << d.Log();
}

TEST(IdleClients, AnUploadAllocatesAsItsDataArrives) {
  // Four uploads declare 4 M points each (112 MB apiece once filled), send one chunk of 1000
  // points and stop. Their memory is what arrived, not what the headers promise.
  Daemon d({"--source", "simulator:default"});
  ASSERT_TRUE(d.running()) << d.Log();
  v1::ServiceStatus st;
  ASSERT_TRUE(GetStatus(d, st).ok());
  const long before_kb = PeakRssKb(d.pid());
  ASSERT_GT(before_kb, 0);
  v1::ScanChunk data;
  data.set_first_point(0);
  for (int i = 0; i < 1000; ++i) {
    for (int k = 0; k < 3; ++k) data.add_xyz_m(1.0f + 0.001f * static_cast<float>(i));
    data.add_intensity(100.0f);
    data.add_label(1);
  }
  data.set_rgb(std::string(3 * 1000, '\x10'));
  data.set_status(std::string(1000, '\0'));
  std::vector<std::unique_ptr<OpenUpload>> uploads;
  for (int i = 0; i < 4; ++i) {
    uploads.push_back(StartUpload(d, BigHeader()));
    ASSERT_TRUE(uploads.back()->writer->Write(data));
  }
  // A chunk out of order ends each upload: the server has then processed everything before it.
  v1::ScanChunk bad;
  bad.set_first_point(5);
  for (auto& u : uploads) {
    u->writer->Write(bad);
    u->writer->WritesDone();
    grpc::Status s = u->writer->Finish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr("chunk[2].first_point = 5, expected 1000"));
  }
  const long grown_mb = (PeakRssKb(d.pid()) - before_kb) / 1024;
  EXPECT_LT(grown_mb, 64) << "peak RSS grew by " << grown_mb << " MB";
  EXPECT_EQ(d.Stop(), 0) << d.Log();
}

TEST(IdleClients, AStalledUploadIsDroppedAfterTheStallTimeout) {
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_stall";
  Daemon d({"--source", "simulator:default", "--config",
            WriteConfig(dir, "cell.yaml", "server:\n  upload_stall_s: 1\n")});
  ASSERT_TRUE(d.running()) << d.Log();
  // The client's own deadline (10 s) is well beyond the server's stall timeout (1 s).
  auto u = StartUpload(d, BigHeader(), std::chrono::seconds(10));
  // Finish waits for the server's verdict; the client sends nothing more.
  grpc::Status s = u->writer->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << s.error_message();
  EXPECT_THAT(s.error_message(), HasSubstr("server.upload_stall_s = 1"));
  // The service carries on: a complete upload afterwards is stored and detected.
  auto stub = d.Stub();
  std::string id;
  s = Upload(*stub, SmallScan(), id);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_TRUE(DetectUpload(*stub, id).ok());
  EXPECT_EQ(d.Stop(), 0) << d.Log();
}

TEST(IdleClients, DetectReleasesItsUpload) {
  // With the defaults (8 stored uploads, kept 300 s) a 9th upload + detect cycle must work:
  // an upload is released once detected.
  Daemon d({"--source", "simulator:default"});
  ASSERT_TRUE(d.running()) << d.Log();
  auto stub = d.Stub();
  for (int i = 0; i < 9; ++i) {
    std::string id;
    grpc::Status s = Upload(*stub, SmallScan(), id);
    ASSERT_TRUE(s.ok()) << "upload " << i << ": " << s.error_message();
    s = DetectUpload(*stub, id);
    ASSERT_TRUE(s.ok()) << "detect " << i << ": " << s.error_message();
    // Released: a second Detect of the same id names why it is gone.
    if (i == 0) {
      s = DetectUpload(*stub, id);
      EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
      EXPECT_THAT(s.error_message(), HasSubstr("released"));
    }
  }
  v1::ServiceStatus st;
  ASSERT_TRUE(GetStatus(d, st).ok());
  EXPECT_EQ(st.uploads(), 0u);
  EXPECT_EQ(d.Stop(), 0) << d.Log();
}

}  // namespace
}  // namespace stevedore
