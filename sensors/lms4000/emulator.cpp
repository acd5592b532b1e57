#include "sensors/lms4000/emulator.hpp"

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
#include <cmath>
#include <cstring>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "sensors/lms4000/cola_b.hpp"
#include "sensors/lms4000/lmd_scandata.hpp"

namespace stevedore::sensors::lms4000 {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kPollSliceMs = 20;         ///< how often blocking waits look at the stop flag [ms]
constexpr int32_t kStartAngle = 550000;  ///< [1/10000 deg], LMS4000 device convention
constexpr uint16_t kAngularStep = 833;   ///< [1/10000 deg]
// SopasErrorName codes (sick_scan_xd SopasBase::convertSopasErrorCodeToText).
constexpr uint16_t kErrAccessDenied = 1;
constexpr uint16_t kErrUnknownMethod = 2;
constexpr uint16_t kErrUnknownVariable = 3;

std::vector<uint8_t> Args(std::initializer_list<uint8_t> bytes) { return bytes; }

}  // namespace

Status Lms4000EmulatorParams::Validate() const {
  if (!(rate_hz >= 0) || !std::isfinite(rate_hz))
    return InvalidArgument("emulator.rate_hz = " + std::to_string(rate_hz) + ", must be >= 0");
  auto non_negative = [](const char* name, int v) -> Status {
    if (v < 0)
      return InvalidArgument(std::string("emulator.") + name + " = " + std::to_string(v) +
                             ", must be >= 0");
    return Status::Ok();
  };
  for (auto [name, v] : {std::pair{"drop_after_telegrams", drop_after_telegrams},
                         {"drop_connections", drop_connections},
                         {"corrupt_every", corrupt_every},
                         {"split_bytes", split_bytes},
                         {"stall_after_telegrams", stall_after_telegrams},
                         {"stall_ms", stall_ms},
                         {"stall_connections", stall_connections}})
    if (Status s = non_negative(name, v); !s.ok()) return s;
  if (merge_frames < 1)
    return InvalidArgument("emulator.merge_frames = " + std::to_string(merge_frames) +
                           ", must be >= 1");
  if (Status s = non_negative("drop_burst", drop_burst); !s.ok()) return s;
  if (drop_burst_row < -1)
    return InvalidArgument("emulator.drop_burst_row = " + std::to_string(drop_burst_row) +
                           ", must be >= -1 (-1 = centred)");
  for (auto [name, v] :
       {std::pair{"drop_fraction", drop_fraction}, {"corrupt_fraction", corrupt_fraction}})
    if (!(v >= 0 && v <= 1))
      return InvalidArgument(std::string("emulator.") + name + " = " + std::to_string(v) +
                             ", must be in [0, 1]");
  return Status::Ok();
}

struct Lms4000Emulator::Impl {
  Scan scan;
  Lms4000EmulatorParams params;
  int listen_fd = -1;
  std::thread thread;
  std::atomic<bool> stop{false};

  mutable std::mutex mutex;
  mutable std::condition_variable cv;
  Lms4000EmulatorStats stats;  ///< guarded by mutex

  // Device state (emulator thread only).
  size_t row = 0;       ///< next row to send
  uint64_t sweeps = 0;  ///< completed passes over the scan (shifts the device clock)
  uint16_t telegram_counter = 0;
  uint16_t scan_counter = 0;
  int64_t sweep_duration_us = 0;
  int streaming_connections = 0;  ///< connections on which streaming started
  std::mt19937_64 fault_rng;      ///< drop_fraction, corrupt_fraction
  std::uniform_real_distribution<double> u01{0.0, 1.0};

  /// Whether the telegram of row `r` is lost (drop_burst, drop_fraction).
  bool Dropped(size_t r) {
    const int rows = static_cast<int>(scan.profiles.size());
    const int burst = std::min(params.drop_burst, rows);
    const int first =
        params.drop_burst_row >= 0 ? params.drop_burst_row : std::max(0, (rows - burst) / 2);
    const int k = static_cast<int>(r);
    if (burst > 0 && k >= first && k < first + burst) return true;
    return params.drop_fraction > 0 && u01(fault_rng) < params.drop_fraction;
  }

  void Count(uint64_t Lms4000EmulatorStats::*field, uint64_t n = 1) {
    {
      std::lock_guard lock(mutex);
      stats.*field += n;
    }
    cv.notify_all();
  }

