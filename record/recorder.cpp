#include "record/recorder.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace stevedore::record {

namespace fs = std::filesystem;

Status RecorderParams::Validate() const {
  if (dir.empty()) return InvalidArgument("recorder.dir is empty");
  if (max_queue < 1) return OutOfRange("recorder.max_queue = 0, must be >= 1");
  if (!(max_age_s >= 0))
    return OutOfRange("recorder.max_age_s = " + std::to_string(max_age_s) + ", must be >= 0");
  if (!(retry_interval_s >= 0))
    return OutOfRange("recorder.retry_interval_s = " + std::to_string(retry_interval_s) +
                      ", must be >= 0");
  return {};
}

Expected<std::unique_ptr<Recorder>> Recorder::Open(const RecorderParams& params) {
  if (Status s = params.Validate(); !s.ok()) return s;
  std::error_code ec;
  fs::create_directories(params.dir, ec);
  if (ec) return NotFound(params.dir + ": cannot create directory: " + ec.message());
  auto cleaned = CleanTempFiles(params.dir);
  if (!cleaned) return cleaned.status();
  std::unique_ptr<Recorder> r(new Recorder(params));
  r->stats_.temp_files_removed = cleaned->size();
  r->ApplyRetention("");
  r->thread_ = std::thread([p = r.get()] { p->Run(); });
  return r;
}

Recorder::Recorder(const RecorderParams& params) : params_(params) {}

Recorder::~Recorder() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool Recorder::Submit(CycleRecord cycle) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++stats_.submitted;
    if (queue_.size() >= params_.max_queue) {
      ++stats_.dropped_queue_full;
      return false;
    }
    queue_.push_back(std::move(cycle));
    stats_.queued = queue_.size();
  }
  wake_.notify_one();
  return true;
}

void Recorder::Flush() {
  std::unique_lock<std::mutex> lock(mu_);
  idle_.wait(lock, [&] { return queue_.empty() && !busy_; });
}

RecorderStats Recorder::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

Status Recorder::last_error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_.last_error;
}

void Recorder::Run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) break;  // stop_ and drained
    CycleRecord cycle = std::move(queue_.front());
    queue_.pop_front();
    stats_.queued = queue_.size();
    busy_ = true;
    const bool skip = !stats_.recording && std::chrono::steady_clock::now() < retry_at_;
    if (skip) {
      ++stats_.dropped_while_failed;
    } else {
      lock.unlock();
      WriteOne(cycle);  // takes the lock itself to publish its outcome
      lock.lock();
    }
    busy_ = false;
    if (queue_.empty()) idle_.notify_all();
  }
  idle_.notify_all();
}

void Recorder::WriteOne(CycleRecord& cycle) {
  if (cycle.header.created_unix_us() == 0)
    cycle.header.set_created_unix_us(std::chrono::duration_cast<std::chrono::microseconds>(
                                         std::chrono::system_clock::now().time_since_epoch())
                                         .count());
  const uint64_t seq = cycle.header.sequence() != 0 ? cycle.header.sequence() : ++counter_;
  const std::string path =
      (fs::path(params_.dir) / RecordingFileName(cycle.header.created_unix_us(), seq)).string();
  uint64_t bytes = 0;
  const Status s = WriteRecording(path, cycle, &bytes);
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (s.ok()) {
      ++stats_.written;
      stats_.bytes_written += bytes;
      stats_.recording = true;
      stats_.last_path = path;
    } else {
      ++stats_.failed_writes;
      stats_.recording = false;
      stats_.last_error = s;
      retry_at_ = std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(params_.retry_interval_s));
    }
  }
  if (s.ok()) ApplyRetention(path);
}

void Recorder::ApplyRetention(const std::string& keep) {
  if (params_.max_total_bytes == 0 && params_.max_age_s == 0) return;
  auto files = ListRecordings(params_.dir);
  if (!files) {
    std::lock_guard<std::mutex> lock(mu_);
    stats_.last_error = files.status();
    return;
  }
  struct File {
    std::string path;
    uint64_t bytes;
    double age_s;
  };
  const auto now = std::chrono::system_clock::now();
  std::vector<File> list;  // oldest first
  uint64_t total = 0;
  for (const std::string& p : *files) {
    struct stat st {};
    if (::stat(p.c_str(), &st) != 0) continue;
    const auto mtime = std::chrono::system_clock::time_point(
        std::chrono::duration_cast<std::chrono::system_clock::duration>(
            std::chrono::seconds(st.st_mtim.tv_sec) +
            std::chrono::nanoseconds(st.st_mtim.tv_nsec)));
    list.push_back(
        {p, static_cast<uint64_t>(st.st_size), std::chrono::duration<double>(now - mtime).count()});
    total += static_cast<uint64_t>(st.st_size);
  }
  uint64_t removed = 0;
  Status error;
  for (size_t i = 0; i < list.size(); ++i) {
    const File& f = list[i];
    const bool newest = i + 1 == list.size() || f.path == keep;
    const bool too_old = params_.max_age_s > 0 && f.age_s > params_.max_age_s;
    const bool too_big = params_.max_total_bytes > 0 && total > params_.max_total_bytes;
    if (newest || !(too_old || too_big)) continue;
    if (::unlink(f.path.c_str()) != 0 && errno != ENOENT) {
      error = {StatusCode::kUnavailable,
               f.path + ": retention cannot remove it: " + std::strerror(errno)};
      continue;
    }
    total -= f.bytes;
    ++removed;
  }
  std::lock_guard<std::mutex> lock(mu_);
  stats_.removed_by_retention += removed;
  if (!error.ok()) stats_.last_error = error;
}

}  // namespace stevedore::record
