#include "apps/stevedore/replay_plc.hpp"

#include <chrono>
#include <cstdio>
#include <mutex>
#include <thread>

#include "plc/modbus_server.hpp"

namespace stevedore::cli {
namespace {

class ReplayPlcBackend final : public plc::PlcBackend {
 public:
  explicit ReplayPlcBackend(std::vector<plc::PlcResult> results) : results_(std::move(results)) {}

  plc::PlcResult CaptureAndDetect(int parameter_set) override {
    std::lock_guard lock(mutex_);
    if (parameter_set != 0) return Code(plc::ResultCode::kBadParameter);
    if (next_ >= results_.size()) return Code(plc::ResultCode::kCaptureFailed);  // replay over
    return Flagged(next_++);
  }
  plc::PlcResult DetectLast(int parameter_set) override {
    std::lock_guard lock(mutex_);
    if (parameter_set != 0) return Code(plc::ResultCode::kBadParameter);
    if (next_ == 0) return Code(plc::ResultCode::kCaptureFailed);
    return Flagged(next_ - 1);
  }
  Status SelectParameterSet(int parameter_set) override {
    if (parameter_set == 0) return {};
    return OutOfRange("parameter_set = " + std::to_string(parameter_set) +
                      ": a dry run replays with the replay's own parameters (set 0 only)");
  }
  bool SensorOk() override { return true; }
  size_t served() const {
    std::lock_guard lock(mutex_);
    return next_;
  }

 private:
  static plc::PlcResult Code(plc::ResultCode code) {
    plc::PlcResult r;
    r.code = code;
    return r;
  }
  plc::PlcResult Flagged(size_t i) const {
    plc::PlcResult r = results_[i];
    r.id = static_cast<uint32_t>(i + 1);  // the scan's position in the replay
    for (plc::PlcObject& o : r.objects) o.flags |= plc::object_flag::kReplay;
    return r;
  }

  mutable std::mutex mutex_;
  std::vector<plc::PlcResult> results_;
  size_t next_ = 0;
};

}  // namespace

Expected<PlcPushOptions> ParsePlcPushOptions(const Args& args) {
  PlcPushOptions o;
  plc::ModbusServerConfig listen;  // reuse its HOST:PORT parser
  const std::string target = args.GetOr("plc-push", "");
  if (Status s = plc::SetListenAddress(target, &listen); !s.ok() || listen.listen_port == 0) {
    return InvalidArgument("--plc-push = '" + target + "' is not HOST:PORT of the PLC");
  }
  o.config.plc_host = listen.listen_host;
  o.config.plc_port = listen.listen_port;
  auto& h = o.config.handshake;
  h.frame = plc::Frame::kSensor;  // replays have no base frame unless their parameters had one
  if (auto f = args.Get("plc-frame")) {
    auto v = plc::ParseFrame(*f);
    if (!v.ok() || v.value() == plc::Frame::kContainer)
      return InvalidArgument("--plc-frame = '" + *f + "' is not one of sensor|robot_base");
    h.frame = v.value();
  }
  if (auto w = args.Get("plc-word-order")) {
    auto v = plc::ParseWordOrder(*w);
    if (!v.ok()) return InvalidArgument("--plc-word-order = '" + *w + "' is not one of abcd|cdab");
    h.word_order = v.value();
  }
  if (auto c = args.Get("plc-orientation")) {
    auto v = ParseEulerConvention(*c);
    if (!v.ok())
      return InvalidArgument("--plc-orientation = '" + *c +
                             "' is not one of zyx_kuka_abc|xyz_fixed|quaternion");
    h.orientation = v.value();
  }
  h.watchdog_ms = 0;  // a commissioning PLC may not send a heartbeat
  for (const auto& [flag, field] :
       {std::pair<const char*, int*>{"plc-command-address", &o.config.command_address},
        {"plc-result-address", &o.config.result_address}}) {
    auto v = args.GetInt(flag, *field);
    if (!v) return v.status();
    *field = static_cast<int>(*v);
  }
  auto t = args.GetDouble("plc-timeout-s", o.timeout_s);
  if (!t) return t.status();
  if (!(*t > 0)) return InvalidArgument("--plc-timeout-s must be > 0");
  o.timeout_s = *t;
  if (Status s = o.config.Validate(); !s.ok()) return InvalidArgument("--plc-*: " + s.message());
  return o;
}

Status PushReplayToPlc(std::vector<plc::PlcResult> results, const PlcPushOptions& options) {
  const size_t n = results.size();
  ReplayPlcBackend backend(std::move(results));
  auto client = plc::ModbusPushClient::Start(options.config, &backend);
  if (!client.ok()) return client.status();
  std::fprintf(stderr,
               "stevedore replay: dry run: serving %zu results to the PLC at %s:%d (objects "
               "flagged 'replayed'); each capture command of the PLC takes the next\n",
               n, options.config.plc_host.c_str(), options.config.plc_port);
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(options.timeout_s * 1000));
  size_t shown = static_cast<size_t>(-1);
  while (std::chrono::steady_clock::now() < deadline) {
    const size_t served = backend.served();
    if (served != shown) {
      std::fprintf(stderr, "\rplc: %zu/%zu results fetched", served, n);
      shown = served;
    }
    if (served >= n) {
      // Done when the PLC has acknowledged the last result (it may still be paging it).
      const auto block = client.value()->VisionBlock();
      const uint16_t bits = block[plc::reg::kStatusBits - plc::kVisionBlockStart];
      const uint16_t done = block[plc::reg::kDoneSeq - plc::kVisionBlockStart];
      const uint16_t ack = block[plc::reg::kAckSeq - plc::kVisionBlockStart];
      if (done == ack && !(bits & plc::status_bit::kResultValid) && !(bits & plc::status_bit::kBusy)) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  client.value()->Stop();
  std::fprintf(stderr, "\n");
  const auto block = client.value()->VisionBlock();
  const bool acked = !(block[plc::reg::kStatusBits - plc::kVisionBlockStart] & plc::status_bit::kResultValid);
  if (backend.served() < n || !acked) {
    return Status(StatusCode::kDeadlineExceeded,
                  "--plc-push: the PLC fetched " + std::to_string(backend.served()) + " of " +
                      std::to_string(n) + " results" + (acked ? "" : " and did not acknowledge the last") +
                      " within --plc-timeout-s " +
                      std::to_string(options.timeout_s) + " s");
  }
  return {};
}

}  // namespace stevedore::cli