  /// Writes all of `bytes`, in chunks of params.split_bytes if set. False on error or stop.
  bool SendAll(int fd, std::span<const uint8_t> bytes) {
    const size_t chunk =
        params.split_bytes > 0 ? static_cast<size_t>(params.split_bytes) : bytes.size();
    size_t done = 0;
    while (done < bytes.size()) {
      if (stop) return false;
      const size_t n = std::min(chunk, bytes.size() - done);
      const ssize_t sent = ::send(fd, bytes.data() + done, n, MSG_NOSIGNAL);
      if (sent > 0) {
        done += static_cast<size_t>(sent);
        continue;
      }
      if (sent < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
        pollfd p{fd, POLLOUT, 0};
        ::poll(&p, 1, kPollSliceMs);
        continue;
      }
      return false;
    }
    return true;
  }

  LmdScanData Telegram(size_t r) {
    const int cols = scan.cols();
    const ProfileInfo& info = scan.profiles[r];
    LmdScanData t;
    t.serial_number = params.serial_number;
    t.telegram_counter = telegram_counter++;
    t.scan_counter = scan_counter++;
    const int64_t time_us = info.device_time_us + static_cast<int64_t>(sweeps) * sweep_duration_us;
    t.time_since_startup_us = static_cast<uint32_t>(time_us);
    t.time_of_transmission_us = static_cast<uint32_t>(time_us);
    t.scan_frequency = 60000;                                           // 600 Hz in 1/100 Hz
    t.measurement_frequency = static_cast<uint32_t>(cols * 600 / 100);  // [100 Hz]
    t.encoders.push_back({static_cast<uint32_t>(info.encoder_ticks), 0});
    LmdChannel16 dist{"DIST1", 0.1F, 0.0F, kStartAngle, kAngularStep, {}};
    LmdChannel16 rssi{"RSSI1", 1.0F, 0.0F, kStartAngle, kAngularStep, {}};
    dist.data.assign(static_cast<size_t>(cols), 0);
    rssi.data.assign(static_cast<size_t>(cols), 0);
    const double oz = std::isfinite(info.sweep_position_m) ? info.sweep_position_m : 0.0;
    for (int c = 0; c < cols; ++c) {
      const size_t i = r * static_cast<size_t>(cols) + static_cast<size_t>(c);
      if (!scan.IsValid(i)) continue;
      const auto& p = (*scan.points)[i];
      const double dz = p.z - oz;
      const double range_m = std::sqrt(double{p.x} * p.x + double{p.y} * p.y + dz * dz);
      const long raw = std::lround(range_m * 1e4);  // 0.1 mm units
      // Raw 0..15 mean "no echo", "dazzled" or reserved; the device cannot report such a range.
      if (raw < 16 || raw > 65535) continue;
      dist.data[static_cast<size_t>(c)] = static_cast<uint16_t>(raw);
      if (scan.HasIntensity())
        rssi.data[static_cast<size_t>(c)] =
            static_cast<uint16_t>(std::clamp(std::lround(scan.intensity[i]), 0L, 65535L));
    }
    t.channels16.push_back(std::move(dist));
    t.channels16.push_back(std::move(rssi));
    return t;
  }

