// Integration tests of stevedored: the real binary on a loopback port, driven by a real gRPC
// client. Scans come from the simulator; reference results from calling DetectBoxes in the
// test process, so the service is checked against the library it wraps.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <future>
#include <map>
#include <thread>

#include "convert.hpp"
#include "grpc/health/v1/health.grpc.pb.h"
#include "service/engine.hpp"
#include "service/grpc_server.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "tests/support/daemon.hpp"
#include "vision/detect/detect.hpp"
#include "vision/io/scan_io.hpp"

namespace stevedore {
namespace {

using testing::Comparable;
using testing::Daemon;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::WriteConfig;

const Scan& SimScan(const std::string& scene, uint64_t seed, int profiles = 0) {
  static std::map<std::string, Scan> cache;
  const std::string key = scene + "/" + std::to_string(seed) + "/" + std::to_string(profiles);
  auto it = cache.find(key);
  if (it == cache.end()) {
    const sim::ScenePreset preset = sim::FindPreset(scene).value();
    sim::SimParams params = sim::ParamsForPreset(preset);
    if (profiles > 0) params.sweep.profiles = profiles;
    auto r = sim::Simulate(sim::BuildScene(preset, seed), params, seed);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    it = cache.emplace(key, std::move(r.value().scan)).first;
  }
  return it->second;
}

v1::DetectRequest InlineRequest(const Scan& scan) {
  v1::DetectRequest req;
  wire::ScanToProto(scan, req.mutable_scan());
  return req;
}

// `req` with one more "stage.field" = "value" override.
v1::DetectRequest WithOverride(v1::DetectRequest req,
                               const std::string& name,
                               const std::string& value) {
  auto* p = req.add_overrides();
  p->set_name(name);
  p->set_value(value);
  return req;
}

grpc::Status Upload(v1::Stevedore::Stub& stub,
                    const Scan& scan,
                    std::string& id,
                    size_t points_per_chunk = 100000) {
  grpc::ClientContext ctx;
  v1::UploadScanResponse resp;
  auto writer = stub.UploadScan(&ctx, &resp);
  for (const auto& chunk : wire::ScanToChunks(scan, points_per_chunk)) {
    if (!writer->Write(chunk)) break;
  }
  writer->WritesDone();
  grpc::Status s = writer->Finish();
  id = resp.scan_id();
  return s;
}

void ExpectMatchesLibrary(const v1::DetectResult& got, const Scan& scan) {
  const Detection ref = DetectBoxes(scan);
  ASSERT_TRUE(ref.status.ok()) << ref.status.ToString();
  ASSERT_EQ(got.boxes_size(), static_cast<int>(ref.boxes.size()));
  for (int i = 0; i < got.boxes_size(); ++i) {
    const auto& p = got.boxes(i).pose_sensor().position_m();
    EXPECT_NEAR(p.x(), ref.boxes[i].center.x(), 1e-9);
    EXPECT_NEAR(p.y(), ref.boxes[i].center.y(), 1e-9);
    EXPECT_NEAR(p.z(), ref.boxes[i].center.z(), 1e-9);
    EXPECT_NEAR(got.boxes(i).width_m(), ref.boxes[i].width, 1e-9);
  }
}

grpc::Status Status(v1::Stevedore::Stub& stub, v1::ServiceStatus& out) {
  grpc::ClientContext ctx;
  return stub.GetStatus(&ctx, v1::GetStatusRequest(), &out);
}

class ServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // queue_depth 8: the concurrency test sends 8 detections at once.
    const auto dir = std::filesystem::temp_directory_path() / "stevedored_suite";
    const std::string cfg = WriteConfig(dir, "cell.yaml",
                                        "server:\n  queue_depth: 8\n"
                                        "parameter_sets:\n  coarse:\n    watershed:\n"
                                        "      gaussian_px: 5\n");
    daemon_ = new Daemon({"--config", cfg, "--source", "simulator:standard"});
  }
  static void TearDownTestSuite() {
    EXPECT_EQ(daemon_->Stop(), 0) << daemon_->Log();
    delete daemon_;
  }
  void SetUp() override { ASSERT_TRUE(daemon_->running()) << daemon_->Log(); }
  static Daemon* daemon_;
};
Daemon* ServiceTest::daemon_ = nullptr;

TEST_F(ServiceTest, HealthIsServing) {
  auto health = grpc::health::v1::Health::NewStub(daemon_->Channel());
  for (const std::string service : {"", "stevedore.v1.Stevedore"}) {
    grpc::ClientContext ctx;
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse resp;
    ASSERT_TRUE(health->Check(&ctx, req, &resp).ok());
    EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING) << service;
  }
}

