#include "service/sources.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>

#include "record/recording.hpp"
#include "sensors/lms4000/driver.hpp"
#include "sensors/lms4000/lmd_scandata.hpp"
#include "sensors/lms4000/sweep.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/io/scan_io.hpp"

namespace stevedore::service {
namespace {

class SimulatorSource final : public ScanSource {
 public:
  SimulatorSource(sim::ScenePreset preset, uint64_t seed)
      : preset_(std::move(preset)), seed_(seed) {}
  Expected<Scan> Acquire(int /*timeout_s*/) override {
    const uint64_t seed = seed_++;
    const sim::Scene scene = sim::BuildScene(preset_, seed);
    auto result = sim::Simulate(scene, sim::ParamsForPreset(preset_), seed);
    if (!result.ok()) return result.status();
    rows_ = result.value().scan.rows();
    return std::move(result.value().scan);
  }
  /// A simulated sweep loses no profile.
  v1::ScanCompleteness TakeCompleteness() override {
    v1::ScanCompleteness c;
    c.set_measured(true);
    c.set_rows(static_cast<uint32_t>(rows_));
    c.set_profiles_received(static_cast<uint32_t>(rows_));
    return c;
  }
  std::string Name() const override { return "simulator:" + preset_.name; }

 private:
  sim::ScenePreset preset_;
  uint64_t seed_;
  int rows_ = 0;
};

// Scans (PLY, PCD) and recordings (.stvrec, record/) of a directory, in name order, cycling.
// Recording names start with their time, so name order is recording order.
class ReplaySource final : public ScanSource {
 public:
  ReplaySource(std::string dir, std::vector<std::string> files)
      : dir_(std::move(dir)), files_(std::move(files)) {}
  Expected<Scan> Acquire(int /*timeout_s*/) override {
    const std::string& path = files_[next_++ % files_.size()];
    completeness_.Clear();
    if (path.size() > 7 && path.compare(path.size() - 7, 7, ".stvrec") == 0) {
      auto cycle = record::ReadRecording(path);
      if (!cycle.ok()) return cycle.status();
      // A recording keeps the completeness its result was judged with.
      if (cycle->has_result) completeness_ = cycle->result.completeness();
      return record::ScanOf(cycle.value());
    }
    return ReadScan(path);
  }
  v1::ScanCompleteness TakeCompleteness() override { return completeness_; }
  std::string Name() const override { return "replay:" + dir_; }

 private:
  std::string dir_;
  std::vector<std::string> files_;
  size_t next_ = 0;
  v1::ScanCompleteness completeness_;
};

// The live sensor: the driver streams from construction on (reconnecting by itself), the
// assembler turns profiles into sweeps, and Acquire waits for the next complete sweep that
// *starts* after the call, so a trigger never gets a scan of the pile as it was before.
class Lms4000Source final : public ScanSource {
 public:
  Lms4000Source(std::string spec,
                const sensors::lms4000::Lms4000DriverParams& driver,
                const sensors::lms4000::SweepParams& sweep,
                bool keep_raw)
      : spec_(std::move(spec)),
        keep_raw_(keep_raw),
        assembler_(sweep),
        sweep_params_{"axis=" + std::string(sweep.axis == sensors::lms4000::SweepParams::Axis::kTilt
                                                ? "tilt"
                                                : "linear"),
                      "ticks_per_unit=" + std::to_string(sweep.ticks_per_unit),
                      "start=" + std::to_string(sweep.start),
                      "end=" + std::to_string(sweep.end),
                      "tolerance=" + std::to_string(sweep.tolerance),
                      "speed=" + std::to_string(sweep.speed)},
        tilt_(sweep.axis == sensors::lms4000::SweepParams::Axis::kTilt),
        driver_(
            driver,
            [this](const sensors::lms4000::LmdScanData& t, int64_t host_us) {
              OnProfile(t, host_us);
            },
            [this](const Status& why) { OnInterrupt(why); }) {}
  ~Lms4000Source() override { driver_.Stop(); }

  Status Start() { return driver_.Start(); }

  Expected<Scan> Acquire(int timeout_s) override {
    // Checked this often for a sensor that went down while waiting: a refused reconnect
    // calls nothing back, so it is seen by polling the driver's health.
    constexpr auto kDownCheck = std::chrono::milliseconds(50);
    std::unique_lock lock(mutex_);
    const uint64_t sweeps_started_before = sweeps_started_;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
    // Sweeps are numbered as they start; one counts if its number is above the count at the
    // call (the sweep in progress at the call does not).
    auto ready = [&] { return latest_ && latest_started_ > sweeps_started_before; };
    while (!ready()) {
      // The driver knows the sensor is down once an attempt to reach it failed or its stream
      // broke and it is not streaming again: waiting for the deadline would only delay the
      // answer. Before the first attempt has ended (start-up) the wait goes on.
      const auto h = driver_.health();
      if (!h.streaming && h.connect_failures + h.disconnects > 0) {
        return Status(StatusCode::kUnavailable, "the sensor is down: " + StateOf(h));
      }
      const auto now = std::chrono::steady_clock::now();
      if (now >= deadline) {
        return Status(
            StatusCode::kDeadlineExceeded,
            "no complete sweep within " + std::to_string(timeout_s) + " s (" + StateOf(h) + ")");
      }
      cv_.wait_until(lock, std::min(deadline, now + kDownCheck));
    }
    taken_raw_ = latest_raw_;
    taken_completeness_ = latest_completeness_;
    return *latest_;
  }

