#include "service/grpc_server.hpp"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/support/server_interceptor.h>

#include <atomic>
#include <condition_variable>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string_view>
#include <thread>
#include <vector>

#include "convert.hpp"
#include "grpc/health/v1/health.pb.h"
#include "segmentation_convert.hpp"
#include "service/log.hpp"
#include "stevedore/v1/service.grpc.pb.h"
#include "vision/detect/detect_params.hpp"
#include "vision/segmenters/registry.hpp"

namespace stevedore::service {
namespace {

constexpr auto kPoll = std::chrono::milliseconds(20);
// The health service name of detection: NOT_SERVING while the scan source is down.
constexpr const char* kServiceName = "stevedore.v1.Stevedore";

// The gRPC edge of the status vocabulary. OUT_OF_RANGE (a parameter outside its documented
// range) and NOT_FOUND for unknown names are the client's argument errors here: gRPC reserves
// OUT_OF_RANGE for reading past the end, and NOT_FOUND stays for stored things (scan ids,
// result ids).
grpc::Status ToGrpc(const Status& s) {
  using G = grpc::StatusCode;
  G code = G::UNKNOWN;
  switch (s.code()) {
    case StatusCode::kOk:
      return grpc::Status::OK;
    case StatusCode::kInvalidArgument:
    case StatusCode::kOutOfRange:
      code = G::INVALID_ARGUMENT;
      break;
    case StatusCode::kNotFound:
      code = G::NOT_FOUND;
      break;
    case StatusCode::kFailedPrecondition:
      code = G::FAILED_PRECONDITION;
      break;
    case StatusCode::kDataLoss:
      code = G::DATA_LOSS;
      break;
    case StatusCode::kResourceExhausted:
      code = G::RESOURCE_EXHAUSTED;
      break;
    case StatusCode::kUnavailable:
      code = G::UNAVAILABLE;
      break;
    case StatusCode::kDeadlineExceeded:
      code = G::DEADLINE_EXCEEDED;
      break;
    case StatusCode::kCancelled:
      code = G::CANCELLED;
      break;
    case StatusCode::kInternal:
      code = G::INTERNAL;
      break;
  }
  return {code, s.message()};
}

grpc::Status Invalid(const std::string& m) { return {grpc::StatusCode::INVALID_ARGUMENT, m}; }

Status CheckHasValidPoints(const Scan& scan, const std::string& field) {
  if (scan.CountValid() == 0) {
    return InvalidArgument(field + ".xyz_m: none of the " + std::to_string(scan.size()) +
                           " points is finite (all NaN or invalid)");
  }
  return {};
}

Expected<std::string> ReadFile(const std::string& path, const std::string& field) {
  std::ifstream in(path);
  if (!in) return NotFound(field + " = '" + path + "': cannot read the file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void FillParameterInfo(const ParamListing& p, v1::ParameterInfo* out) {
  out->set_name(p.name);
  out->set_type(p.type);
  out->set_default_value(p.default_value);
  out->set_range(p.range);
  out->set_description(p.description + (p.unit.empty() ? "" : " [" + p.unit + "]"));
}

// The client host of a gRPC peer ("ipv4:10.0.0.7:53412" -> "10.0.0.7", "ipv6:[::1]:5" ->
// "[::1]"): limits per peer count a host's connections together, since a client opens as
// many connections (ports) as it likes.
std::string PeerHost(const std::string& peer) {
  const size_t scheme = peer.find(':');
  if (scheme == std::string::npos) return peer;
  const std::string kind = peer.substr(0, scheme);
  const std::string rest = peer.substr(scheme + 1);
  if (kind != "ipv4" && kind != "ipv6") return peer;  // unix sockets and the like: as named
  const size_t port = rest.rfind(':');
  return port == std::string::npos ? rest : rest.substr(0, port);
}

// The open streams of one kind, in total and per client host, against their two limits.
class StreamCounter {
 public:
  StreamCounter(std::string what, std::string total_field, std::string peer_field)
      : what_(std::move(what)),
        total_field_(std::move(total_field)),
        peer_field_(std::move(peer_field)) {}

  /// OK and counted, or RESOURCE_EXHAUSTED naming the limit that is reached.
  grpc::Status Admit(const std::string& host, int max_total, int max_per_peer) {
    std::lock_guard lock(mutex_);
    int& mine = per_peer_[host];
    if (mine >= max_per_peer) {
      if (mine == 0) per_peer_.erase(host);
      return {grpc::StatusCode::RESOURCE_EXHAUSTED,
              std::to_string(mine) + " " + what_ + " streams are open from " + host + " (" +
                  peer_field_ + " = " + std::to_string(max_per_peer) +
                  "); close one or retry later"};
    }
    if (total_ >= max_total) {
      if (mine == 0) per_peer_.erase(host);
      return {grpc::StatusCode::RESOURCE_EXHAUSTED,
              std::to_string(total_) + " " + what_ + " streams are open (" + total_field_ + " = " +
                  std::to_string(max_total) + "); retry later"};
    }
    ++mine;
    ++total_;
    return grpc::Status::OK;
  }
  void Release(const std::string& host) {
    std::lock_guard lock(mutex_);
    --total_;
    if (--per_peer_[host] <= 0) per_peer_.erase(host);
  }

 private:
  const std::string what_, total_field_, peer_field_;
  std::mutex mutex_;
  int total_ = 0;
  std::map<std::string, int> per_peer_;
};

// gRPC's server reflection is synchronous and holds a thread per open stream; it is a tool for
// people (grpcurl), so a few streams are enough. Beyond these limits a reflection stream is
// cancelled as soon as it starts, before it can take a thread for long.
constexpr int kMaxReflectionStreams = 8;
constexpr int kMaxReflectionStreamsPerPeer = 4;
constexpr const char* kReflectionPrefix = "/grpc.reflection.";

// Counts the reflection streams (the one synchronous stream the server does not implement
// itself, so the count is kept by an interceptor that lives as long as the call).
class ReflectionSlot final : public grpc::experimental::Interceptor {
 public:
  ReflectionSlot(StreamCounter* counter, grpc::experimental::ServerRpcInfo* info)
      : counter_(counter), info_(info) {}
  ~ReflectionSlot() override {
    if (admitted_) counter_->Release(host_);
  }
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    using Hook = grpc::experimental::InterceptionHookPoints;
    if (methods->QueryInterceptionHookPoint(Hook::POST_RECV_INITIAL_METADATA) && !decided_) {
      decided_ = true;
      grpc::ServerContextBase* ctx = info_->server_context();
      host_ = PeerHost(ctx->peer());
      const grpc::Status admitted =
          counter_->Admit(host_, kMaxReflectionStreams, kMaxReflectionStreamsPerPeer);
      admitted_ = admitted.ok();
      if (!admitted_) {
        Log(LogLevel::kWarning, "reflection_refused",
            {F("peer", ctx->peer()), F("error", admitted.error_message())});
        ctx->TryCancel();
      }
    }
    methods->Proceed();
  }

 private:
  StreamCounter* counter_;
  grpc::experimental::ServerRpcInfo* info_;
  std::string host_;
  bool decided_ = false, admitted_ = false;
};

class ReflectionLimit final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    if (std::string_view(info->method()).rfind(kReflectionPrefix, 0) != 0) return nullptr;
    return new ReflectionSlot(&counter_, info);
  }