TEST_F(ServiceTest, InlineAndChunkedUploadGiveTheSameResultAsTheLibrary) {
  const Scan& scan = SimScan("standard", 7);
  auto stub = daemon_->Stub();
  v1::DetectResult inline_result;
  {
    grpc::ClientContext ctx;
    grpc::Status s = stub->Detect(&ctx, InlineRequest(scan), &inline_result);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  std::string id;
  ASSERT_TRUE(Upload(*stub, scan, id).ok());
  ASSERT_FALSE(id.empty());
  v1::DetectResult upload_result;
  {
    grpc::ClientContext ctx;
    v1::DetectRequest req;
    req.set_scan_id(id);
    grpc::Status s = stub->Detect(&ctx, req, &upload_result);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  EXPECT_GT(inline_result.boxes_size(), 30);
  EXPECT_EQ(Comparable(inline_result).SerializeAsString(),
            Comparable(upload_result).SerializeAsString());
  EXPECT_EQ(inline_result.source(), "inline");
  EXPECT_EQ(upload_result.source(), "upload:" + id);
  EXPECT_GT(upload_result.result_id(), inline_result.result_id());
  ExpectMatchesLibrary(inline_result, scan);
  // Per-stage timings, service stages included.
  std::set<std::string> stages;
  for (const auto& t : inline_result.timing_ms()) stages.insert(t.stage());
  for (const char* s :
       {"normals", "projection", "watershed", "total", "queue_wait", "service_total"}) {
    EXPECT_TRUE(stages.count(s)) << s;
  }
}

TEST_F(ServiceTest, ResultsCarryRefinedPosesAndPicksInTheBaseFrame) {
  const Scan& scan = SimScan("standard", 7);
  auto stub = daemon_->Stub();
  v1::DetectRequest req = InlineRequest(scan);
  // A calibration: the sensor 1 m ahead of the base, turned 90 deg about z.
  const double h = std::sqrt(0.5);
  for (auto [k, v] :
       std::vector<std::pair<std::string, std::string>>{{"calibration.enabled", "true"},
                                                        {"calibration.x_m", "1"},
                                                        {"calibration.qw", std::to_string(h)},
                                                        {"calibration.qz", std::to_string(h)}}) {
    req = WithOverride(std::move(req), k, v);
  }
  grpc::ClientContext ctx;
  v1::DetectResult r;
  ASSERT_TRUE(stub->Detect(&ctx, req, &r).ok());
  ASSERT_GT(r.picks_size(), 0);
  EXPECT_TRUE(r.has_base());
  ASSERT_EQ(r.pick_order_size(), r.picks_size());
  std::map<uint32_t, const v1::Box*> boxes;
  for (const auto& b : r.boxes()) {
    EXPECT_TRUE(b.refined());
    EXPECT_GT(b.confidence(), 0.0);
    EXPECT_LE(b.confidence(), 1.0);
    boxes[b.id()] = &b;
  }
  for (int i = 0; i < r.picks_size(); ++i) {
    const v1::PickTarget& p = r.picks(i);
    EXPECT_EQ(p.rank(), static_cast<uint32_t>(i + 1));
    EXPECT_EQ(p.box_id(), r.pick_order(i));
    ASSERT_TRUE(boxes.count(p.box_id()));
    EXPECT_EQ(boxes[p.box_id()]->pick_rank(), p.rank());
    ASSERT_TRUE(p.has_base());
    // p_base = R_z(90) p_sensor + (1, 0, 0): (x, y, z) -> (1 - y, x, z).
    const auto& s = p.pose_sensor().position_m();
    const auto& b = p.pose_base().position_m();
    EXPECT_NEAR(b.x(), 1 - s.y(), 1e-6);
    EXPECT_NEAR(b.y(), s.x(), 1e-6);
    EXPECT_NEAR(b.z(), s.z(), 1e-6);
    EXPECT_EQ(p.euler_convention(), "zyx_kuka_abc");
    EXPECT_EQ(p.euler_deg_size(), 3);
    EXPECT_NEAR(p.size_m().x(), boxes[p.box_id()]->width_m(), 1e-12);
  }
  // The boxes not offered say why.
  for (const auto& b : r.boxes()) {
    if (b.pick_rank() == 0) {
      EXPECT_FALSE(b.not_pickable_reason().empty()) << b.id();
    }
  }
}

// An unknown depth is absent from the result (and so from its JSON mapping), never "NaN": a
// client that reads depth_m without asking has_depth_m() gets 0, not a NaN it may not check.
TEST_F(ServiceTest, AnUnknownDepthIsAbsentNotNaN) {
  const Scan& scan = SimScan("standard", 7);
  auto stub = daemon_->Stub();
  grpc::ClientContext ctx;
  v1::DetectResult r;
  ASSERT_TRUE(stub->Detect(&ctx, InlineRequest(scan), &r).ok());
  int unknown = 0, known = 0;
  for (const auto& b : r.boxes()) {
    if (b.has_depth_m()) {
      ++known;
      EXPECT_TRUE(std::isfinite(b.depth_m())) << b.id();
      EXPECT_NE(b.depth_source(), "unknown") << b.id();
    } else {
      ++unknown;
      EXPECT_EQ(b.depth_source(), "unknown") << b.id();
    }
  }
  EXPECT_GT(unknown, 0) << "the default wall's fronts show no top or side face";
  // A measured (or catalogue) depth is present, with its value.
  Detection det = DetectBoxes(scan);
  ASSERT_TRUE(det.status.ok());
  ASSERT_GE(det.boxes.size(), 2u);
  det.boxes[0].depth_m = 0.3, det.boxes[0].depth_source = "catalogue";
  v1::DetectResult msg;
  wire::DetectionToProto(det, scan, {}, &msg);
  ASSERT_TRUE(msg.boxes(0).has_depth_m());
  EXPECT_EQ(msg.boxes(0).depth_m(), 0.3);
  EXPECT_FALSE(msg.boxes(1).has_depth_m()) << known << " boxes had a depth";
}

TEST_F(ServiceTest, PointLabelsOnlyWhenAsked) {
  const Scan& scan = SimScan("standard", 3, 300);
  auto stub = daemon_->Stub();
  v1::DetectRequest req = InlineRequest(scan);
  v1::DetectResult without, with;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->Detect(&ctx, req, &without).ok());
  }
  req.set_include_point_labels(true);
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->Detect(&ctx, req, &with).ok());
  }
  EXPECT_EQ(without.point_labels_size(), 0);
  ASSERT_EQ(with.point_labels_size(), static_cast<int>(scan.size()));
  std::set<uint32_t> ids(with.point_labels().begin(), with.point_labels().end());
  EXPECT_EQ(ids.size(), static_cast<size_t>(with.boxes_size()) + 1);  // + 0 = none
}

