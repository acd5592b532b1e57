#pragma once
// Shared by the LMS4000 emulator and driver tests: one small simulator sweep, a minimal CoLa-B
// client, and the scan comparison "assembled == simulated within quantisation".

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "sensors/lms4000/cola_b.hpp"
#include "sensors/lms4000/lmd_scandata.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/scan.hpp"

namespace stevedore::sensors::lms4000::testing {

inline constexpr int kProfiles = 200;
inline constexpr double kSweepStartDeg = -24.0;  ///< simulator preset default
inline constexpr double kSweepEndDeg = 38.0;

/// The default scene, seed 7, 200 profiles (kept small so the tests run fast).
inline const Scan& SimScan() {
  static const Scan scan = [] {
    const sim::ScenePreset& preset = sim::DefaultPreset();
    sim::SimParams params = sim::ParamsForPreset(preset);
    params.sweep.profiles = kProfiles;
    auto result = sim::Simulate(sim::BuildScene(preset, 7), params, 7);
    return result.ok() ? std::move(result->scan) : Scan{};
  }();
  return scan;
}

/// A blocking CoLa-B client for talking to the emulator directly.
class RawClient {
 public:
  explicit RawClient(uint16_t port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_port = htons(port);
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&sa), sizeof sa) == 0;
  }
  ~RawClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool connected() const { return connected_; }

  bool Send(const std::vector<uint8_t>& payload) {
    const auto frame = BuildColaBFrame(payload);
    return ::send(fd_, frame.data(), frame.size(), MSG_NOSIGNAL) ==
           static_cast<ssize_t>(frame.size());
  }
  /// The next frame's payload, or an empty vector after `timeout_ms` / on close.
  std::vector<uint8_t> Next(int timeout_ms = 5000) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    uint8_t buf[8192];
    while (pending_.empty()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                            deadline - std::chrono::steady_clock::now())
                            .count();
      if (left <= 0) return {};
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return {};
      for (auto& f : framer_.Feed(std::span<const uint8_t>(buf, static_cast<size_t>(n))))
        pending_.push_back(std::move(f.payload));
    }
    auto out = std::move(pending_.front());
    pending_.erase(pending_.begin());
    return out;
  }
  /// Sends a request and returns the parsed answer (kOther with empty type if none came).
  Reply Ask(const std::vector<uint8_t>& payload) {
    if (!Send(payload)) return {};
    auto bytes = Next();
    if (bytes.empty()) return {};
    auto reply = ParseReply(bytes);
    return reply.ok() ? std::move(*reply) : Reply{};
  }
  const ColaBFramerStats& framer_stats() const { return framer_.stats(); }

 private:
  int fd_ = -1;
  bool connected_ = false;
  ColaBFramer framer_;
  std::vector<std::vector<uint8_t>> pending_;
};

/// Every row of `got` equals the simulator row with the same encoder ticks: same validity, point
/// error < 0.2 mm (0.1 mm range quantum + float rounding), same intensity, same metadata.
/// Device times are compared relative to the first row. Rows of lost profiles (host time 0, the
/// sweep assembler's mark) are not compared. Returns the number of rows compared.
inline int ExpectMatchesSim(const Scan& got, const Scan& sim) {
  EXPECT_TRUE(got.Validate().ok()) << got.Validate().ToString();
  EXPECT_EQ(got.cols(), sim.cols());
  EXPECT_EQ(got.profiles.size(), static_cast<size_t>(got.rows()));
  if (got.cols() != sim.cols()) return 0;
  std::map<int64_t, int> sim_row;
  for (int k = 0; k < sim.rows(); ++k)
    sim_row[sim.profiles[static_cast<size_t>(k)].encoder_ticks] = k;
  const size_t cols = static_cast<size_t>(sim.cols());
  int failures = 0;
  int compared = 0;
  for (int k = 0; k < got.rows() && failures < 10; ++k) {
    const ProfileInfo& g = got.profiles[static_cast<size_t>(k)];
    if (g.host_time_us == 0) continue;
    ++compared;
    auto it = sim_row.find(g.encoder_ticks);
    if (it == sim_row.end()) {
      ADD_FAILURE() << "row " << k << ": encoder " << g.encoder_ticks << " is no simulator row";
      ++failures;
      continue;
    }
    const ProfileInfo& s = sim.profiles[static_cast<size_t>(it->second)];
    // Later passes over the sweep run on a later device clock: compare times relative to row 0.
    const int64_t sim0 =
        sim.profiles[static_cast<size_t>(sim_row[got.profiles[0].encoder_ticks])].device_time_us;
    EXPECT_EQ(g.device_time_us - got.profiles[0].device_time_us, s.device_time_us - sim0);
    EXPECT_NEAR(g.sweep_angle_rad, s.sweep_angle_rad, 1e-6);
    EXPECT_GT(g.host_time_us, 0);
    for (size_t c = 0; c < cols; ++c) {
      const size_t gi = static_cast<size_t>(k) * cols + c;
      const size_t si = static_cast<size_t>(it->second) * cols + c;
      if (got.IsValid(gi) != sim.IsValid(si)) {
        ADD_FAILURE() << "row " << k << " col " << c << ": valid " << got.IsValid(gi)
                      << " vs simulator " << sim.IsValid(si);
        if (++failures >= 10) break;
        continue;
      }
      if (!sim.IsValid(si)) continue;
      const auto& a = (*got.points)[gi];
      const auto& b = (*sim.points)[si];
      const double err =
          std::sqrt(double(a.x - b.x) * (a.x - b.x) + double(a.y - b.y) * (a.y - b.y) +
                    double(a.z - b.z) * (a.z - b.z));
      if (err >= 0.2e-3 + 2e-6 || got.intensity[gi] != sim.intensity[si]) {
        ADD_FAILURE() << "row " << k << " col " << c << ": point error " << err * 1e3
                      << " mm, intensity " << got.intensity[gi] << " vs " << sim.intensity[si];
        if (++failures >= 10) break;
      }
    }
  }
  return compared;
}

}  // namespace stevedore::sensors::lms4000::testing