 private:
  StreamCounter counter_{"reflection", "the reflection limit", "the per-host reflection limit"};
};

int64_t SteadyNowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

class UploadReactor;

// UploadScan runs on gRPC's callback API (UploadReactor): an upload waiting for its next chunk
// holds no thread, so idle or slow uploads cannot take the threads that Trigger, GetStatus and
// health need. The other calls are synchronous; the ones that hold a thread for long are
// bounded (queue_depth + workers detections, workers segmentations, max_watch_streams
// watchers), and the thread pool is sized to those bounds plus room for short calls.
class StevedoreServiceImpl final
    : public v1::Stevedore::WithCallbackMethod_UploadScan<v1::Stevedore::Service> {
 public:
  explicit StevedoreServiceImpl(Engine* engine) : engine_(engine) {}
  ~StevedoreServiceImpl() override;

  /// Refuses new calls (UNAVAILABLE) and waits up to `grace` for the running ones to finish;
  /// false if some are still running. Watch streams end when the engine closes them.
  bool Drain(std::chrono::milliseconds grace) {
    std::unique_lock lock(calls_mutex_);
    draining_ = true;
    return calls_cv_.wait_for(lock, grace, [&] { return in_flight_ == 0; });
  }
  int in_flight() const {
    std::lock_guard lock(calls_mutex_);
    return in_flight_;
  }
  Engine* engine() const { return engine_; }

  grpc::Status Detect(grpc::ServerContext* ctx,
                      const v1::DetectRequest* req,
                      v1::DetectResult* resp) override {
    CallGuard guard(this);
    if (!guard.admitted()) return guard.refused();
    JobRequest job;
    switch (req->scan_source_case()) {
      case v1::DetectRequest::kScan: {
        auto scan = ScanOf(req->scan(), "scan");
        if (!scan.ok()) return ToGrpc(scan.status());
        job.scan = std::move(scan.value());
        job.source_label = "inline";
        break;
      }
      case v1::DetectRequest::kScanId: {
        auto scan = engine_->FindUpload(req->scan_id());
        if (!scan.ok()) return ToGrpc(scan.status());
        job.scan = scan.value();
        job.source_label = "upload:" + req->scan_id();
        break;
      }
      default:
        return Invalid("scan_source: set scan (inline) or scan_id (from UploadScan)");
    }
    job.parameter_set = req->parameter_set();
    job.overrides = wire::Assignments(req->overrides());
    job.include_point_labels = req->include_point_labels();
    // An accepted detection releases its upload; a refused one (bad override, full queue)
    // leaves it for the retry.
    const std::string release =
        req->scan_source_case() == v1::DetectRequest::kScanId ? req->scan_id() : "";
    return RunJob(ctx, std::move(job), resp, release);
  }

  grpc::Status Trigger(grpc::ServerContext* ctx,
                       const v1::TriggerRequest* req,
                       v1::DetectResult* resp) override {
    CallGuard guard(this);
    if (!guard.admitted()) return guard.refused();
    JobRequest job;
    job.parameter_set = req->parameter_set();
    job.overrides = wire::Assignments(req->overrides());
    job.include_point_labels = req->include_point_labels();
    return RunJob(ctx, std::move(job), resp);
  }

  grpc::ServerReadReactor<v1::ScanChunk>* UploadScan(grpc::CallbackServerContext* ctx,
                                                     v1::UploadScanResponse* resp) override;

  /// Ends the uploads that sent nothing for server.upload_stall_s (DEADLINE_EXCEEDED).
  void DropStalledUploads();

  grpc::Status WatchResults(grpc::ServerContext* ctx,
                            const v1::WatchResultsRequest* req,
                            grpc::ServerWriter<v1::DetectResult>* writer) override {
    // A watcher holds its thread for as long as it stays open: bounded, in total and per host.
    const std::string host = PeerHost(ctx->peer());
    const auto config = engine_->config();
    grpc::Status admitted = watch_streams_.Admit(host, config->server.max_watch_streams,
                                                 config->server.max_watch_streams_per_peer);
    if (!admitted.ok()) {
      Log(LogLevel::kWarning, "watch_refused",
          {F("peer", ctx->peer()), F("error", admitted.error_message())});
      return admitted;
    }
    struct Slot {
      StreamCounter& counter;
      const std::string& host;
      ~Slot() { counter.Release(host); }
    } slot{watch_streams_, host};
    auto sub = engine_->Subscribe(req->send_latest());
    Log(LogLevel::kInfo, "watch_start", {F("peer", ctx->peer())});
    while (!ctx->IsCancelled() && !sub->closed()) {
      Result r;
      if (!sub->Next(r, 100)) continue;
      if (!writer->Write(*r.message)) break;
    }
    engine_->Unsubscribe(sub);
    Log(LogLevel::kInfo, "watch_end",
        {F("peer", ctx->peer()), F("dropped", static_cast<unsigned long long>(sub->dropped()))});
    return grpc::Status::OK;
  }

  grpc::Status GetResult(grpc::ServerContext*,
                         const v1::GetResultRequest* req,
                         v1::DetectResult* resp) override {
    CallGuard guard(this);
    if (!guard.admitted()) return guard.refused();
    auto r = engine_->GetResult(req->result_id());
    if (!r.ok()) return ToGrpc(r.status());
    *resp = *r.value().message;
    return grpc::Status::OK;
  }

  grpc::Status ListSegmenters(grpc::ServerContext*,
                              const v1::ListSegmentersRequest*,
                              v1::ListSegmentersResponse* resp) override {
    CallGuard guard(this);
    if (!guard.admitted()) return guard.refused();
    for (const SegmenterInfo& info : stevedore::ListSegmenters()) {
      v1::SegmenterInfo* out = resp->add_segmenters();
      out->set_name(info.name);
      out->set_number(static_cast<uint32_t>(info.number));
      out->set_summary(info.summary);
      out->set_source(info.source);
      out->set_needs_colour(info.needs_colour);
      out->set_uses_organised(info.uses_organised);
      out->set_needs_organised(info.needs_organised);
      out->set_input_note(info.input_note);
      for (const ParamListing& p : info.params) FillParameterInfo(p, out->add_params());
    }
    return grpc::Status::OK;
  }

  grpc::Status Segment(grpc::ServerContext*,
                       const v1::SegmentRequest* req,
                       v1::SegmentResponse* resp) override {
    CallGuard guard(this);
    if (!guard.admitted()) return guard.refused();
    auto info = FindSegmenter(req->method());
    if (!info.ok()) return Invalid("method: " + info.status().message());
    ParamOverrides overrides;
    for (const auto& p : req->params()) overrides.emplace_back(p.name(), p.value());
    if (Status s = CheckSegmenterParams(req->method(), overrides); !s.ok()) {
      return Invalid("params: " + s.message());
    }
    std::shared_ptr<const Scan> scan;
    if (req->scan_source_case() == v1::SegmentRequest::kScan) {
      auto s = ScanOf(req->scan(), "scan");
      if (!s.ok()) return ToGrpc(s.status());
      scan = std::move(s.value());
    } else if (req->scan_source_case() == v1::SegmentRequest::kScanId) {
      auto s = engine_->FindUpload(req->scan_id());
      if (!s.ok()) return ToGrpc(s.status());
      scan = s.value();
    } else {
      return Invalid("scan_source: set scan (inline) or scan_id (from UploadScan)");
    }
    // Segmenters run on the calling thread, at most `workers` at a time beside detection:
    // they are interactive tools, not the production path.
    const int limit = engine_->config()->server.workers;
    if (segmenting_.fetch_add(1) >= limit) {
      segmenting_.fetch_sub(1);
      return {grpc::StatusCode::RESOURCE_EXHAUSTED,
              std::to_string(limit) + " segmentations are running (server.workers); retry later"};
    }
    PlaneSegmentation seg = RunSegmenter(req->method(), *scan, overrides);
    segmenting_.fetch_sub(1);
    if (!seg.status.ok()) return ToGrpc(seg.status);
    wire::SegmentationToProto(seg, req->include_labels(), resp);
    return grpc::Status::OK;
  }

  grpc::Status GetConfig(grpc::ServerContext*,
                         const v1::GetConfigRequest*,
                         v1::GetConfigResponse* resp) override {
    CallGuard guard(this);
    if (!guard.admitted()) return guard.refused();
    FillConfig(*engine_->config(), engine_->config_revision(), resp);
    return grpc::Status::OK;
  }

  grpc::Status ValidateConfig(grpc::ServerContext*,
                              const v1::ConfigChange* req,
                              v1::ValidateConfigResponse* resp) override {
    CallGuard guard(this);
    if (!guard.admitted()) return guard.refused();
    CellConfig next;
    std::vector<FieldError> errors = Change(*req, next);
    resp->set_valid(errors.empty());
    for (const FieldError& e : errors) {
      v1::FieldError* out = resp->add_errors();
      out->set_field(e.field);
      out->set_message(e.message);
    }
    return grpc::Status::OK;
  }

  grpc::Status GetStatus(grpc::ServerContext*,
                         const v1::GetStatusRequest*,
                         v1::ServiceStatus* resp) override {
    CallGuard guard(this);
    if (!guard.admitted()) return guard.refused();
    const EngineStats st = engine_->stats();
    resp->set_version(STEVEDORE_VERSION);
    resp->set_started_unix_us(started_unix_us_);
    resp->set_submitted(st.submitted);
    resp->set_completed(st.completed);
    resp->set_failed(st.failed);
    resp->set_rejected_full(st.rejected_full);
    resp->set_cancelled(st.cancelled);
    resp->set_queued(static_cast<uint32_t>(st.queued));
    resp->set_running(static_cast<uint32_t>(st.running));
    resp->set_uploads(static_cast<uint32_t>(st.uploads));
    resp->set_subscribers(static_cast<uint32_t>(st.subscribers));
    resp->set_source(engine_->config()->source.spec);
    resp->set_source_healthy(engine_->SourceHealthy());
    {
      Engine::ScanQualityReport last = engine_->LastScanQuality();
      *resp->mutable_last_scan_completeness() = std::move(last.completeness);
      resp->set_last_scan_quality(last.quality);
      resp->set_last_scan_quality_reason(last.reason);
    }
    for (const auto& [k, v] : engine_->SourceCounters()) (*resp->mutable_source_counters())[k] = v;
    resp->set_source_last_error(engine_->SourceLastError());
    for (const auto& [k, v] : engine_->RecordingCounters()) {
      (*resp->mutable_recording_counters())[k] = v;
    }
    resp->set_recording_last_error(engine_->RecordingLastError());
    resp->set_config_revision(engine_->config_revision());
    auto last = engine_->GetResult(0);
    resp->set_last_result_id(last.ok() ? last.value().message->result_id() : 0);
    return grpc::Status::OK;
  }

  grpc::Status SetConfig(grpc::ServerContext* ctx,
                         const v1::ConfigChange* req,
                         v1::GetConfigResponse* resp) override {
    CallGuard guard(this);
    if (!guard.admitted()) return guard.refused();
    CellConfig next;
    std::vector<FieldError> errors = Change(*req, next);
    if (!errors.empty()) return Invalid(errors.front().message);
    if (Status s = engine_->SetConfig(next); !s.ok()) return ToGrpc(s);
    LogLevel level = LogLevel::kInfo;
    if (ParseLogLevel(next.log_level, level)) SetLogLevel(level);
    Log(LogLevel::kInfo, "config_set",
        {F("peer", ctx->peer()),
         F("revision", static_cast<unsigned long long>(engine_->config_revision()))});
    FillConfig(*engine_->config(), engine_->config_revision(), resp);
    return grpc::Status::OK;
  }

 private:
  Expected<std::shared_ptr<const Scan>> ScanOf(const v1::Scan& msg, const std::string& field) {
    wire::ScanLimits limits;
    limits.max_points = static_cast<size_t>(engine_->config()->server.max_points);
    auto scan = wire::ScanFromProto(msg, limits, field);
    if (!scan.ok()) return scan.status();
    if (Status s = CheckHasValidPoints(scan.value(), field); !s.ok()) return s;
    return std::make_shared<const Scan>(std::move(scan.value()));
  }

  grpc::Status RunJob(grpc::ServerContext* ctx,
                      JobRequest job,
                      v1::DetectResult* resp,
                      const std::string& release_upload = "") {
    CancelFlag cancel = job.cancel;
    auto future = engine_->Submit(std::move(job));
    if (!future.ok()) {
      // An unknown parameter or parameter set is a bad argument, not a missing resource.
      if (future.status().code() == StatusCode::kNotFound)
        return Invalid(future.status().message());
      return ToGrpc(future.status());
    }
    if (!release_upload.empty()) engine_->ReleaseUpload(release_upload);
    std::future<Outcome>& f = future.value();
    while (f.wait_for(kPoll) != std::future_status::ready) {
      if (ctx->IsCancelled()) {
        cancel->store(true);
        engine_->DropCancelled();
        const bool deadline = ctx->deadline() <= std::chrono::system_clock::now();
        return {deadline ? grpc::StatusCode::DEADLINE_EXCEEDED : grpc::StatusCode::CANCELLED,
                deadline ? "deadline exceeded; the detection was dropped"
                         : "cancelled by the client; the detection was dropped"};
      }
    }
    Outcome out = f.get();
    if (!out.result.message) return ToGrpc(out.status);
    if (!out.status.ok()) return ToGrpc(out.status);
    *resp = *out.result.message;
    resp->mutable_point_labels()->Add(out.point_labels.begin(), out.point_labels.end());
    return grpc::Status::OK;
  }

  static void FillConfig(const CellConfig& config, uint64_t revision, v1::GetConfigResponse* resp) {
    resp->set_yaml(ToYaml(config));
    for (const ParamListing& l : ListParams(DetectParamTable(), config.detect)) {
      v1::ParameterInfo* p = resp->add_detect_parameters();
      p->set_name(l.name);
      p->set_type(l.type);
      p->set_default_value(l.default_value);
      p->set_range(l.range);
      p->set_description(l.description + (l.unit.empty() ? "" : " [" + l.unit + "]"));
      p->set_value(l.value);
    }
    for (const auto& [name, _] : config.parameter_sets) resp->add_parameter_sets(name);
    resp->set_revision(revision);
  }

  std::vector<FieldError> Change(const v1::ConfigChange& req, CellConfig& next) {
    // Every error at once: the keys that parse are applied, so the checks of the whole
    // configuration run too; a key that failed keeps its running value and is not reported
    // twice.
    next = *engine_->config();
    std::map<std::string, int> lines;
    std::vector<FieldError> errors = ApplyYamlAll(req.yaml(), "yaml", next, &lines);
    for (const auto& v : req.set()) {
      if (Status s = SetDetectParam(next.detect, v.name(), v.value()); !s.ok())
        errors.push_back({"set." + v.name(), "set: " + s.message()});
    }
    for (FieldError e : CheckConfig(next)) {
      // A field the change's YAML set points at its line, as the YAML's own errors do.
      if (auto it = lines.find(e.field); it != lines.end())
        e.message = "yaml:" + std::to_string(it->second) + ": " + e.message;
      errors.push_back(std::move(e));
    }
    return errors;
  }

  // Counts the unary and upload calls running, for Drain().
  class CallGuard {
   public:
    explicit CallGuard(StevedoreServiceImpl* s) : s_(s) {
      std::lock_guard lock(s_->calls_mutex_);
      admitted_ = !s_->draining_;
      if (admitted_) ++s_->in_flight_;
    }
    ~CallGuard() {
      if (!admitted_) return;
      std::lock_guard lock(s_->calls_mutex_);
      if (--s_->in_flight_ == 0) s_->calls_cv_.notify_all();
    }
    bool admitted() const { return admitted_; }
    grpc::Status refused() const {
      return {grpc::StatusCode::UNAVAILABLE, "stevedored is shutting down"};
    }

   private:
    StevedoreServiceImpl* s_;
    bool admitted_ = false;
  };

  friend class UploadReactor;
  // Drain() accounting for calls that are not one handler invocation (the upload reactor).
  bool Enter() {
    std::lock_guard lock(calls_mutex_);
    if (draining_) return false;
    ++in_flight_;
    return true;
  }
  void Leave() {
    std::lock_guard lock(calls_mutex_);
    if (--in_flight_ == 0) calls_cv_.notify_all();
  }

  Engine* engine_;
  StreamCounter watch_streams_{"WatchResults", "server.max_watch_streams",
                               "server.max_watch_streams_per_peer"};
  StreamCounter upload_streams_{"UploadScan", "server.max_upload_streams",
                                "server.max_upload_streams_per_peer"};
  // Every upload reactor from its start to its OnDone, owned here so that the stall check can
  // hold one while it ends it.
  std::mutex uploads_mutex_;
  std::map<UploadReactor*, std::shared_ptr<UploadReactor>> uploads_;
  std::atomic<int> segmenting_{0};
  mutable std::mutex calls_mutex_;
  std::condition_variable calls_cv_;
  int in_flight_ = 0;
  bool draining_ = false;
  const int64_t started_unix_us_ = std::chrono::duration_cast<std::chrono::microseconds>(
                                       std::chrono::system_clock::now().time_since_epoch())
                                       .count();
};

