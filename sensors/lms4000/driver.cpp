#include "sensors/lms4000/driver.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <exception>
#include <optional>
#include <span>
#include <vector>

#include "sensors/lms4000/cola_b.hpp"

namespace stevedore::sensors::lms4000 {
namespace {

using Clock = std::chrono::steady_clock;
constexpr int kPollSliceMs = 20;  ///< how often blocking waits look at the stop flag [ms]

Status Unavailable(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
Status Deadline(std::string m) { return {StatusCode::kDeadlineExceeded, std::move(m)}; }

int64_t HostNowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int RemainingMs(Clock::time_point deadline) {
  const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return static_cast<int>(std::clamp<int64_t>(left, 0, kPollSliceMs));
}

}  // namespace

Status Lms4000DriverParams::Validate() const {
  in_addr addr{};
  if (::inet_pton(AF_INET, host.c_str(), &addr) != 1)
    return InvalidArgument("lms4000.host = '" + host + "', must be an IPv4 address");
  if (port == 0) return InvalidArgument("lms4000.port = 0, must be >= 1");
  for (auto [name, v] : {std::pair{"connect_timeout_ms", connect_timeout_ms},
                         {"reply_timeout_ms", reply_timeout_ms},
                         {"receive_timeout_ms", receive_timeout_ms}})
    if (v < 1)
      return InvalidArgument(std::string("lms4000.") + name + " = " + std::to_string(v) +
                             ", must be >= 1");
  if (reconnect_min_ms < 0)
    return InvalidArgument("lms4000.reconnect_min_ms = " + std::to_string(reconnect_min_ms) +
                           ", must be >= 0");
  if (reconnect_max_ms < reconnect_min_ms)
    return InvalidArgument("lms4000.reconnect_max_ms = " + std::to_string(reconnect_max_ms) +
                           ", must be >= reconnect_min_ms (" + std::to_string(reconnect_min_ms) +
                           ")");
  return Status::Ok();
}

struct Lms4000Driver::Impl {
  Lms4000DriverParams params;
  ProfileCallback on_profile;
  InterruptCallback on_interrupted;
  std::thread thread;
  std::atomic<bool> stop{false};

  mutable std::mutex mutex;
  mutable std::condition_variable cv;  ///< health changes; also wakes the back-off wait
  Lms4000DriverHealth health;          ///< guarded by mutex

  // Connection state (driver thread only).
  int fd = -1;
  ColaBFramer framer;
  uint64_t stream_offset = 0;
  uint64_t framer_bad_checksums = 0;  ///< framer count already added to health
  std::deque<ColaBFrame> pending;     ///< frames received but not consumed yet
  bool have_counter = false;
  uint16_t last_counter = 0;

  template <typename F>
  void Update(F&& f) {
    {
      std::lock_guard lock(mutex);
      f(health);
    }
    cv.notify_all();
  }

  void Fail(const Status& s) {
    Update([&](Lms4000DriverHealth& h) { h.last_error = s; });
  }

  /// Bad checksums count when the stream reaches them, that is with the next frame consumed
  /// (so that on_profile sees health.checksum_errors of exactly the frames before its
  /// telegram), or when the connection closes.
  void CountBadChecksums(uint64_t n) {
    if (n == 0) return;
    framer_bad_checksums += n;
    Update([&](Lms4000DriverHealth& h) { h.checksum_errors += n; });
  }

  void Close() {
    if (fd >= 0) ::close(fd);
    fd = -1;
    CountBadChecksums(framer.stats().bad_checksums - framer_bad_checksums);
    framer.Discontinuity(stream_offset);
    pending.clear();
    have_counter = false;
  }

  Status Connect() {
    in_addr addr{};
    ::inet_pton(AF_INET, params.host.c_str(), &addr);
    fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0) return Unavailable(std::string("socket: ") + std::strerror(errno));
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_port = htons(params.port);
    sa.sin_addr = addr;
    const std::string where = params.host + ":" + std::to_string(params.port);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0) {
      if (errno != EINPROGRESS)
        return Unavailable("connect " + where + ": " + std::strerror(errno));
      const auto deadline = Clock::now() + std::chrono::milliseconds(params.connect_timeout_ms);
      for (;;) {
        if (stop) return {StatusCode::kCancelled, "stopped"};
        pollfd p{fd, POLLOUT, 0};
        const int r = ::poll(&p, 1, RemainingMs(deadline));
        if (r > 0) break;
        if (Clock::now() >= deadline)
          return Deadline("connect " + where + ": no answer within " +
                          std::to_string(params.connect_timeout_ms) + " ms");
      }
      int err = 0;
      socklen_t len = sizeof err;
      ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
      if (err != 0) return Unavailable("connect " + where + ": " + std::strerror(err));
    }
    return Status::Ok();
  }

