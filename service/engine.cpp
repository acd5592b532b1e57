#include "service/engine.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "convert.hpp"
#include "service/log.hpp"
#include "vision/detect/detect_params.hpp"

namespace stevedore::service {
namespace {

using Clock = std::chrono::steady_clock;

double MsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

int64_t UnixMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void AddTiming(v1::DetectResult& msg, const std::string& stage, double ms) {
  v1::StageTiming* t = msg.add_timing_ms();
  t->set_stage(stage);
  t->set_ms(ms);
}

// Keeps what the front ends read; drops the per-point and per-pixel intermediates (~60 MB for
// a 1.2 M-point scan) so that stored results stay small.
std::shared_ptr<const Detection> Slim(Detection&& det) {
  det.normals = {};
  det.image = {};
  det.watershed = {};
  det.post = {};
  det.regions.release();
  det.point_labels.clear();
  det.point_labels.shrink_to_fit();
  return std::make_shared<const Detection>(std::move(det));
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// The source.max_* limits applied to a measured completeness; an unmeasured one is UNKNOWN
// (inline and uploaded scans: the client knows their history, the service does not).
Engine::ScanQualityReport JudgeScan(const v1::ScanCompleteness& c, const SourceConfig& limits) {
  Engine::ScanQualityReport q;
  q.completeness = c;
  if (!c.measured()) return q;
  const std::string missing = std::to_string(c.profiles_missing()) + " of " +
                              std::to_string(c.rows()) + " profiles missing";
  const std::string run = std::to_string(c.longest_gap_profiles()) + " profiles in a row missing (";
  // Every limit exceeded, so that the operator sees the whole picture.
  std::vector<std::string> over;
  if (c.missing_fraction() > limits.max_missing_fraction)
    over.push_back("source.max_missing_fraction = " + Num(limits.max_missing_fraction) +
                   " exceeded: " + missing + " (" + Num(c.missing_fraction()) + ")");
  if (c.longest_gap_deg() > limits.max_gap_deg)
    over.push_back("source.max_gap_deg = " + Num(limits.max_gap_deg) + " exceeded: " + run +
                   Num(c.longest_gap_deg()) + " deg)");
  if (c.longest_gap_mm() > limits.max_gap_mm)
    over.push_back("source.max_gap_mm = " + Num(limits.max_gap_mm) + " exceeded: " + run +
                   Num(c.longest_gap_mm()) + " mm)");
  q.quality = over.empty() ? v1::SCAN_QUALITY_COMPLETE : v1::SCAN_QUALITY_DEGRADED;
  for (const std::string& o : over) q.reason += (q.reason.empty() ? "" : "; ") + o;
  return q;
}

// A degraded scan offers no picks: the boxes stay (an operator sees what was found), each
// saying why it is not offered. Not "none from the affected band": a lost profile can cut a
// face anywhere its extent reaches, and a face that looks whole beside a gap may be two.
void WithholdPicks(Detection& det, const std::string& reason) {
  det.picks.clear();
  det.pick_order.clear();
  for (DetectedBox& b : det.boxes) {
    b.pick_rank = 0;
    b.not_pickable_reason = "scan incomplete: " + reason;
  }
}

}  // namespace

bool Subscription::Next(Result& out, int timeout_ms) {
  std::unique_lock lock(mutex_);
  cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
               [&] { return closed_ || !queue_.empty(); });
  if (queue_.empty()) return false;
  out = std::move(queue_.front());
  queue_.pop_front();
  return true;
}

bool Subscription::closed() const {
  std::lock_guard lock(mutex_);
  return closed_ && queue_.empty();
}

uint64_t Subscription::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

Engine::Engine(CellConfig config,
               std::unique_ptr<ScanSource> source,
               std::unique_ptr<record::Recorder> recorder)
    : config_(std::make_shared<const CellConfig>(std::move(config))),
      source_(std::move(source)),
      recorder_(std::move(recorder)) {
  const int workers = std::max(1, config_->server.workers);
  for (int i = 0; i < workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

Engine::~Engine() { Shutdown(); }

std::shared_ptr<const CellConfig> Engine::config() const {
  std::lock_guard lock(mutex_);
  return config_;
}

uint64_t Engine::config_revision() const {
  std::lock_guard lock(mutex_);
  return revision_;
}

Status Engine::SetConfig(const CellConfig& next) {
  if (Status s = next.Validate(); !s.ok()) return s;
  std::lock_guard lock(mutex_);
  const CellConfig& now = *config_;
  // Restart-only parts: compare their YAML (the one serialisation of every field).
  auto restart_only = [](const CellConfig& c) {
    CellConfig r;
    r.server = c.server;
    r.source = c.source;
    r.plc = c.plc;
    r.recording = c.recording;
    return ToYaml(r, false);
  };
  if (restart_only(now) != restart_only(next)) {
    return FailedPrecondition(
        "server, source, plc and recording settings only change with a restart of stevedored; this "
        "change "
        "touches them");
  }
  config_ = std::make_shared<const CellConfig>(next);
  ++revision_;
  return {};
}

Expected<std::future<Outcome>> Engine::Submit(JobRequest request) {
  auto job = std::make_unique<Job>();
  const std::shared_ptr<const CellConfig> config = this->config();
  auto params = config->ParamsFor(request.parameter_set);
  if (!params.ok()) return params.status();
  job->params = params.value();
  if (Status s = ApplyDetectOverrides(job->params, request.overrides); !s.ok()) {
    return Status(s.code(), "overrides: " + s.message());
  }
  job->parameter_set = request.parameter_set;
  job->request = std::move(request);
  job->queued_at = Clock::now();
  std::future<Outcome> future = job->promise.get_future();
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return Status(StatusCode::kUnavailable, "stevedored is shutting down");
    const size_t capacity = workers_.size() + static_cast<size_t>(config->server.queue_depth);
    if (queue_.size() + running_ >= capacity) {
      ++stats_.rejected_full;
      return ResourceExhausted("the detection queue is full (" + std::to_string(running_) +
                               " running, " + std::to_string(queue_.size()) +
                               " waiting; server.queue_depth = " +
                               std::to_string(config->server.queue_depth) + "); retry later");
    }
    ++stats_.submitted;
    queue_.push_back(std::move(job));
  }
  cv_.notify_one();
  return future;
}

void Engine::WorkerLoop() {
  for (;;) {
    std::unique_ptr<Job> job;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping
      job = std::move(queue_.front());
      queue_.pop_front();
      if (job->request.cancel->load()) {
        ++stats_.cancelled;
        job->promise.set_value(
            Outcome{Status(StatusCode::kCancelled, "cancelled while queued"), {}, {}});
        continue;
      }
      ++running_;
    }
    Outcome outcome;
    try {
      outcome = Run(*job);
    } catch (const std::exception& e) {  // nothing escapes into a worker thread
      outcome.status = Internal(std::string("detection threw: ") + e.what());
    }
    {
      std::lock_guard lock(mutex_);
      --running_;
      if (outcome.status.code() == StatusCode::kCancelled) {
        ++stats_.cancelled;
      } else if (outcome.result.message) {
        ++stats_.completed;
      } else {
        ++stats_.failed;
      }
    }
    job->promise.set_value(std::move(outcome));
  }
}

Outcome Engine::Run(Job& job) {
  const Clock::time_point started = Clock::now();
  Outcome out;
  std::shared_ptr<const Scan> scan = job.request.scan;
  std::string source_label = job.request.source_label;
  std::shared_ptr<const v1::RawTelegrams> raw;
  v1::ScanCompleteness completeness;  // not measured for inline and uploaded scans
  double acquire_ms = 0;
  if (!scan && job.request.reuse_last_capture) {
    std::lock_guard state(mutex_);
    scan = last_capture_;
    completeness = last_capture_completeness_;
    source_label = last_capture_label_ + " (again)";
    if (!scan) {
      out.status =
          FailedPrecondition("no capture yet: trigger a capture before detecting the last one");
      return out;
    }
  }
  if (!scan) {
    const int timeout_s = config()->source.timeout_s;
    std::lock_guard lock(source_mutex_);
    if (!source_) {
      out.status = FailedPrecondition("no acquisition source is configured (source.spec)");
      return out;
    }
    auto acquired = source_->Acquire(timeout_s);
    if (!acquired.ok()) {
      out.status = Status(acquired.status().code(), "acquisition from " + source_->Name() +
                                                        " failed: " + acquired.status().message());
      Log(LogLevel::kWarning, "acquire_failed",
          {F("source", source_->Name()), F("error", out.status.ToString())});
      return out;
    }
    scan = std::make_shared<const Scan>(std::move(acquired.value()));
    raw = source_->TakeRaw();
    completeness = source_->TakeCompleteness();
    source_label = "trigger:" + source_->Name();
    acquire_ms = MsBetween(started, Clock::now());
    std::lock_guard state(mutex_);
    last_capture_ = scan;
    last_capture_label_ = source_label;
    last_capture_completeness_ = completeness;
  }
  const ScanQualityReport quality = JudgeScan(completeness, config()->source);
  if (!job.request.scan && !job.request.reuse_last_capture) {
    std::lock_guard state(mutex_);
    last_scan_quality_ = quality;
  }
  if (job.request.cancel->load()) {
    out.status = Status(StatusCode::kCancelled, "cancelled before detection");
    return out;
  }
  // A cancelled job (its client gone or past its deadline, or the service stopping) stops at
  // the detection's next check and frees this worker.
  const CancelFlag cancel = job.request.cancel;
  Detection det = DetectBoxes(*scan, job.params, [&cancel] { return cancel->load(); });
  if (cancel->load()) {
    out.status =
        Status(StatusCode::kCancelled, det.status.code() == StatusCode::kCancelled
                                           ? "cancelled during detection: " + det.status.message()
                                           : "cancelled during detection; result discarded");
    return out;
  }
  if (quality.quality == v1::SCAN_QUALITY_DEGRADED) WithholdPicks(det, quality.reason);
  auto msg = std::make_shared<v1::DetectResult>();
  wire::ResultOptions options;
  options.euler_convention = config()->output.euler_convention;
  wire::DetectionToProto(det, *scan, options, msg.get());
  *msg->mutable_completeness() = completeness;
  // Empty rows of lost profiles carry host time 0 (sensors/lms4000/sweep.hpp).
  for (const ProfileInfo& p : scan->profiles) {
    if (p.host_time_us == 0) continue;
    if (msg->acquisition_first_unix_us() == 0) msg->set_acquisition_first_unix_us(p.host_time_us);
    msg->set_acquisition_last_unix_us(p.host_time_us);
  }
  msg->set_scan_quality(quality.quality);
  msg->set_scan_quality_reason(quality.reason);
  msg->set_source(source_label);
  msg->set_parameter_set(job.parameter_set);
  AddTiming(*msg, "queue_wait", MsBetween(job.queued_at, started));
  if (acquire_ms > 0) AddTiming(*msg, "acquire", acquire_ms);
  AddTiming(*msg, "service_total", MsBetween(job.queued_at, Clock::now()));
  msg->set_finished_unix_us(UnixMicros());
  out.status = det.status;
  if (job.request.include_point_labels) out.point_labels = std::move(det.point_labels);
  out.result.detection = Slim(std::move(det));
  {
    std::lock_guard lock(mutex_);
    msg->set_result_id(next_id_);
    msg->set_sequence(next_id_);
    ++next_id_;
  }
  out.result.message = msg;
  Publish(out.result);
  if (recorder_) {
    // The recorder writes on its own thread; its failures surface here, one cycle later, in
    // the log (and at once in GetStatus).
    const record::RecorderStats rs = recorder_->stats();
    {
      std::lock_guard lock(mutex_);
      if (rs.failed_writes > logged_failed_writes_) {
        logged_failed_writes_ = rs.failed_writes;
        Log(LogLevel::kError, "recording_failed",
            {F("failed_writes", static_cast<unsigned long long>(rs.failed_writes)),
             F("error", rs.last_error.ToString()),
             F("detection", "continues; recording resumes when a write succeeds")});
      }
    }
    const auto config = this->config();
    record::CycleRecord cycle =
        record::MakeCycle(scan, job.params, *msg, ToYaml(*config, false), job.parameter_set);
    if (raw) {
      cycle.has_raw = true;
      cycle.raw = *raw;
    }
    if (!recorder_->Submit(std::move(cycle))) {
      Log(LogLevel::kWarning, "recording_dropped",
          {F("result_id", static_cast<unsigned long long>(msg->result_id())),
           F("why", "the recorder queue is full (recording.max_queue)")});
    }
  }
  Log(LogLevel::kInfo, "detect",
      {F("result_id", static_cast<unsigned long long>(out.result.message->result_id())),
       F("source", source_label), F("boxes", out.result.message->boxes_size()),
       F("status", StatusCodeName(out.status.code())),
       F("scan_quality", v1::ScanQuality_Name(quality.quality)),
       F("ms", MsBetween(started, Clock::now()))});
  if (quality.quality == v1::SCAN_QUALITY_DEGRADED) {
    Log(LogLevel::kWarning, "scan_degraded",
        {F("result_id", static_cast<unsigned long long>(out.result.message->result_id())),
         F("why", quality.reason), F("picks", "none offered")});
  }
  return out;
}

void Engine::Publish(const Result& result) {
  std::lock_guard lock(mutex_);
  history_.push_back(result);
  while (history_.size() > static_cast<size_t>(config_->server.result_history)) {
    history_.pop_front();
  }
  for (const auto& s : subscribers_) {
    std::lock_guard slock(s->mutex_);
    if (s->queue_.size() >= s->capacity_) {
      s->queue_.pop_front();
      ++s->dropped_;
    }
    s->queue_.push_back(result);
    s->cv_.notify_all();
  }
}

Expected<std::string> Engine::StoreUpload(Scan scan, int64_t& expires_unix_us) {
  const auto config = this->config();
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  std::erase_if(uploads_, [&](const auto& kv) { return kv.second.expires <= now; });
  if (uploads_.size() >= static_cast<size_t>(config->server.max_uploads)) {
    return ResourceExhausted("server.max_uploads = " + std::to_string(config->server.max_uploads) +
                             " uploaded scans are stored already; detect them or wait " +
                             std::to_string(config->server.upload_ttl_s) + " s for them to expire");
  }
  const std::string id = "scan-" + std::to_string(next_upload_++);
  Upload up;
  up.scan = std::make_shared<const Scan>(std::move(scan));
  up.expires = now + std::chrono::seconds(config->server.upload_ttl_s);
  up.expires_unix_us = UnixMicros() + int64_t{config->server.upload_ttl_s} * 1'000'000;
  expires_unix_us = up.expires_unix_us;
  uploads_.emplace(id, std::move(up));
  return id;
}

Expected<std::shared_ptr<const Scan>> Engine::FindUpload(const std::string& id) {
  std::lock_guard lock(mutex_);
  auto it = uploads_.find(id);
  if (it == uploads_.end() || it->second.expires <= Clock::now()) {
    if (it != uploads_.end()) uploads_.erase(it);
    if (std::find(released_uploads_.begin(), released_uploads_.end(), id) !=
        released_uploads_.end()) {
      return NotFound("scan_id '" + id +
                      "' was detected and released; upload the scan again to detect it again");
    }
    return NotFound("scan_id '" + id +
                    "' is unknown or expired (uploads live server.upload_ttl_s)");
  }
  return it->second.scan;
}

void Engine::ReleaseUpload(const std::string& id) {
  // Enough to name the ids a client is likely to retry; bounded, like everything here.
  constexpr size_t kRememberReleased = 64;
  std::lock_guard lock(mutex_);
  if (uploads_.erase(id) == 0) return;
  released_uploads_.push_back(id);
  if (released_uploads_.size() > kRememberReleased) released_uploads_.pop_front();
}

Expected<Result> Engine::GetResult(uint64_t id) const {
  std::lock_guard lock(mutex_);
  if (history_.empty()) return NotFound("no result yet");
  if (id == 0) return history_.back();
  for (const Result& r : history_) {
    if (r.message->result_id() == id) return r;
  }
  return NotFound("result_id " + std::to_string(id) + " is not stored (the last " +
                  std::to_string(history_.size()) + " results are kept)");
}

std::shared_ptr<Subscription> Engine::Subscribe(bool send_latest) {
  auto s = std::make_shared<Subscription>();
  std::lock_guard lock(mutex_);
  s->capacity_ = static_cast<size_t>(config_->server.watch_buffer);
  if (stopping_) s->closed_ = true;
  if (send_latest && !history_.empty()) s->queue_.push_back(history_.back());
  subscribers_.push_back(s);
  return s;
}

void Engine::Unsubscribe(const std::shared_ptr<Subscription>& s) {
  std::lock_guard lock(mutex_);
  subscribers_.remove(s);
}

// The monitoring reads below do not take source_mutex_: it is held for a whole Acquire (a
// sweep, seconds), and GetStatus and the health check must answer meanwhile. source_ is set
// once, in the constructor.
bool Engine::SourceHealthy() const { return source_ && source_->Healthy(); }

void Engine::DropCancelled() {
  std::vector<std::unique_ptr<Job>> dropped;
  {
    std::lock_guard lock(mutex_);
    for (auto it = queue_.begin(); it != queue_.end();) {
      if ((*it)->request.cancel->load()) {
        dropped.push_back(std::move(*it));
        it = queue_.erase(it);
        ++stats_.cancelled;
      } else {
        ++it;
      }
    }
  }
  for (auto& job : dropped) {
    job->promise.set_value(
        Outcome{Status(StatusCode::kCancelled, "cancelled while queued"), {}, {}});
  }
}

std::map<std::string, double> Engine::SourceCounters() const {
  return source_ ? source_->Counters() : std::map<std::string, double>{};
}

std::map<std::string, double> Engine::RecordingCounters() const {
  if (!recorder_) return {};
  const record::RecorderStats st = recorder_->stats();
  return {{"submitted", double(st.submitted)},
          {"written", double(st.written)},
          {"bytes_written", double(st.bytes_written)},
          {"dropped_queue_full", double(st.dropped_queue_full)},
          {"dropped_while_failed", double(st.dropped_while_failed)},
          {"failed_writes", double(st.failed_writes)},
          {"removed_by_retention", double(st.removed_by_retention)},
          {"queued", double(st.queued)},
          {"recording", st.recording ? 1.0 : 0.0}};
}

std::string Engine::RecordingLastError() const {
  if (!recorder_) return "";
  const Status s = recorder_->stats().last_error;
  return s.ok() ? "" : s.ToString();
}

void Engine::FlushRecordings() {
  if (recorder_) recorder_->Flush();
}

std::string Engine::SourceLastError() const { return source_ ? source_->LastError() : ""; }

Engine::ScanQualityReport Engine::LastScanQuality() const {
  std::lock_guard lock(mutex_);
  return last_scan_quality_;
}

EngineStats Engine::stats() const {
  std::lock_guard lock(mutex_);
  EngineStats s = stats_;
  s.queued = queue_.size();
  s.running = running_;
  s.uploads = uploads_.size();
  s.subscribers = subscribers_.size();
  return s;
}

void Engine::Shutdown() {
  std::deque<std::unique_ptr<Job>> dropped;
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && workers_.empty()) return;
    stopping_ = true;
    dropped.swap(queue_);
    stats_.cancelled += dropped.size();
    for (const auto& s : subscribers_) {
      std::lock_guard slock(s->mutex_);
      s->closed_ = true;
      s->cv_.notify_all();
    }
  }
  for (auto& job : dropped) {
    job->promise.set_value(
        Outcome{Status(StatusCode::kCancelled, "stevedored is shutting down"), {}, {}});
  }
  cv_.notify_all();
  for (auto& t : workers_) t.join();
  workers_.clear();
}

}  // namespace stevedore::service