// One UploadScan call: reads chunks into a ScanAssembler as they arrive (no thread held while
// the client is silent), stores the scan when the client ends its stream. Ended early by a
// bad chunk (the chunk's status), a full house of uploads (RESOURCE_EXHAUSTED), shutdown
// (UNAVAILABLE) or the stall check (DEADLINE_EXCEEDED).
class UploadReactor final : public grpc::ServerReadReactor<v1::ScanChunk> {
 public:
  UploadReactor(StevedoreServiceImpl* service,
                grpc::CallbackServerContext* ctx,
                v1::UploadScanResponse* resp)
      : service_(service),
        ctx_(ctx),
        resp_(resp),
        peer_(ctx->peer()),
        host_(PeerHost(peer_)),
        last_chunk_ms_(SteadyNowMs()) {}

  void Begin(std::shared_ptr<UploadReactor> self) {
    {
      std::lock_guard lock(service_->uploads_mutex_);
      service_->uploads_.emplace(this, std::move(self));
    }
    if (!service_->Enter()) {
      End({grpc::StatusCode::UNAVAILABLE, "stevedored is shutting down"});
      return;
    }
    entered_ = true;
    const auto config = service_->engine_->config();
    grpc::Status admitted = service_->upload_streams_.Admit(
        host_, config->server.max_upload_streams, config->server.max_upload_streams_per_peer);
    if (!admitted.ok()) {
      Log(LogLevel::kWarning, "upload_refused",
          {F("peer", peer_), F("error", admitted.error_message())});
      End(admitted);
      return;
    }
    admitted_ = true;
    wire::ScanLimits limits;
    limits.max_points = static_cast<size_t>(config->server.max_points);
    assembler_ = wire::ScanAssembler(limits);
    StartRead(&chunk_);
  }