TEST_F(ServiceTest, WatchResultsSeesTriggersFromAnotherClient) {
  auto watcher = daemon_->Stub();
  grpc::ClientContext watch_ctx;
  auto reader = watcher->WatchResults(&watch_ctx, v1::WatchResultsRequest());
  // The subscription exists once the server counts it.
  auto stub = daemon_->Stub();
  for (int i = 0; i < 200; ++i) {
    v1::ServiceStatus st;
    ASSERT_TRUE(Status(*stub, st).ok());
    if (st.subscribers() >= 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::vector<uint64_t> triggered;
  for (int i = 0; i < 2; ++i) {
    grpc::ClientContext ctx;
    v1::DetectResult r;
    grpc::Status s = stub->Trigger(&ctx, v1::TriggerRequest(), &r);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(r.source(), "trigger:simulator:standard");
    EXPECT_GT(r.boxes_size(), 30);
    triggered.push_back(r.result_id());
  }
  std::vector<uint64_t> seen;
  v1::DetectResult r;
  while (seen.size() < triggered.size() && reader->Read(&r)) seen.push_back(r.result_id());
  EXPECT_EQ(seen, triggered);
  watch_ctx.TryCancel();
  reader->Finish();
  // Consecutive triggers acquire consecutive simulator seeds: different scans.
  grpc::ClientContext c1, c2;
  v1::GetResultRequest g1, g2;
  g1.set_result_id(triggered[0]);
  g2.set_result_id(triggered[1]);
  v1::DetectResult r1, r2;
  ASSERT_TRUE(stub->GetResult(&c1, g1, &r1).ok());
  ASSERT_TRUE(stub->GetResult(&c2, g2, &r2).ok());
  EXPECT_NE(Comparable(r1).SerializeAsString(), Comparable(r2).SerializeAsString());
}

TEST_F(ServiceTest, ListSegmentersAndSegmentWithEveryMethod) {
  auto stub = daemon_->Stub();
  v1::ListSegmentersResponse list;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->ListSegmenters(&ctx, v1::ListSegmentersRequest(), &list).ok());
  }
  ASSERT_GE(list.segmenters_size(), 8);
  // A short colour sweep (the colour method needs rgb), uploaded once and segmented by all.
  Scan scan = SimScan("standard", 11, 200);
  {
    const sim::ScenePreset preset = sim::FindPreset("standard").value();
    sim::SimParams params = sim::ParamsForPreset(preset);
    params.sweep.profiles = 200;
    params.colour = true;
    scan = sim::Simulate(sim::BuildScene(preset, 11), params, 11).value().scan;
  }
  std::string id;
  ASSERT_TRUE(Upload(*stub, scan, id).ok());
  for (const auto& info : list.segmenters()) {
    EXPECT_FALSE(info.summary().empty()) << info.name();
    for (const auto& p : info.params()) {
      EXPECT_FALSE(p.type().empty()) << info.name() << "." << p.name();
      EXPECT_FALSE(p.default_value().empty()) << info.name() << "." << p.name();
      EXPECT_FALSE(p.description().empty()) << info.name() << "." << p.name();
    }
    grpc::ClientContext ctx;
    v1::SegmentRequest req;
    req.set_method(info.name());
    req.set_scan_id(id);
    req.set_include_labels(true);
    v1::SegmentResponse resp;
    grpc::Status s = stub->Segment(&ctx, req, &resp);
    ASSERT_TRUE(s.ok()) << info.name() << ": " << s.error_message();
    EXPECT_EQ(resp.method(), info.name());
    EXPECT_EQ(resp.labels_size(), static_cast<int>(scan.size())) << info.name();
    EXPECT_GT(resp.segments_size(), 0) << info.name();
    for (const auto& seg : resp.segments()) {
      const double n = std::hypot(seg.normal().x(), seg.normal().y(), seg.normal().z());
      EXPECT_NEAR(n, 1.0, 1e-6) << info.name();
    }
  }
}