  v1::ScanCompleteness TakeCompleteness() override {
    std::lock_guard lock(mutex_);
    return taken_completeness_;
  }

  std::shared_ptr<const v1::RawTelegrams> TakeRaw() override {
    std::lock_guard lock(mutex_);
    return std::move(taken_raw_);
  }

  std::string Name() const override { return spec_; }
  /// Streaming, and not every recent sweep failing: a sensor that reconnects after each stall
  /// streams now and then but delivers no scan.
  bool Healthy() const override {
    if (!driver_.health().streaming) return false;
    std::lock_guard lock(mutex_);
    return failed_in_a_row_ < kUnhealthyAfterFailedSweeps;
  }
  std::map<std::string, double> Counters() const override {
    const auto h = driver_.health();
    std::lock_guard lock(mutex_);
    return {{"connects", double(h.connects)},
            {"connect_failures", double(h.connect_failures)},
            {"disconnects", double(h.disconnects)},
            {"timeouts", double(h.timeouts)},
            {"profiles", double(h.profiles)},
            {"dropped_telegrams", double(h.dropped_telegrams)},
            {"checksum_errors", double(h.checksum_errors)},
            {"parse_errors", double(h.parse_errors)},
            {"sweeps_completed", double(completed_)},
            {"sweeps_failed", double(failed_)},
            {"last_sweep_profile_rate_hz", last_rate_hz_}};
  }
  std::string LastError() const override {
    const auto h = driver_.health();
    std::lock_guard lock(mutex_);
    if (!last_error_.ok()) return last_error_.ToString();
    return h.last_error.ok() ? "" : h.last_error.ToString();
  }

 private:
  void OnProfile(const sensors::lms4000::LmdScanData& telegram, int64_t host_us) {
    std::lock_guard lock(mutex_);
    auto out = assembler_.Add(telegram, host_us);
    if (out && !out->ok()) {
      ++failed_;
      ++failed_in_a_row_;
      last_error_ = out->status();
      raw_.reset();
    }
    // This profile opened a sweep: after the previous one completed, or as the profile that
    // failed it (an axis that turned back restarts at `start`).
    if (assembler_.in_sweep() && assembler_.profiles_in_sweep() == 1) {
      // Frames skipped for a bad checksum before this one were counted already.
      checksum_errors_at_start_ = driver_.health().checksum_errors;
      ++sweeps_started_;
      current_started_ = sweeps_started_;
      if (keep_raw_) {
        raw_ = std::make_shared<v1::RawTelegrams>();
        raw_->set_device("lms4000");
        for (const std::string& p : sweep_params_) raw_->add_sweep_params(p);
      }
    }
    if (raw_ && (assembler_.in_sweep() || out)) {
      // The telegram as the device sent it (re-serialised from the parse; the parser is
      // exact for every field it reads, tests/sensors round-trip it).
      const std::vector<uint8_t> bytes = sensors::lms4000::SerializeLmdScanData(telegram);
      auto* t = raw_->add_telegrams();
      t->set_host_time_us(host_us);
      t->set_data(bytes.data(), bytes.size());
    }
    if (!out || !out->ok()) return;
    latest_ = std::make_shared<Scan>(std::move(out->value()));
    latest_raw_ = std::move(raw_);
    latest_completeness_ = ToProto(assembler_.last_completeness(),
                                   driver_.health().checksum_errors - checksum_errors_at_start_);
    ++completed_;
    failed_in_a_row_ = 0;
    // Received profiles over their host times (the empty rows of lost ones have none).
    const auto& prof = latest_->profiles;
    const auto first = std::find_if(prof.begin(), prof.end(),
                                    [](const ProfileInfo& p) { return p.host_time_us != 0; });
    const int received = assembler_.last_completeness().received;
    if (first != prof.end() && received > 1 && prof.back().host_time_us > first->host_time_us) {
      last_rate_hz_ = 1e6 * static_cast<double>(received - 1) /
                      static_cast<double>(prof.back().host_time_us - first->host_time_us);
    }
    latest_started_ = current_started_;
    cv_.notify_all();
  }
  void OnInterrupt(const Status& why) {
    std::lock_guard lock(mutex_);
    raw_.reset();
    if (auto failed = assembler_.Interrupt(why)) {
      ++failed_;
      ++failed_in_a_row_;
      last_error_ = *failed;
    }
    cv_.notify_all();  // a waiting Acquire sees the sensor down now
  }