  /// Answers one request; returns false if the connection should close.
  bool Answer(int fd, std::span<const uint8_t> payload, bool& logged_in, bool& streaming) {
    auto reply = ParseReply(payload);
    std::vector<uint8_t> answer;
    bool unknown = false;
    if (!reply.ok()) {
      answer = {'s', 'F', 'A', 0x00, static_cast<uint8_t>(kErrUnknownMethod)};
      unknown = true;
    } else {
      const std::string& type = reply->command_type;
      const std::string& name = reply->name;
      auto fail = [&](uint16_t code) {
        answer = {'s', 'F', 'A', static_cast<uint8_t>(code >> 8), static_cast<uint8_t>(code)};
      };
      if (type == "sMN" && name == "SetAccessMode") {
        // sick_scan_xd: level 3 + 0xF4724744 (authorized client) or level 4 + 0x81BE23AA.
        const auto& a = reply->arguments;
        bool ok = false;
        if (a.size() == 5) {
          const uint32_t hash =
              uint32_t{a[1]} << 24 | uint32_t{a[2]} << 16 | uint32_t{a[3]} << 8 | a[4];
          ok = (a[0] == kUserLevelAuthorizedClient && hash == kPasswordAuthorizedClient) ||
               (a[0] == kUserLevelService && hash == kPasswordService);
        }
        logged_in = logged_in || ok;
        answer = BuildCommandPayload("sAN", name, Args({static_cast<uint8_t>(ok ? 1 : 0)}));
      } else if (type == "sRN" && name == "LMPoutputRange") {
        // status u16 1, angular step u32, start i32, stop i32 [1/10000 deg].
        ColaBWriter w;
        w.U16(1)
            .U32(kAngularStep)
            .I32(kStartAngle)
            .I32(kStartAngle + kAngularStep * (std::max(scan.cols(), 1) - 1));
        answer = BuildCommandPayload("sRA", name, w.bytes());
      } else if (type == "sWN" && (name == "LMPoutputRange" || name == "LMDscandatacfg")) {
        if (!logged_in) {
          fail(kErrAccessDenied);
        } else {
          answer = BuildCommandPayload("sWA", name);
        }
      } else if (type == "sMN" && name == "LMCstartmeas") {
        if (!logged_in) {
          fail(kErrAccessDenied);
        } else {
          answer = BuildCommandPayload("sAN", name, Args({0}));  // 0 = no error
        }
      } else if (type == "sMN" && name == "LMCstopmeas") {
        answer = BuildCommandPayload("sAN", name, Args({0}));
      } else if (type == "sMN" && name == "Run") {
        answer = BuildCommandPayload("sAN", name, Args({1}));  // 1 = success
        logged_in = false;  // Run leaves the configuration user level
      } else if (type == "sEN" && name == "LMDscandata") {
        const bool enable = !reply->arguments.empty() && reply->arguments[0] != 0;
        if (enable && !streaming) ++streaming_connections;
        streaming = enable;
        answer = BuildCommandPayload("sEA", name, Args({static_cast<uint8_t>(enable ? 1 : 0)}));
      } else {
        fail(type.size() == 3 && (type[1] == 'R' || type[1] == 'W') ? kErrUnknownVariable
                                                                    : kErrUnknownMethod);
        unknown = true;
      }
    }
    Count(&Lms4000EmulatorStats::commands);
    if (unknown) Count(&Lms4000EmulatorStats::unknown_commands);
    const std::vector<uint8_t> frame = BuildColaBFrame(answer);
    return SendAll(fd, frame);
  }

  void Serve(int fd) {
    ColaBFramer framer;
    bool logged_in = false;
    bool streaming = false;
    bool was_streaming = false;
    int sent_here = 0;
    bool stalled = false;
    int connection_index = -1;  // among streaming connections
    const bool paced = params.rate_hz > 0;
    const auto period = paced ? std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(1.0 / params.rate_hz))
                              : Clock::duration::zero();
    Clock::time_point next = Clock::now();
    std::vector<uint8_t> rx(4096);

    while (!stop) {
      // Wait for a request, or until the next telegram is due.
      int timeout_ms = kPollSliceMs;
      if (streaming) {
        const auto wait = std::chrono::ceil<std::chrono::milliseconds>(next - Clock::now());
        timeout_ms = static_cast<int>(std::clamp<int64_t>(wait.count(), 0, kPollSliceMs));
      }
      pollfd p{fd, POLLIN, 0};
      const int ready = ::poll(&p, 1, timeout_ms);
      if (ready < 0 && errno != EINTR) return;
      if (ready > 0) {
        const ssize_t n = ::recv(fd, rx.data(), rx.size(), 0);
        if (n == 0) return;  // client closed
        if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return;
        if (n > 0) {
          for (auto& f : framer.Feed(std::span(rx.data(), static_cast<size_t>(n))))
            if (!Answer(fd, f.payload, logged_in, streaming)) return;
        }
      }
      if (streaming && !was_streaming) {
        was_streaming = true;
        connection_index = streaming_connections - 1;
        next = Clock::now();
      }
      if (!streaming || Clock::now() < next) continue;

      // Fault: stall once.
      if (!stalled && params.stall_after_telegrams > 0 && params.stall_ms > 0 &&
          connection_index < params.stall_connections &&
          sent_here >= params.stall_after_telegrams) {
        stalled = true;
        Count(&Lms4000EmulatorStats::stalls);
        const auto until = Clock::now() + std::chrono::milliseconds(params.stall_ms);
        while (!stop && Clock::now() < until) {
          // Keep reading (and dropping) requests so the client's close is noticed.
          pollfd q{fd, POLLIN, 0};
          if (::poll(&q, 1, kPollSliceMs) > 0) {
            const ssize_t n = ::recv(fd, rx.data(), rx.size(), 0);
            if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) return;
          }
        }
        next = Clock::now();
        continue;
      }