TEST_F(ServiceTest, ParameterSetsAndOverridesChangeTheResult) {
  const Scan& scan = SimScan("standard", 3, 300);
  auto stub = daemon_->Stub();
  auto run = [&](const std::string& set, std::vector<std::pair<std::string, std::string>> ov,
                 v1::DetectResult& out) {
    grpc::ClientContext ctx;
    v1::DetectRequest req = InlineRequest(scan);
    req.set_parameter_set(set);
    for (auto& [k, v] : ov) req = WithOverride(std::move(req), k, v);
    return stub->Detect(&ctx, req, &out);
  };
  v1::DetectResult base, coarse, same_as_coarse;
  ASSERT_TRUE(run("", {}, base).ok());
  ASSERT_TRUE(run("coarse", {}, coarse).ok());
  ASSERT_TRUE(run("", {{"watershed.gaussian_px", "5"}}, same_as_coarse).ok());
  EXPECT_EQ(coarse.parameter_set(), "coarse");
  EXPECT_EQ(Comparable(coarse).boxes_size(), Comparable(same_as_coarse).boxes_size());
  v1::DetectResult a = Comparable(coarse), b = Comparable(same_as_coarse);
  a.clear_parameter_set();
  EXPECT_EQ(a.SerializeAsString(), b.SerializeAsString());
  EXPECT_NE(Comparable(base).SerializeAsString(), b.SerializeAsString());
}

// Every bad request gets a precise status naming the field, and the service keeps serving with
// earlier results intact.
TEST_F(ServiceTest, BadRequestsGetPreciseStatusesAndLoseNothing) {
  auto stub = daemon_->Stub();
  const Scan& scan = SimScan("standard", 3, 300);
  const v1::DetectRequest inline_req = InlineRequest(scan);
  v1::DetectResult earlier;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->Detect(&ctx, inline_req, &earlier).ok());
  }
  auto detect = [&](const v1::DetectRequest& req) {
    grpc::ClientContext ctx;
    v1::DetectResult r;
    return stub->Detect(&ctx, req, &r);
  };
  struct Case {
    std::string name;
    v1::DetectRequest req;
    grpc::StatusCode code;
    std::string says;
  };
  std::vector<Case> cases;
  {
    Case c{"no scan", {}, grpc::StatusCode::INVALID_ARGUMENT, "scan_source"};
    cases.push_back(c);
  }
  {
    Case c{"empty scan", {}, grpc::StatusCode::INVALID_ARGUMENT, "empty"};
    c.req.mutable_scan()->set_rows(0);
    c.req.mutable_scan()->set_cols(0);
    cases.push_back(c);
  }
  {
    Case c{"xyz too short", inline_req, grpc::StatusCode::INVALID_ARGUMENT, "scan.xyz_m"};
    c.req.mutable_scan()->mutable_xyz_m()->RemoveLast();
    cases.push_back(c);
  }
  {
    Case c{"intensity length", inline_req, grpc::StatusCode::INVALID_ARGUMENT, "scan.intensity"};
    c.req.mutable_scan()->add_intensity(1.0f);
    cases.push_back(c);
  }
  {
    Case c{"bad status byte", inline_req, grpc::StatusCode::INVALID_ARGUMENT, "scan.status"};
    std::string st(scan.size(), '\0');
    st[5] = 9;
    c.req.mutable_scan()->set_status(st);
    cases.push_back(c);
  }
  {
    Case c{"NaN flood", inline_req, grpc::StatusCode::INVALID_ARGUMENT, "none of the"};
    for (auto& v : *c.req.mutable_scan()->mutable_xyz_m())
      v = std::numeric_limits<float>::quiet_NaN();
    cases.push_back(c);
  }
  cases.push_back({"out-of-range parameter",
                   WithOverride(inline_req, "watershed.gaussian_px", "-3"),
                   grpc::StatusCode::INVALID_ARGUMENT, "watershed.gaussian_px"});
  cases.push_back({"unknown parameter", WithOverride(inline_req, "watershed.no_such_field", "1"),
                   grpc::StatusCode::INVALID_ARGUMENT, "watershed.no_such_field"});
  cases.push_back({"malformed parameter", WithOverride(inline_req, "pile.min_facing", "lots"),
                   grpc::StatusCode::INVALID_ARGUMENT, "not a number"});
  {
    Case c{"unknown parameter set", inline_req, grpc::StatusCode::INVALID_ARGUMENT, "night_shift"};
    c.req.set_parameter_set("night_shift");
    cases.push_back(c);
  }
  {
    Case c{"unknown scan id", {}, grpc::StatusCode::NOT_FOUND, "scan-999"};
    c.req.set_scan_id("scan-999");
    cases.push_back(c);
  }
  {
    Case c{"no pile in the scan", {}, grpc::StatusCode::FAILED_PRECONDITION, ""};
    // A handful of points floating in space: well formed, but no carton wall.
    Scan tiny = Scan::Unorganised(50);
    for (size_t i = 0; i < tiny.size(); ++i)
      (*tiny.points)[i] = pcl::PointXYZ(1.0f + 0.01f * i, 0, 0);
    wire::ScanToProto(tiny, c.req.mutable_scan());
    cases.push_back(c);
  }
  for (const Case& c : cases) {
    grpc::Status s = detect(c.req);
    EXPECT_EQ(s.error_code(), c.code) << c.name << ": " << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr(c.says)) << c.name;
  }
  // Segment: unknown method and out-of-range parameter.
  {
    grpc::ClientContext ctx;
    v1::SegmentRequest req;
    req.set_method("watershed_magic");
    wire::ScanToProto(scan, req.mutable_scan());
    v1::SegmentResponse resp;
    grpc::Status s = stub->Segment(&ctx, req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), HasSubstr("watershed_magic"));
  }
  {
    grpc::ClientContext ctx;
    v1::SegmentRequest req;
    req.set_method("ransac");
    auto* p = req.add_params();
    p->set_name("distance_threshold");
    p->set_value("-1");
    wire::ScanToProto(scan, req.mutable_scan());
    v1::SegmentResponse resp;
    grpc::Status s = stub->Segment(&ctx, req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), HasSubstr("distance_threshold"));
  }
  // Still serving, the earlier result unchanged.
  grpc::ClientContext ctx;
  v1::GetResultRequest g;
  g.set_result_id(earlier.result_id());
  v1::DetectResult again;
  ASSERT_TRUE(stub->GetResult(&ctx, g, &again).ok());
  EXPECT_EQ(again.SerializeAsString(), [&] {
    v1::DetectResult e = earlier;
    e.clear_point_labels();
    return e.SerializeAsString();
  }());
}