  /// `honour_stop` = false for the goodbye sent while stopping.
  Status Send(std::span<const uint8_t> payload, bool honour_stop = true) {
    const std::vector<uint8_t> frame = BuildColaBFrame(payload);
    size_t done = 0;
    const auto deadline = Clock::now() + std::chrono::milliseconds(params.reply_timeout_ms);
    while (done < frame.size()) {
      if (honour_stop && stop) return {StatusCode::kCancelled, "stopped"};
      const ssize_t n = ::send(fd, frame.data() + done, frame.size() - done, MSG_NOSIGNAL);
      if (n > 0) {
        done += static_cast<size_t>(n);
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
        if (Clock::now() >= deadline) return Deadline("send: socket blocked");
        pollfd p{fd, POLLOUT, 0};
        ::poll(&p, 1, RemainingMs(deadline));
      } else {
        return Unavailable(std::string("send: ") + std::strerror(errno));
      }
    }
    return Status::Ok();
  }

  /// Reads whatever arrives before `deadline` into `pending`. OK when at least one frame is
  /// pending; kDeadlineExceeded when none arrived in time; kUnavailable on a closed socket.
  Status Receive(Clock::time_point deadline, const char* what) {
    uint8_t buf[16384];
    while (pending.empty()) {
      if (stop) return {StatusCode::kCancelled, "stopped"};
      pollfd p{fd, POLLIN, 0};
      const int r = ::poll(&p, 1, RemainingMs(deadline));
      if (r > 0) {
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n == 0)
          return Unavailable(std::string("connection closed by the device (") + what + ")");
        if (n < 0) {
          if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
          return Unavailable(std::string("recv: ") + std::strerror(errno));
        }
        stream_offset += static_cast<uint64_t>(n);
        for (auto& f : framer.Feed(std::span<const uint8_t>(buf, static_cast<size_t>(n))))
          pending.push_back(std::move(f));
      } else if (r < 0 && errno != EINTR) {
        return Unavailable(std::string("poll: ") + std::strerror(errno));
      } else if (Clock::now() >= deadline) {
        return Deadline(std::string("no data from the device for ") + what);
      }
    }
    return Status::Ok();
  }

  /// The next received reply that is not scan data, or nullopt when none is pending. Scan
  /// data met on the way is delivered; unparsable payloads are counted and skipped.
  std::optional<Reply> TakeReply() {
    while (!pending.empty()) {
      CountBadChecksums(pending.front().bad_checksums_before);
      auto reply = ParseReply(pending.front().payload);
      pending.pop_front();
      if (!reply.ok()) {
        Update([](Lms4000DriverHealth& h) { ++h.parse_errors; });
        continue;
      }
      if (reply->kind == ReplyKind::kScanData) {
        Deliver(*reply->scan);
        continue;
      }
      return std::move(*reply);
    }
    return std::nullopt;
  }

  /// Sends a request and waits for the answer named `name` (or an sFA). Telegrams that arrive
  /// meanwhile are delivered.
  Status Command(std::span<const uint8_t> payload, const std::string& name, Reply* answer) {
    if (Status s = Send(payload); !s.ok()) return s;
    const auto deadline = Clock::now() + std::chrono::milliseconds(params.reply_timeout_ms);
    const std::string what = std::to_string(params.reply_timeout_ms) + " ms waiting for " + name;
    for (;;) {
      if (Status s = Receive(deadline, what.c_str()); !s.ok()) return s;
      while (auto reply = TakeReply()) {
        if (reply->kind == ReplyKind::kError)
          return FailedPrecondition(name + " refused by the device: sFA " +
                                    std::to_string(reply->error_code) + " (" + reply->error_name +
                                    ")");
        if (reply->name == name) {
          if (answer) *answer = std::move(*reply);
          return Status::Ok();
        }
      }
    }
  }

  Status StartUp() {
    Reply r;
    if (params.login) {
      if (Status s = Command(SetAccessModePayload(), "SetAccessMode", &r); !s.ok()) return s;
      if (r.arguments.empty() || r.arguments[0] != 1)
        return FailedPrecondition("SetAccessMode: the device rejected the password (level 3)");
    }
    if (Status s = Command(BuildCommandPayload("sRN", "LMPoutputRange"), "LMPoutputRange", &r);
        !s.ok())
      return s;
    if (Status s = Command(BuildCommandPayload("sWN", "LMDscandatacfg", params.scandatacfg),
                           "LMDscandatacfg", &r);
        !s.ok())
      return s;
    if (Status s = Command(StartMeasurementPayload(), "LMCstartmeas", &r); !s.ok()) return s;
    if (!r.arguments.empty() && r.arguments[0] != 0)
      return FailedPrecondition("LMCstartmeas answered error " + std::to_string(r.arguments[0]));
    if (Status s = Command(RunPayload(), "Run", &r); !s.ok()) return s;
    if (r.arguments.empty() || r.arguments[0] != 1)
      return FailedPrecondition("Run: the device did not leave configuration mode");
    if (Status s = Command(ScanDataEventPayload(true), "LMDscandata", &r); !s.ok()) return s;
    if (r.arguments.empty() || r.arguments[0] != 1)
      return FailedPrecondition("sEN LMDscandata: subscription not confirmed");
    return Status::Ok();
  }

  void Deliver(const LmdScanData& telegram) {
    uint64_t dropped = 0;
    if (have_counter) dropped = static_cast<uint16_t>(telegram.telegram_counter - last_counter - 1);
    have_counter = true;
    last_counter = telegram.telegram_counter;
    Update([&](Lms4000DriverHealth& h) { h.dropped_telegrams += dropped; });
    bool threw = false;
    try {
      on_profile(telegram, HostNowUs());
    } catch (...) {
      threw = true;
    }
    Update([&](Lms4000DriverHealth& h) {
      ++h.profiles;
      if (threw) ++h.callback_errors;
    });
  }

  void Interrupted(const Status& why) {
    Fail(why);
    if (!on_interrupted) return;
    try {
      on_interrupted(why);
    } catch (...) {
      Update([](Lms4000DriverHealth& h) { ++h.callback_errors; });
    }
  }

  Status Stream() {
    const std::string what = std::to_string(params.receive_timeout_ms) + " ms while streaming";
    for (;;) {
      const auto deadline = Clock::now() + std::chrono::milliseconds(params.receive_timeout_ms);
      if (Status s = Receive(deadline, what.c_str()); !s.ok()) return s;
      while (TakeReply()) {
        // Streaming: scan data is delivered inside TakeReply; other replies are not awaited.
      }
    }
  }

  void Run() {
    int backoff_ms = params.reconnect_min_ms;
    while (!stop) {
      Status s = Connect();
      if (s.ok()) s = StartUp();
      if (s.ok()) {
        backoff_ms = params.reconnect_min_ms;
        Update([](Lms4000DriverHealth& h) {
          ++h.connects;
          h.streaming = true;
        });
        s = Stream();
        const bool timeout = s.code() == StatusCode::kDeadlineExceeded;
        Update([&](Lms4000DriverHealth& h) {
          h.streaming = false;
          ++h.disconnects;
          if (timeout) ++h.timeouts;
        });
        if (stop) {
          // Best effort: unsubscribe before closing (the answer is not awaited).
          (void)Send(ScanDataEventPayload(false), /*honour_stop=*/false);
          Close();
          break;
        }
        Interrupted(s);
        Close();
        backoff_ms = params.reconnect_min_ms;
      } else {
        Close();
        if (stop) break;
        Update([&](Lms4000DriverHealth& h) {
          ++h.connect_failures;
          h.last_error = s;
        });
      }
      std::unique_lock lock(mutex);
      cv.wait_for(lock, std::chrono::milliseconds(backoff_ms), [&] { return stop.load(); });
      backoff_ms = std::min(params.reconnect_max_ms, std::max(1, backoff_ms * 2));
    }
  }
};