  /// True when no chunk arrived for `limit_ms` and the call is still open.
  bool StalledFor(int64_t limit_ms) const {
    return admitted_ && !ended() && SteadyNowMs() - last_chunk_ms_.load() >= limit_ms;
  }
  void Stall(int stall_s) {
    if (ended()) return;  // a chunk or the end came after the check: nothing to log
    const std::string received = std::to_string(points_received_.load());
    const std::string expected = std::to_string(points_expected_.load());
    Log(LogLevel::kWarning, "upload_stalled",
        {F("peer", peer_), F("points", received + " of " + expected)});
    End({grpc::StatusCode::DEADLINE_EXCEEDED,
         "upload stalled: no chunk for " + std::to_string(stall_s) +
             " s (server.upload_stall_s = " + std::to_string(stall_s) + ") after " + received +
             " of " + expected + " points; nothing stored"});
  }

  void OnReadDone(bool ok) override {
    if (ended()) return;  // the stall check or a cancellation ended it meanwhile
    if (!ok) {
      Complete();
      return;
    }
    last_chunk_ms_ = SteadyNowMs();
    if (Status s = assembler_.Add(chunk_); !s.ok()) {
      Log(LogLevel::kWarning, "upload_rejected", {F("peer", peer_), F("error", s.ToString())});
      End(ToGrpc(s));
      return;
    }
    points_received_ = assembler_.points_received();
    points_expected_ = assembler_.points_expected();
    chunk_.Clear();
    StartRead(&chunk_);
  }