TEST_F(ServiceTest, BadUploadsGetPreciseStatuses) {
  auto stub = daemon_->Stub();
  const Scan& scan = SimScan("standard", 3, 300);
  auto chunks = wire::ScanToChunks(scan, 50000);
  ASSERT_GT(chunks.size(), 3u);
  auto send = [&](const std::vector<v1::ScanChunk>& cs) {
    grpc::ClientContext ctx;
    v1::UploadScanResponse resp;
    auto w = stub->UploadScan(&ctx, &resp);
    for (const auto& c : cs) {
      if (!w->Write(c)) break;
    }
    w->WritesDone();
    return w->Finish();
  };
  {  // The stream stops half way.
    std::vector<v1::ScanChunk> half(chunks.begin(), chunks.begin() + 2);
    grpc::Status s = send(half);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), HasSubstr("upload ended after 100000 of"));
  }
  {  // A chunk skipped.
    std::vector<v1::ScanChunk> gap = chunks;
    gap.erase(gap.begin() + 1);
    grpc::Status s = send(gap);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), HasSubstr("chunk[1].first_point = 100000, expected 50000"));
  }
  {  // No header.
    std::vector<v1::ScanChunk> headless = chunks;
    headless[0].clear_header();
    grpc::Status s = send(headless);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), HasSubstr("chunk[0].header"));
  }
  {  // Oversize: the header announces more points than server.max_points.
    std::vector<v1::ScanChunk> big = {chunks[0]};
    big[0].mutable_header()->set_rows(100000);
    big[0].mutable_header()->set_cols(841);
    big[0].mutable_header()->clear_profiles();
    grpc::Status s = send(big);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_THAT(s.error_message(), HasSubstr("limit"));
  }
  {  // The client cancels mid-stream: nothing is stored.
    v1::ServiceStatus before;
    ASSERT_TRUE(Status(*stub, before).ok());
    grpc::ClientContext ctx;
    v1::UploadScanResponse resp;
    auto w = stub->UploadScan(&ctx, &resp);
    ASSERT_TRUE(w->Write(chunks[0]));
    ASSERT_TRUE(w->Write(chunks[1]));
    ctx.TryCancel();
    EXPECT_EQ(w->Finish().error_code(), grpc::StatusCode::CANCELLED);
    v1::ServiceStatus after;
    ASSERT_TRUE(Status(*stub, after).ok());
    EXPECT_EQ(after.uploads(), before.uploads());
  }
}

TEST_F(ServiceTest, EightConcurrentClientsGetCorrectResults) {
  const Scan& a = SimScan("standard", 21);
  const Scan& b = SimScan("mixed_sizes", 22);
  const v1::DetectRequest ra = InlineRequest(a), rb = InlineRequest(b);
  std::vector<std::future<std::pair<grpc::Status, v1::DetectResult>>> futures;
  for (int i = 0; i < 8; ++i) {
    futures.push_back(std::async(std::launch::async, [&, i] {
      auto stub = daemon_->Stub();  // one channel per client
      grpc::ClientContext ctx;
      v1::DetectResult r;
      grpc::Status s = stub->Detect(&ctx, i % 2 ? rb : ra, &r);
      return std::make_pair(s, r);
    }));
  }
  std::vector<v1::DetectResult> results;
  for (auto& f : futures) {
    auto [s, r] = f.get();
    ASSERT_TRUE(s.ok()) << s.error_message();
    results.push_back(r);
  }
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(Comparable(results[i]).SerializeAsString(),
              Comparable(results[i % 2]).SerializeAsString())
        << "client " << i;
  }
  ExpectMatchesLibrary(results[0], a);
  ExpectMatchesLibrary(results[1], b);
  std::set<uint64_t> ids;
  for (const auto& r : results) ids.insert(r.result_id());
  EXPECT_EQ(ids.size(), 8u);
}