Lms4000Driver::Lms4000Driver(const Lms4000DriverParams& params,
                             ProfileCallback on_profile,
                             InterruptCallback on_interrupted)
    : impl_(std::make_unique<Impl>()) {
  impl_->params = params;
  impl_->on_profile = std::move(on_profile);
  impl_->on_interrupted = std::move(on_interrupted);
}

Lms4000Driver::~Lms4000Driver() { Stop(); }

Status Lms4000Driver::Start() {
  if (impl_->thread.joinable()) return FailedPrecondition("driver already started");
  if (Status s = impl_->params.Validate(); !s.ok()) return s;
  if (!impl_->on_profile) return InvalidArgument("lms4000 driver: on_profile callback is empty");
  impl_->stop = false;
  impl_->thread = std::thread([impl = impl_.get()] { impl->Run(); });
  return Status::Ok();
}

void Lms4000Driver::Stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stop = true;
  }
  impl_->cv.notify_all();
  impl_->thread.join();
}

Lms4000DriverHealth Lms4000Driver::health() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->health;
}

bool Lms4000Driver::WaitForProfiles(uint64_t profiles, int timeout_ms) const {
  std::unique_lock lock(impl_->mutex);
  return impl_->cv.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                            [&] { return impl_->health.profiles >= profiles; });
}

}  // namespace stevedore::sensors::lms4000
