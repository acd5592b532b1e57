#pragma once
// A stand-in PLC for push-mode tests: a plain libmodbus mapping server with holding registers
// that the test (the PLC program) reads and writes, serving several clients; also the reference
// server of bench/plc_bench.cpp.

#include <arpa/inet.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace stevedore::plc::testing {

/// How the stand-in listens and answers.
struct StandInPlcOptions {
  uint16_t port = 0;          ///< 0 = ephemeral
  int registers = 1000;       ///< holding registers from address 0
  bool tcp_no_delay = false;  ///< TCP_NODELAY on accepted sockets (bench_plc's reference)
};

/// A PLC's Modbus server: holding registers the PLC program (the test) reads and writes. One
/// select() thread serves every client with modbus_receive + modbus_reply on the mapping, under
/// one uncontended lock (Get/Set take it too), so bench/plc_bench.cpp uses it as the plainest
/// libmodbus server to compare ours with.
class StandInPlc {
 public:
  /// Listens on `port` (0 = ephemeral) with 1000 registers.
  explicit StandInPlc(uint16_t port = 0) : StandInPlc(StandInPlcOptions{.port = port}) {}
  explicit StandInPlc(const StandInPlcOptions& options) : options_(options) {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    const int one = 1;
    ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(options.port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ok_ = ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
          ::listen(listen_fd_, 16) == 0;
    socklen_t len = sizeof(a);
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    ctx_ = modbus_new_tcp("127.0.0.1", port_);
    mapping_ = modbus_mapping_new(0, 0, options.registers, 0);
    thread_ = std::thread([this] { Loop(); });
  }
  ~StandInPlc() {
    stop_ = true;
    thread_.join();
    for (int fd : clients_) ::close(fd);
    ::close(listen_fd_);
    modbus_mapping_free(mapping_);
    modbus_free(ctx_);
  }
  bool ok() const { return ok_; }
  uint16_t port() const { return port_; }
  std::vector<uint16_t> Get(int address, int count) {
    std::lock_guard<std::mutex> lock(mu_);
    return {mapping_->tab_registers + address, mapping_->tab_registers + address + count};
  }
  void Set(int address, const std::vector<uint16_t>& v) {
    std::lock_guard<std::mutex> lock(mu_);
    std::copy(v.begin(), v.end(), mapping_->tab_registers + address);
  }
  /// Polls the registers until pred or 10 s (the PLC program's scan cycle).
  template <typename Pred>
  bool WaitFor(Pred pred) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < deadline) {
      if (pred(*this)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  }

 private:
  void Loop() {
    uint8_t req[MODBUS_TCP_MAX_ADU_LENGTH];
    while (!stop_) {
      fd_set rd;
      FD_ZERO(&rd);
      FD_SET(listen_fd_, &rd);
      int max_fd = listen_fd_;
      for (int fd : clients_) {
        FD_SET(fd, &rd);
        max_fd = std::max(max_fd, fd);
      }
      timeval tv{0, 10000};
      if (::select(max_fd + 1, &rd, nullptr, nullptr, &tv) <= 0) continue;
      if (FD_ISSET(listen_fd_, &rd)) {
        const int fd = ::accept(listen_fd_, nullptr, nullptr);
        if (fd >= 0 && options_.tcp_no_delay) {
          const int one = 1;
          ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
        }
        if (fd >= 0) clients_.push_back(fd);
      }
      for (size_t i = 0; i < clients_.size();) {
        bool keep = true;
        if (FD_ISSET(clients_[i], &rd)) {
          modbus_set_socket(ctx_, clients_[i]);
          const int n = modbus_receive(ctx_, req);
          std::lock_guard<std::mutex> lock(mu_);
          keep = n > 0 && modbus_reply(ctx_, req, n, mapping_) >= 0;
        }
        if (keep) {
          ++i;
        } else {
          ::close(clients_[i]);
          clients_.erase(clients_.begin() + static_cast<long>(i));
        }
      }
    }
  }

  StandInPlcOptions options_;
  int listen_fd_ = -1;
  uint16_t port_ = 0;
  bool ok_ = false;
  modbus_t* ctx_ = nullptr;
  modbus_mapping_t* mapping_ = nullptr;
  std::mutex mu_;
  std::vector<int> clients_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace stevedore::plc::testing