TEST_F(ServiceTest, ConfigGetValidateSet) {
  auto stub = daemon_->Stub();
  v1::GetConfigResponse cfg;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub->GetConfig(&ctx, v1::GetConfigRequest(), &cfg).ok());
  }
  EXPECT_THAT(cfg.yaml(), HasSubstr("queue_depth: 8"));
  EXPECT_THAT(cfg.parameter_sets(), ::testing::ElementsAre("coarse"));
  ASSERT_GT(cfg.detect_parameters_size(), 40);
  // ValidateConfig of `yaml` and one `set` (when `set_name` is given).
  auto validate = [&](const std::string& yaml, const std::string& set_name = "",
                      const std::string& set_value = "") {
    grpc::ClientContext ctx;
    v1::ConfigChange change;
    change.set_yaml(yaml);
    if (!set_name.empty()) {
      auto* p = change.add_set();
      p->set_name(set_name);
      p->set_value(set_value);
    }
    v1::ValidateConfigResponse v;
    EXPECT_TRUE(stub->ValidateConfig(&ctx, change, &v).ok());
    return v;
  };
  {  // Validation names each bad field.
    const auto v = validate("detect:\n  watershed:\n    gaussian_px: 0\n");
    EXPECT_FALSE(v.valid());
    ASSERT_EQ(v.errors_size(), 1);
    EXPECT_EQ(v.errors(0).field(), "detect.watershed.gaussian_px");
    EXPECT_THAT(v.errors(0).message(), HasSubstr("yaml:3: detect.watershed.gaussian_px = 0"));
  }
  {
    const auto v = validate("server:\n  workerz: 2\n");
    ASSERT_EQ(v.errors_size(), 1);
    EXPECT_THAT(v.errors(0).message(), HasSubstr("yaml:2: server.workerz: unknown field"));
  }
  {  // Every error at once, each with its field and, from YAML, its line: enum, unknown and
     // range errors of one change, and a `set` named as the caller wrote it.
    const auto v =
        validate("plc:\n  frame: x\n  word_order: y\nserver:\n  workerz: 1\n  workers: 0\n",
                 "refine.loss", "bogus");
    EXPECT_FALSE(v.valid());
    std::map<std::string, std::string> by_field;
    for (const auto& e : v.errors()) by_field[e.field()] = e.message();
    EXPECT_THAT(by_field["plc.frame"], HasSubstr("yaml:2: plc.frame = 'x' is not one of"));
    EXPECT_THAT(by_field["plc.word_order"], HasSubstr("yaml:3: plc.word_order = 'y'"));
    EXPECT_THAT(by_field["server.workerz"], HasSubstr("yaml:5: server.workerz: unknown field"));
    EXPECT_THAT(by_field["server.workers"], HasSubstr("yaml:6: server.workers = 0"));
    EXPECT_THAT(by_field["set.refine.loss"], HasSubstr("refine.loss = 'bogus'"));
    EXPECT_THAT(by_field["set.refine.loss"], Not(HasSubstr("plane_fit")));
    EXPECT_EQ(v.errors_size(), 5) << v.DebugString();
  }
  {  // A YAML syntax error has no field: it is the text's, at its line.
    const auto v = validate("server:\n  workers: [1\n");
    ASSERT_EQ(v.errors_size(), 1);
    EXPECT_EQ(v.errors(0).field(), "yaml");
    EXPECT_THAT(v.errors(0).message(), ::testing::StartsWith("yaml:"));
  }
  {  // A bad SetConfig changes nothing.
    grpc::ClientContext ctx;
    v1::ConfigChange change;
    auto* p = change.add_set();
    p->set_name("projection.footprint_px");
    p->set_value("0");
    v1::GetConfigResponse after;
    grpc::Status s = stub->SetConfig(&ctx, change, &after);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), HasSubstr("projection.footprint_px"));
  }
  {  // Restart-only fields are refused.
    grpc::ClientContext ctx;
    v1::ConfigChange change;
    change.set_yaml("server:\n  listen: \"127.0.0.1:1\"\n");
    v1::GetConfigResponse after;
    EXPECT_EQ(stub->SetConfig(&ctx, change, &after).error_code(),
              grpc::StatusCode::FAILED_PRECONDITION);
  }
  {  // A good change applies and bumps the revision; then put it back.
    grpc::ClientContext ctx;
    v1::ConfigChange change;
    change.set_yaml("parameter_sets:\n  fine:\n    projection:\n      footprint_px: 3\n");
    v1::GetConfigResponse after;
    ASSERT_TRUE(stub->SetConfig(&ctx, change, &after).ok());
    EXPECT_EQ(after.revision(), cfg.revision() + 1);
    EXPECT_THAT(after.parameter_sets(), ::testing::ElementsAre("coarse", "fine"));
  }
}