  void OnCancel() override {
    End({grpc::StatusCode::CANCELLED, "upload cancelled after " +
                                          std::to_string(points_received_.load()) +
                                          " points; nothing stored"});
  }

  void OnDone() override {
    if (admitted_) service_->upload_streams_.Release(host_);
    if (entered_) service_->Leave();
    std::shared_ptr<UploadReactor> self;  // the last owner: `this` ends with this function
    {
      std::lock_guard lock(service_->uploads_mutex_);
      auto it = service_->uploads_.find(this);
      self = std::move(it->second);
      service_->uploads_.erase(it);
    }
  }

 private:
  // The client closed its side: store what arrived if it is complete.
  void Complete() {
    if (ctx_->IsCancelled()) {
      OnCancel();
      return;
    }
    auto scan = assembler_.Finish();
    if (!scan.ok()) {
      End(ToGrpc(scan.status()));
      return;
    }
    if (Status s = CheckHasValidPoints(scan.value(), "upload"); !s.ok()) {
      End(ToGrpc(s));
      return;
    }
    const size_t n = scan.value().size();
    int64_t expires = 0;
    auto id = service_->engine_->StoreUpload(std::move(scan.value()), expires);
    if (!id.ok()) {
      End(ToGrpc(id.status()));
      return;
    }
    resp_->set_scan_id(id.value());
    resp_->set_num_points(n);
    resp_->set_bytes(n * 16);
    resp_->set_expires_unix_us(expires);
    End(grpc::Status::OK);
  }