      // Build up to merge_frames telegrams into one buffer.
      std::vector<uint8_t> out;
      int in_buffer = 0;
      bool drop = false;
      while (in_buffer < params.merge_frames) {
        if (params.drop_after_telegrams > 0 && connection_index < params.drop_connections &&
            sent_here >= params.drop_after_telegrams) {
          drop = true;
          break;
        }
        if (Dropped(row)) {
          // Lost: the device's counters and clock move on, nothing is sent.
          ++telegram_counter;
          ++scan_counter;
          Count(&Lms4000EmulatorStats::dropped);
          if (++row == scan.profiles.size()) {
            row = 0;
            ++sweeps;
          }
          if (paced) next += period;
          break;  // paced: the next one is due a period later; unpaced: look at stop first
        }
        std::vector<uint8_t> frame = BuildColaBFrame(SerializeLmdScanData(Telegram(row)));
        uint64_t total = 0;
        {
          std::lock_guard lock(mutex);
          total = stats.telegrams + static_cast<uint64_t>(in_buffer) + 1;
        }
        bool corrupt = false;
        if ((params.corrupt_every > 0 &&
             total % static_cast<uint64_t>(params.corrupt_every) == 0) ||
            (params.corrupt_fraction > 0 && u01(fault_rng) < params.corrupt_fraction)) {
          frame.back() ^= 0xFF;
          corrupt = true;
        }
        out.insert(out.end(), frame.begin(), frame.end());
        if (corrupt) Count(&Lms4000EmulatorStats::corrupted);
        ++in_buffer;
        ++sent_here;
        if (++row == scan.profiles.size()) {
          row = 0;
          ++sweeps;
        }
        if (paced) next += period;
      }
      if (!out.empty()) {
        if (!SendAll(fd, out)) return;
        Count(&Lms4000EmulatorStats::telegrams, static_cast<uint64_t>(in_buffer));
      }
      if (drop) {
        Count(&Lms4000EmulatorStats::drops);
        return;
      }
      // After a long hiccup do not burst to catch up: a device sends at its rate.
      if (paced && Clock::now() - next > std::chrono::milliseconds(100)) next = Clock::now();
    }
  }

  void Run() {
    while (!stop) {
      pollfd p{listen_fd, POLLIN, 0};
      if (::poll(&p, 1, kPollSliceMs) <= 0) continue;
      const int fd = ::accept(listen_fd, nullptr, nullptr);
      if (fd < 0) continue;
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
      Count(&Lms4000EmulatorStats::connections);
      Serve(fd);
      ::shutdown(fd, SHUT_RDWR);
      ::close(fd);
    }
  }
};

Lms4000Emulator::Lms4000Emulator(Scan scan, const Lms4000EmulatorParams& params)
    : impl_(std::make_unique<Impl>()) {
  impl_->scan = std::move(scan);
  impl_->params = params;
  impl_->fault_rng.seed(params.fault_seed);
}

Lms4000Emulator::~Lms4000Emulator() { Stop(); }

Status Lms4000Emulator::Start() {
  if (impl_->thread.joinable()) return FailedPrecondition("emulator already started");
  if (Status s = impl_->params.Validate(); !s.ok()) return s;
  const Scan& scan = impl_->scan;
  if (scan.rows() < 1 || scan.cols() < 1 ||
      scan.profiles.size() != static_cast<size_t>(scan.rows()))
    return InvalidArgument("emulator: the scan must be organised with one ProfileInfo per row (" +
                           std::to_string(scan.rows()) + " rows, " +
                           std::to_string(scan.profiles.size()) + " profiles)");
  if (scan.cols() > 65535)
    return InvalidArgument("emulator: " + std::to_string(scan.cols()) +
                           " beams per profile, at most 65535 fit a telegram");
  if (scan.rows() > 1)
    impl_->sweep_duration_us = scan.profiles.back().device_time_us -
                               scan.profiles.front().device_time_us +
                               (scan.profiles[1].device_time_us - scan.profiles[0].device_time_us);

  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return {StatusCode::kUnavailable, std::string("socket: ") + std::strerror(errno)};
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(impl_->params.port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 4) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    const std::string err = std::strerror(errno);
    ::close(fd);
    return {StatusCode::kUnavailable, "emulator: cannot listen on 127.0.0.1:" +
                                          std::to_string(impl_->params.port) + ": " + err};
  }
  impl_->listen_fd = fd;
  port_ = ntohs(addr.sin_port);
  impl_->stop = false;
  impl_->thread = std::thread([impl = impl_.get()] { impl->Run(); });
  return Status::Ok();
}

void Lms4000Emulator::Stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  impl_->stop = true;
  impl_->thread.join();
  ::close(impl_->listen_fd);
  impl_->listen_fd = -1;
}

Lms4000EmulatorStats Lms4000Emulator::stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

bool Lms4000Emulator::WaitForTelegrams(uint64_t telegrams, int timeout_ms) const {
  std::unique_lock lock(impl_->mutex);
  return impl_->cv.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                            [&] { return impl_->stats.telegrams >= telegrams; });
}

}  // namespace stevedore::sensors::lms4000
