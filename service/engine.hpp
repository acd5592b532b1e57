#pragma once
// The detection engine behind every front end of stevedored (the gRPC server and the PLC
// bridge, service/plc_backend.hpp): a bounded queue of detection jobs run by worker threads off the
// RPC threads, the store of recent results, the subscribers that watch them, and uploaded scans
// waiting for Detect.
//
// Memory is bounded by configuration: queue_depth + workers scans in flight, max_uploads
// uploaded scans (released by their Detect), result_history results (without point labels),
// watch_buffer results per subscriber. Nothing grows with uptime.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "record/recorder.hpp"
#include "service/config.hpp"
#include "service/sources.hpp"
#include "stevedore/v1/detection.pb.h"
#include "vision/detect/detect.hpp"
#include "vision/scan.hpp"

namespace stevedore::service {

/// A finished detection as every front end sees it; immutable once published.
struct Result {
  std::shared_ptr<const v1::DetectResult> message;  ///< without point labels
  std::shared_ptr<const Detection> detection;       ///< boxes, picks, frame; no images/normals
};

/// What the caller of one job gets back.
struct Outcome {
  Status status;                       ///< detection failures and acquisition errors
  Result result;                       ///< set when the job ran (also for a detection that
                                       ///< found no pile: status FAILED_PRECONDITION)
  std::vector<uint32_t> point_labels;  ///< when requested
};

/// Lets a caller give up on a job: a queued job is skipped, a running one is not published.
using CancelFlag = std::shared_ptr<std::atomic<bool>>;

struct JobRequest {
  std::shared_ptr<const Scan> scan;  ///< null: acquire from the configured source
  std::string parameter_set;
  std::vector<std::string> overrides;  ///< "stage.field=value"
  std::string source_label;            ///< "inline", "upload", ...; trigger: the source name
  bool reuse_last_capture = false;     ///< scan null: detect the last acquired scan again
  bool include_point_labels = false;
  CancelFlag cancel = std::make_shared<std::atomic<bool>>(false);
};

struct EngineStats {
  uint64_t submitted = 0, completed = 0, failed = 0, rejected_full = 0, cancelled = 0;
  size_t queued = 0, running = 0, uploads = 0, subscribers = 0;
};

/// A WatchResults subscription: results in order, the oldest dropped if the reader lags.
class Subscription {
 public:
  /// Waits up to `timeout_ms` for the next result; false on timeout or when closed.
  bool Next(Result& out, int timeout_ms);
  bool closed() const;
  uint64_t dropped() const;

 private:
  friend class Engine;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Result> queue_;
  size_t capacity_ = 16;
  uint64_t dropped_ = 0;
  bool closed_ = false;
};

class Engine {
 public:
  /// `source` may be null (Trigger then fails with FAILED_PRECONDITION).
  /// `recorder` may be null (recording off): it gets every published result with its scan.
  Engine(CellConfig config,
         std::unique_ptr<ScanSource> source,
         std::unique_ptr<record::Recorder> recorder = nullptr);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  /// Queues a job. Parameter errors (unknown set, bad override) come back at once, as does
  /// RESOURCE_EXHAUSTED when the queue is full; otherwise a future of its outcome.
  Expected<std::future<Outcome>> Submit(JobRequest request);

  /// Stores an uploaded scan; RESOURCE_EXHAUSTED when max_uploads live uploads exist.
  Expected<std::string> StoreUpload(Scan scan, int64_t& expires_unix_us);
  /// NOT_FOUND for an unknown, expired or released id.
  Expected<std::shared_ptr<const Scan>> FindUpload(const std::string& id);
  /// Frees the upload's slot once a Detect of it is accepted (the job keeps the scan): a
  /// client that uploads and detects never has to wait for upload_ttl_s. A later FindUpload of
  /// the id says it was released.
  void ReleaseUpload(const std::string& id);

  /// A stored result (0 = latest); NOT_FOUND if none or evicted.
  Expected<Result> GetResult(uint64_t id) const;

  std::shared_ptr<Subscription> Subscribe(bool send_latest);
  void Unsubscribe(const std::shared_ptr<Subscription>& s);

  /// The running configuration (never null) and its revision.
  std::shared_ptr<const CellConfig> config() const;
  uint64_t config_revision() const;
  /// Replaces the runtime part (detect, parameter_sets, output, log_level); FAILED_PRECONDITION
  /// if a field that needs a restart (server, source, plc) differs.
  Status SetConfig(const CellConfig& config);

  /// Removes jobs whose caller gave up from the queue now, freeing their scans.
  void DropCancelled();

  bool SourceHealthy() const;
  std::map<std::string, double> SourceCounters() const;
  std::string SourceLastError() const;
  std::map<std::string, double> RecordingCounters() const;  ///< empty when recording is off
  std::string RecordingLastError() const;
  /// Waits until every submitted recording is on disk (tests, shutdown).
  void FlushRecordings();
  EngineStats stats() const;
  /// What the last scan acquired from the source looked like (GetStatus): its completeness
  /// and the quality judged from it; all unset before the first acquisition.
  struct ScanQualityReport {
    v1::ScanCompleteness completeness;
    v1::ScanQuality quality = v1::SCAN_QUALITY_UNKNOWN;
    std::string reason;
  };
  ScanQualityReport LastScanQuality() const;
  /// Stops taking jobs, cancels queued ones, waits for running ones, closes subscriptions.
  void Shutdown();

 private:
  struct Job {
    JobRequest request;
    DetectParams params;
    std::string parameter_set;
    std::promise<Outcome> promise;
    std::chrono::steady_clock::time_point queued_at;
  };
  void WorkerLoop();
  Outcome Run(Job& job);
  void Publish(const Result& result);

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::unique_ptr<Job>> queue_;
  std::vector<std::thread> workers_;
  bool stopping_ = false;
  size_t running_ = 0;
  EngineStats stats_;

  std::shared_ptr<const CellConfig> config_;
  uint64_t revision_ = 1;

  std::mutex source_mutex_;  ///< serialises Acquire + TakeRaw, not the monitoring reads
  std::unique_ptr<ScanSource> source_;

  uint64_t next_id_ = 1;
  std::deque<Result> history_;
  std::list<std::shared_ptr<Subscription>> subscribers_;

  struct Upload {
    std::shared_ptr<const Scan> scan;
    std::chrono::steady_clock::time_point expires;
    int64_t expires_unix_us = 0;
  };
  std::map<std::string, Upload> uploads_;
  std::deque<std::string> released_uploads_;  ///< the last few, for FindUpload's message
  uint64_t next_upload_ = 1;

  std::shared_ptr<const Scan> last_capture_;  ///< for "detect the last capture" (PLC command 2)
  std::string last_capture_label_;
  v1::ScanCompleteness last_capture_completeness_;
  ScanQualityReport last_scan_quality_;
  std::unique_ptr<record::Recorder> recorder_;
  uint64_t logged_failed_writes_ = 0;
};

}  // namespace stevedore::service