  // The sensor's state for messages (called with mutex_ held).
  std::string StateOf(const sensors::lms4000::Lms4000DriverHealth& h) const {
    return std::string("streaming: ") + (h.streaming ? "yes" : "no") +
           ", connect failures: " + std::to_string(h.connect_failures) +
           ", disconnects: " + std::to_string(h.disconnects) +
           ", profiles: " + std::to_string(h.profiles) +
           ", failed sweeps: " + std::to_string(failed_) +
           (last_error_.ok() ? "" : ", last error: " + last_error_.ToString()) +
           (h.last_error.ok() ? "" : ", driver: " + h.last_error.ToString());
  }

  v1::ScanCompleteness ToProto(const sensors::lms4000::SweepCompleteness& c,
                               uint64_t bad_checksums) const {
    v1::ScanCompleteness m;
    m.set_measured(true);
    m.set_rows(static_cast<uint32_t>(c.rows));
    m.set_profiles_received(static_cast<uint32_t>(c.received));
    m.set_profiles_missing(static_cast<uint32_t>(c.missing));
    m.set_missing_fraction(c.missing_fraction());
    m.set_longest_gap_profiles(static_cast<uint32_t>(c.longest_gap_profiles));
    if (tilt_)
      m.set_longest_gap_deg(c.longest_gap);
    else
      m.set_longest_gap_mm(c.longest_gap * 1e3);
    m.set_lost_telegrams(c.lost_telegrams);
    m.set_bad_checksum_telegrams(bad_checksums);
    return m;
  }

  // Two, not one: a single sweep cut by a reconnect does not flap the health.
  static constexpr uint64_t kUnhealthyAfterFailedSweeps = 2;

  std::string spec_;
  bool keep_raw_ = false;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  sensors::lms4000::SweepAssembler assembler_;
  std::shared_ptr<Scan> latest_;
  std::shared_ptr<v1::RawTelegrams> raw_, latest_raw_, taken_raw_;
  std::vector<std::string> sweep_params_;
  bool tilt_ = true;
  uint64_t checksum_errors_at_start_ = 0;
  v1::ScanCompleteness latest_completeness_, taken_completeness_;
  uint64_t sweeps_started_ = 0, current_started_ = 0, latest_started_ = 0;
  uint64_t failed_ = 0, completed_ = 0, failed_in_a_row_ = 0;
  double last_rate_hz_ = 0;
  Status last_error_;
  sensors::lms4000::Lms4000Driver driver_;  // last: its thread calls into the members above
};

}  // namespace

Expected<std::unique_ptr<ScanSource>> MakeSource(const SourceConfig& config, bool keep_raw) {
  if (Status s = config.Validate(); !s.ok()) return s;
  const size_t colon = config.spec.find(':');
  const std::string kind = config.spec.substr(0, colon);
  const std::string arg = config.spec.substr(colon + 1);
  if (kind == "simulator") {
    auto preset =
        arg == "default" ? Expected<sim::ScenePreset>(sim::DefaultPreset()) : sim::FindPreset(arg);
    if (!preset.ok())
      return NotFound("source.spec = '" + config.spec + "': " + preset.status().message());
    return std::unique_ptr<ScanSource>(new SimulatorSource(preset.value(), config.seed));
  }
  if (kind == "replay") {
    std::error_code ec;
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(arg, ec)) {
      const std::string ext = e.path().extension().string();
      const bool hidden = e.path().filename().string().front() == '.';  // temp files of writes
      if (e.is_regular_file() && !hidden && (ext == ".ply" || ext == ".pcd" || ext == ".stvrec")) {
        files.push_back(e.path().string());
      }
    }
    if (ec) return NotFound("source.spec = '" + config.spec + "': " + ec.message());
    if (files.empty()) {
      return NotFound("source.spec = '" + config.spec + "': no .ply, .pcd or .stvrec scans in " +
                      arg);
    }
    std::sort(files.begin(), files.end());
    return std::unique_ptr<ScanSource>(new ReplaySource(arg, std::move(files)));
  }
  // lms4000:HOST:PORT (validated above)
  std::string host;
  int port = 0;
  if (Status st = ParseHostPort(arg, "source.spec", host, port); !st.ok()) return st;
  sensors::lms4000::Lms4000DriverParams driver = config.driver;
  driver.host = host;
  driver.port = static_cast<uint16_t>(port);
  auto source = std::make_unique<Lms4000Source>(config.spec, driver, config.sweep, keep_raw);
  if (Status st = source->Start(); !st.ok()) {
    return Status(st.code(), "source.spec = '" + config.spec + "': " + st.message());
  }
  return std::unique_ptr<ScanSource>(std::move(source));
}

}  // namespace stevedore::service