// A source whose Acquire blocks until the test releases it: it holds the engine's one worker
// for exactly as long as the test needs, so no step depends on how long a detection takes.
class GatedSource final : public service::ScanSource {
 public:
  GatedSource(Scan scan, std::promise<void>* entered, std::shared_future<void> release)
      : scan_(std::move(scan)), entered_(entered), release_(std::move(release)) {}
  Expected<Scan> Acquire(int) override {
    entered_->set_value();
    release_.wait();
    return scan_;
  }
  std::string Name() const override { return "gated"; }

 private:
  Scan scan_;
  std::promise<void>* entered_;
  std::shared_future<void> release_;
};

// Waits until `done()` holds, checked after every yield; false after 60 s.
template <typename Pred>
bool WaitUntil(Pred done) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::yield();
  }
  return true;
}

TEST(InProcessService, CancelledRequestFreesItsWork) {
  // The real engine and gRPC server in this process, one worker. A Trigger holds the worker in
  // the gated source; a Detect queued behind it is cancelled by its client and must be dropped
  // from the queue without running, before the worker is released.
  std::promise<void> entered, release;
  service::CellConfig config;
  config.server.listen = "127.0.0.1:0";
  config.server.workers = 1;
  service::Engine engine(config,
                         std::make_unique<GatedSource>(SimScan("standard", 3, 300), &entered,
                                                       release.get_future().share()));
  auto server = service::GrpcServer::Start(&engine);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(server.value()->port()),
                                     grpc::InsecureChannelCredentials());
  auto stub = v1::Stevedore::NewStub(channel);
  const service::EngineStats before = engine.stats();

  auto busy = std::async(std::launch::async, [&] {
    grpc::ClientContext ctx;
    v1::DetectResult r;
    return v1::Stevedore::NewStub(channel)->Trigger(&ctx, v1::TriggerRequest(), &r);
  });
  entered.get_future().wait();  // the worker is in Acquire until `release`
  const v1::DetectRequest req = InlineRequest(SimScan("standard", 3, 300));
  grpc::ClientContext ctx;
  v1::DetectResult r;
  auto call = std::async(std::launch::async, [&] { return stub->Detect(&ctx, req, &r); });
  ASSERT_TRUE(WaitUntil([&] { return engine.stats().queued == 1; }));
  ctx.TryCancel();
  EXPECT_EQ(call.get().error_code(), grpc::StatusCode::CANCELLED);
  // The server sees the cancellation on its next poll of the call and drops the queued job.
  ASSERT_TRUE(WaitUntil([&] { return engine.stats().cancelled == before.cancelled + 1; }));
  EXPECT_EQ(engine.stats().queued, 0u);
  EXPECT_EQ(engine.stats().running, 1u);  // still the trigger, held in the source

  release.set_value();
  EXPECT_TRUE(busy.get().ok());
  const service::EngineStats after = engine.stats();
  EXPECT_EQ(after.cancelled, before.cancelled + 1);
  EXPECT_EQ(after.completed, before.completed + 1);  // only the trigger ran
  EXPECT_EQ(after.queued, 0u);
  server.value()->Shutdown(std::chrono::milliseconds(0));
  engine.Shutdown();
}

TEST_F(ServiceTest, DeadlineExceededIsHonoured) {
  auto stub = daemon_->Stub();
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(50));
  v1::DetectResult r;
  grpc::Status s = stub->Trigger(&ctx, v1::TriggerRequest(), &r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  v1::ServiceStatus st;
  EXPECT_TRUE(Status(*stub, st).ok());
}

// Separate daemons for limits and shutdown.