  bool ended() const {
    std::lock_guard lock(mutex_);
    return ended_;
  }
  // Finish exactly once, whoever gets there first (a reaction or the stall check).
  void End(grpc::Status status) {
    {
      std::lock_guard lock(mutex_);
      if (ended_) return;
      ended_ = true;
    }
    Finish(std::move(status));
  }

  StevedoreServiceImpl* service_;
  grpc::CallbackServerContext* ctx_;
  v1::UploadScanResponse* resp_;
  const std::string peer_, host_;
  bool entered_ = false;               // set in Begin, before any read is started
  std::atomic<bool> admitted_{false};  // also read by the stall check
  wire::ScanAssembler assembler_;
  v1::ScanChunk chunk_;
  std::atomic<int64_t> last_chunk_ms_;
  std::atomic<size_t> points_received_{0}, points_expected_{0};
  mutable std::mutex mutex_;
  bool ended_ = false;
};

grpc::ServerReadReactor<v1::ScanChunk>* StevedoreServiceImpl::UploadScan(
    grpc::CallbackServerContext* ctx, v1::UploadScanResponse* resp) {
  auto reactor = std::make_shared<UploadReactor>(this, ctx, resp);
  UploadReactor* raw = reactor.get();
  raw->Begin(std::move(reactor));
  return raw;
}

