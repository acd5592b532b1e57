// libFuzzer target: the Modbus server's request handling (plc/modbus_server.*) fed raw bytes as
// one TCP stream: MBAP frame assembly, the header checks, the PDU checks we answer ourselves and
// libmodbus's handlers behind them, the handshake writes into 0..31.
//
// The server is the real one, started once on 127.0.0.1 with an ephemeral port and a backend
// that answers at once; each input is one connection: send everything, half-close, read the
// replies until the server closes. Its frame assembly lives in the Modbus thread's receive loop
// on a socket, so loopback is the seam (no code was added to plc/ for the fuzzer).
//
// Properties checked on every input:
//  * nothing crashes, leaks or trips ASan/UBSan in either server thread;
//  * the server closes the connection after the peer's half-close within a bound (no hang);
//  * every reply is a whole Modbus TCP ADU: protocol id 0, a length of 3..254 that delimits it;
//  * every 64 inputs, a well-formed FC03 read on a new connection is answered (still serving).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include "fuzz/fuzz_check.hpp"
#include "plc/modbus_server.hpp"

namespace {

using stevedore::fuzz::Check;
namespace plc = stevedore::plc;

class InstantBackend : public plc::PlcBackend {
 public:
  plc::PlcResult CaptureAndDetect(int parameter_set) override { return Done(parameter_set); }
  plc::PlcResult DetectLast(int parameter_set) override { return Done(parameter_set); }
  stevedore::Status SelectParameterSet(int parameter_set) override {
    return parameter_set >= 0 && parameter_set < 4 ? stevedore::Status{}
                                                   : stevedore::InvalidArgument("set");
  }
  bool SensorOk() override { return true; }

 private:
  static plc::PlcResult Done(int parameter_set) {
    plc::PlcResult r;
    r.code = plc::ResultCode::kOk;
    r.id = 1;
    r.parameter_set = parameter_set;
    r.objects.resize(2);
    return r;
  }
};

plc::ModbusServer& Server() {
  static InstantBackend backend;
  static std::unique_ptr<plc::ModbusServer> server = [] {
    plc::ModbusServerConfig config;
    config.listen_host = "127.0.0.1";
    config.listen_port = 0;
    config.idle_timeout_ms = 0;
    config.evict_idle_ms = 0;
    auto s = plc::ModbusServer::Start(config, &backend);
    Check(s.ok());
    return std::move(*s);
  }();
  return *server;
}

/// Sends `bytes` on a new connection, half-closes and returns everything received until the
/// server closed; aborts if it does not close within 5 s.
std::vector<uint8_t> Exchange(const uint8_t* bytes, size_t size) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  Check(fd >= 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(Server().port());
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  Check(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0);
  std::vector<uint8_t> replies;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  size_t sent = 0;
  bool half_closed = false;
  for (;;) {
    if (sent == size && !half_closed) {
      ::shutdown(fd, SHUT_WR);
      half_closed = true;
    }
    pollfd p{fd, static_cast<short>(POLLIN | (sent < size ? POLLOUT : 0)), 0};
    Check(std::chrono::steady_clock::now() < deadline);
    if (::poll(&p, 1, 100) <= 0) continue;
    if (p.revents & POLLOUT) {
      const ssize_t n = ::send(fd, bytes + sent, size - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n > 0) sent += static_cast<size_t>(n);
      if (n < 0) sent = size;  // the server dropped us: stop sending, read what came
    }
    if (p.revents & (POLLIN | POLLHUP | POLLERR)) {
      uint8_t buf[4096];
      const ssize_t n = ::recv(fd, buf, sizeof(buf), MSG_DONTWAIT);
      if (n <= 0) break;  // closed (or reset after a drop)
      replies.insert(replies.end(), buf, buf + n);
    }
  }
  // Reset instead of FIN: no TIME_WAIT, so millions of runs do not exhaust the local ports.
  const linger no_linger{1, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_LINGER, &no_linger, sizeof(no_linger));
  ::close(fd);
  return replies;
}

void CheckReplies(const std::vector<uint8_t>& r) {
  size_t pos = 0;
  while (pos < r.size()) {
    Check(r.size() - pos >= 9);
    Check(r[pos + 2] == 0 && r[pos + 3] == 0);
    const size_t length = static_cast<size_t>(r[pos + 4] << 8 | r[pos + 5]);
    Check(length >= 3 && length <= 254);
    Check(r.size() - pos >= 6 + length);
    pos += 6 + length;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  CheckReplies(Exchange(data, size));
  static unsigned inputs = 0;
  if (++inputs % 64 == 0) {
    const uint8_t read_status[] = {0x12, 0x34, 0, 0, 0, 6, 1, 3, 0, 100, 0, 10};
    const std::vector<uint8_t> reply = Exchange(read_status, sizeof(read_status));
    Check(reply.size() == 9 + 20 && reply[0] == 0x12 && reply[1] == 0x34 && reply[7] == 3);
  }
  return 0;
}