TEST(ServiceLimits, QueueFullIsResourceExhausted) {
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_queue";
  Daemon d({"--config", WriteConfig(dir, "cell.yaml", "server:\n  queue_depth: 0\n")});
  ASSERT_TRUE(d.running()) << d.Log();
  auto stub = d.Stub();
  auto busy = std::async(std::launch::async, [&] {
    auto s2 = d.Stub();
    grpc::ClientContext ctx;
    v1::DetectResult r;
    return s2->Trigger(&ctx, v1::TriggerRequest(), &r);
  });
  for (int i = 0; i < 1000; ++i) {
    v1::ServiceStatus st;
    ASSERT_TRUE(Status(*stub, st).ok());
    if (st.running() == 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  grpc::ClientContext ctx;
  v1::DetectResult r;
  grpc::Status s = stub->Trigger(&ctx, v1::TriggerRequest(), &r);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(s.error_message(), HasSubstr("queue_depth"));
  EXPECT_TRUE(busy.get().ok());
  EXPECT_EQ(d.Stop(), 0);
}

TEST(ServiceLimits, OversizeInlineMessageIsRefusedAndServiceSurvives) {
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_msg";
  Daemon d({"--config", WriteConfig(dir, "cell.yaml", "server:\n  max_message_mb: 4\n")});
  ASSERT_TRUE(d.running()) << d.Log();
  auto stub = d.Stub();
  const Scan& big = SimScan("standard", 7);  // ~20 MB inline
  {
    grpc::ClientContext ctx;
    v1::DetectResult r;
    grpc::Status s = stub->Detect(&ctx, InlineRequest(big), &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << s.error_message();
  }
  std::string id;  // the chunked upload is the way for big scans
  ASSERT_TRUE(Upload(*stub, big, id, 65536).ok());
  grpc::ClientContext ctx;
  v1::DetectRequest req;
  req.set_scan_id(id);
  v1::DetectResult r;
  EXPECT_TRUE(stub->Detect(&ctx, req, &r).ok());
  EXPECT_EQ(d.Stop(), 0);
}

TEST(ServiceSources, ReplayDirectoryCyclesThroughItsScansInNameOrder) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("stevedored_replay_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(WriteScan(SimScan("standard", 31, 250), (dir / "a.ply").string()).ok());
  ASSERT_TRUE(WriteScan(SimScan("mixed_sizes", 32, 300), (dir / "b.pcd").string()).ok());
  std::ofstream(dir / "notes.txt") << "not a scan\n";
  Daemon d({"--source", "replay:" + dir.string()});
  ASSERT_TRUE(d.running()) << d.Log();
  auto stub = d.Stub();
  std::vector<uint32_t> rows;
  std::vector<v1::DetectResult> results;
  for (int i = 0; i < 3; ++i) {
    grpc::ClientContext ctx;
    v1::DetectResult r;
    grpc::Status s = stub->Trigger(&ctx, v1::TriggerRequest(), &r);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(r.source(), "trigger:replay:" + dir.string());
    rows.push_back(r.rows());
    results.push_back(r);
  }
  EXPECT_EQ(rows, (std::vector<uint32_t>{250, 300, 250}));
  EXPECT_EQ(Comparable(results[0]).SerializeAsString(), Comparable(results[2]).SerializeAsString());
  EXPECT_EQ(d.Stop(), 0);
  std::filesystem::remove_all(dir);
}

TEST(ServiceSources, EmptyReplayDirectoryIsAStartupError) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("stevedored_replay_empty_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  Daemon d({"--source", "replay:" + dir.string()});
  EXPECT_EQ(d.Wait(), 2);
  EXPECT_THAT(d.Log(), HasSubstr("no .ply, .pcd or .stvrec scans"));
  std::filesystem::remove_all(dir);
}

// Starts a Trigger, waits until it runs, sends SIGTERM; returns the call's status.
grpc::Status TriggerThenSigterm(Daemon& d, int& exit_code, int& boxes) {
  auto stub = d.Stub();
  auto call = std::async(std::launch::async, [&] {
    grpc::ClientContext ctx;
    v1::DetectResult r;
    grpc::Status s = stub->Trigger(&ctx, v1::TriggerRequest(), &r);
    return std::make_pair(s, r.boxes_size());
  });
  for (int i = 0; i < 2000; ++i) {
    v1::ServiceStatus st;
    if (Status(*stub, st).ok() && st.running() == 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  exit_code = d.Stop(SIGTERM);
  auto [s, n] = call.get();
  boxes = n;
  return s;
}

TEST(ServiceLifecycle, SigtermLetsAnInFlightRequestFinish) {
  // A grace far longer than any detection, so the in-flight request always completes.
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_grace";
  Daemon d({"--config", WriteConfig(dir, "cell.yaml", "server:\n  shutdown_grace_s: 120\n")});
  ASSERT_TRUE(d.running()) << d.Log();
  int code = -1, boxes = 0;
  grpc::Status s = TriggerThenSigterm(d, code, boxes);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_GT(boxes, 30);
  EXPECT_THAT(d.Log(), HasSubstr("\"event\":\"shutdown\""));
  EXPECT_THAT(d.Log(), HasSubstr("\"event\":\"drained\",\"in_flight\":0"));
}

TEST(ServiceLifecycle, SigtermWithoutGraceCancelsCleanly) {
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_nograce";
  Daemon d({"--config", WriteConfig(dir, "cell.yaml", "server:\n  shutdown_grace_s: 0\n")});
  ASSERT_TRUE(d.running()) << d.Log();
  int code = -1, boxes = 0;
  grpc::Status s = TriggerThenSigterm(d, code, boxes);
  EXPECT_EQ(code, 0) << d.Log();  // a clean exit, not a crash
  EXPECT_FALSE(s.ok());
  EXPECT_THAT(d.Log(), HasSubstr("\"event\":\"stopped\""));
}

TEST(ServiceLifecycle, BadConfigurationExitsWithCodeTwoAndOneLine) {
  const auto dir = std::filesystem::temp_directory_path() / "stevedored_badcfg";
  Daemon d({"--config", WriteConfig(dir, "cell.yaml", "server:\n  workers: 0\n")});
  EXPECT_FALSE(d.running());
  EXPECT_EQ(d.Wait(), 2);
  const std::string log = d.Log();
  EXPECT_THAT(log, HasSubstr("server.workers = 0, must be in [1, 16]"));
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
}

TEST(ServiceLifecycle, PlaintextOnANonLoopbackAddressNeedsExplicitConsent) {
  Daemon d({"--listen", "0.0.0.0:0"}, /*add_listen=*/false);
  EXPECT_EQ(d.Wait(), 2);
  EXPECT_THAT(d.Log(), HasSubstr("allow_insecure_remote"));
}

}  // namespace
}  // namespace stevedore