void StevedoreServiceImpl::DropStalledUploads() {
  const int stall_s = engine_->config()->server.upload_stall_s;
  std::vector<std::shared_ptr<UploadReactor>> stalled;
  {
    std::lock_guard lock(uploads_mutex_);
    for (const auto& [raw, reactor] : uploads_) {
      if (reactor->StalledFor(int64_t{stall_s} * 1000)) stalled.push_back(reactor);
    }
  }
  for (const auto& reactor : stalled) reactor->Stall(stall_s);
}

StevedoreServiceImpl::~StevedoreServiceImpl() = default;

Expected<std::unique_ptr<GrpcServer>> GrpcServer::Start(Engine* engine) {
  const auto config = engine->config();
  const ServerConfig& sc = config->server;
  if (Status s = sc.Validate(); !s.ok()) return s;
  std::shared_ptr<grpc::ServerCredentials> creds;
  if (sc.tls.enabled()) {
    auto cert = ReadFile(sc.tls.cert_pem, "server.tls.cert_pem");
    if (!cert.ok()) return cert.status();
    auto key = ReadFile(sc.tls.key_pem, "server.tls.key_pem");
    if (!key.ok()) return key.status();
    grpc::SslServerCredentialsOptions opts(
        sc.tls.require_client_cert     ? GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY
        : sc.tls.client_ca_pem.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                       : GRPC_SSL_REQUEST_CLIENT_CERTIFICATE_AND_VERIFY);
    if (!sc.tls.client_ca_pem.empty()) {
      auto ca = ReadFile(sc.tls.client_ca_pem, "server.tls.client_ca_pem");
      if (!ca.ok()) return ca.status();
      opts.pem_root_certs = ca.value();
    }
    opts.pem_key_cert_pairs.push_back({key.value(), cert.value()});
    creds = grpc::SslServerCredentials(opts);
  } else {
    creds = grpc::InsecureServerCredentials();
  }

  std::unique_ptr<GrpcServer> server(new GrpcServer);
  server->service_ = std::make_unique<StevedoreServiceImpl>(engine);
  grpc::EnableDefaultHealthCheckService(true);
  // Reflection describes services from the generated descriptor pool, and gRPC's built-in
  // health service brings no descriptor of its own (it encodes with upb): without one linked
  // in, reflection listed grpc.health.v1.Health but answered "Symbol not found" for it. Naming
  // a message of the vendored health.proto keeps its object file, and so its descriptor, in
  // the binary (a static library's unreferenced objects are dropped).
  (void)grpc::health::v1::HealthCheckRequest::descriptor();
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(sc.listen, creds, &server->port_);
  builder.SetMaxReceiveMessageSize(sc.max_message_mb << 20);
  builder.SetMaxSendMessageSize(sc.max_message_mb << 20);
  // Synchronous calls that hold their thread for long are bounded by the configuration
  // (detections queued and running, segmentations, watchers) or by kMaxReflectionStreams;
  // the pool has room for all of
  // them plus kShortCallThreads for the pollers and the short calls (GetStatus, GetConfig,
  // ...), which therefore always find a thread.
  constexpr int kShortCallThreads = 16;
  grpc::ResourceQuota quota("stevedored");
  quota.SetMaxThreads(kShortCallThreads + 2 * sc.workers + sc.queue_depth + sc.max_watch_streams +
                      kMaxReflectionStreams);
  builder.SetResourceQuota(quota);
  builder.RegisterService(server->service_.get());
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<ReflectionLimit>());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  server->server_ = builder.BuildAndStart();
  if (!server->server_ || server->port_ == 0) {
    return Status(StatusCode::kUnavailable, "server.listen = '" + sc.listen +
                                                "': cannot listen there (address in use or "
                                                "not local?)");
  }
  auto* health = server->server_->GetHealthCheckService();
  health->SetServingStatus(true);
  server->source_healthy_ = engine->SourceHealthy();
  health->SetServingStatus(kServiceName, server->source_healthy_);
  server->monitor_ = std::thread([s = server.get()] { s->Monitor(); });
  Log(LogLevel::kInfo, "listening",
      {F("address", sc.listen), F("port", server->port_),
       F("tls", sc.tls.enabled() ? "on" : "off")});
  return server;
}

GrpcServer::~GrpcServer() { Shutdown(std::chrono::milliseconds(0)); }

void GrpcServer::Monitor() {
  // 100 ms: a stall is seen within 0.1 s of its limit, health follows the source within 0.1 s;
  // each round costs a few lock acquisitions.
  constexpr auto kPeriod = std::chrono::milliseconds(100);
  std::unique_lock lock(monitor_mutex_);
  while (!monitor_cv_.wait_for(lock, kPeriod, [&] { return stop_monitor_; })) {
    service_->DropStalledUploads();
    const bool healthy = service_->engine()->SourceHealthy();
    if (healthy != source_healthy_) {
      source_healthy_ = healthy;
      server_->GetHealthCheckService()->SetServingStatus(kServiceName, healthy);
      Log(healthy ? LogLevel::kInfo : LogLevel::kWarning, "health",
          {F("service", kServiceName), F("status", healthy ? "SERVING" : "NOT_SERVING"),
           F("source", service_->engine()->config()->source.spec),
           F("source_error", service_->engine()->SourceLastError())});
    }
  }
}

void GrpcServer::StopMonitor() {
  {
    std::lock_guard lock(monitor_mutex_);
    stop_monitor_ = true;
  }
  monitor_cv_.notify_all();
  if (monitor_.joinable()) monitor_.join();
}

void GrpcServer::Shutdown(std::chrono::milliseconds grace) {
  if (shut_down_ || !server_) return;
  shut_down_ = true;
  StopMonitor();
  server_->GetHealthCheckService()->SetServingStatus(false);
  // gRPC's Shutdown(deadline) waits for every client connection to go away, not only for the
  // calls in flight, so an idle connected client would hold it for the whole grace period.
  // Drain our own calls instead, then shut down at once.
  const bool drained = service_->Drain(grace);
  Log(drained ? LogLevel::kInfo : LogLevel::kWarning, "drained",
      {F("in_flight", service_->in_flight())});
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(100));
  server_->Wait();
}

}  // namespace stevedore::service
