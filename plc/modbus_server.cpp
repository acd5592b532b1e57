#include "plc/modbus_server.hpp"

#include <arpa/inet.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/eventfd.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <vector>

#include "plc/backend_worker.hpp"

namespace stevedore::plc {

namespace {

constexpr int kMbapSize = 7;  // transaction id, protocol id, length, unit id
// How long Stop() lets a connected PLC read the block after the last command finished: a PLC
// polls every few to a hundred milliseconds; 1 s covers a slow one and bounds the stop.
constexpr int kStopLingerMs = 1000;

Status RangeError(const std::string& field, long long value, const std::string& bound) {
  return OutOfRange("modbus." + field + " = " + std::to_string(value) + ", must be " + bound);
}

uint16_t Be16(const uint8_t* p) { return static_cast<uint16_t>((p[0] << 8) | p[1]); }

/// The exception code for a request whose counts are out of the Modbus limits, 0 if none.
/// libmodbus 3.1.6 finds these too, but answers them after sleeping the response timeout and
/// flushing the socket, which would stall every other client on the single Modbus thread.
int BadCountException(const uint8_t* req, int length) {
  const uint8_t* pdu = req + kMbapSize;
  const int pdu_len = length - kMbapSize;
  if (pdu_len < 5) return 0;
  const int n = Be16(pdu + 3);
  switch (pdu[0]) {
    case MODBUS_FC_READ_HOLDING_REGISTERS:
    case MODBUS_FC_READ_INPUT_REGISTERS:
      return n < 1 || n > MODBUS_MAX_READ_REGISTERS ? MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE : 0;
    case MODBUS_FC_READ_COILS:
    case MODBUS_FC_READ_DISCRETE_INPUTS:
      return n < 1 || n > MODBUS_MAX_READ_BITS ? MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE : 0;
    case MODBUS_FC_WRITE_MULTIPLE_REGISTERS:
      return n < 1 || n > MODBUS_MAX_WRITE_REGISTERS || pdu_len < 6 || pdu[5] != 2 * n
                 ? MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE
                 : 0;
    case MODBUS_FC_WRITE_MULTIPLE_COILS:
      return n < 1 || n > MODBUS_MAX_WRITE_BITS ? MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE : 0;
    case MODBUS_FC_WRITE_AND_READ_REGISTERS: {
      if (pdu_len < 10) return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
      const int nw = Be16(pdu + 7);
      return n < 1 || n > MODBUS_MAX_WR_READ_REGISTERS || nw < 1 ||
                     nw > MODBUS_MAX_WR_WRITE_REGISTERS || pdu[9] != 2 * nw
                 ? MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE
                 : 0;
    }
    default:
      return 0;
  }
}

/// The register range a write request touches, if it is a write with a plausible count (libmodbus
/// itself answers exception 03 to implausible counts).
struct WriteRange {
  int address = 0;
  int count = 0;
};
std::optional<WriteRange> WriteRangeOf(const uint8_t* req, int length) {
  const uint8_t* pdu = req + kMbapSize;
  const int pdu_len = length - kMbapSize;
  if (pdu_len < 5) return std::nullopt;
  switch (pdu[0]) {
    case MODBUS_FC_WRITE_SINGLE_REGISTER:
    case MODBUS_FC_MASK_WRITE_REGISTER:
      return WriteRange{Be16(pdu + 1), 1};
    case MODBUS_FC_WRITE_MULTIPLE_REGISTERS: {
      const int n = Be16(pdu + 3);
      if (n < 1 || n > MODBUS_MAX_WRITE_REGISTERS) return std::nullopt;
      return WriteRange{Be16(pdu + 1), n};
    }
    case MODBUS_FC_WRITE_AND_READ_REGISTERS: {
      if (pdu_len < 9) return std::nullopt;
      const int n = Be16(pdu + 7);
      if (n < 1 || n > MODBUS_MAX_WR_WRITE_REGISTERS) return std::nullopt;
      return WriteRange{Be16(pdu + 5), n};
    }
    default:
      return std::nullopt;
  }
}

/// The function codes libmodbus's handlers answer (our map has no coils and no input registers,
/// so those get exception 02 from them). Every other code gets exception 01 from us: libmodbus
/// 3.1.6 closes the connection on some (0x00, 0x07), reveals its version on 0x11 and wraps the
/// exception function code of codes >= 0x80.
bool HandledByLibmodbus(uint8_t function) {
  switch (function) {
    case MODBUS_FC_READ_COILS:
    case MODBUS_FC_READ_DISCRETE_INPUTS:
    case MODBUS_FC_READ_HOLDING_REGISTERS:
    case MODBUS_FC_READ_INPUT_REGISTERS:
    case MODBUS_FC_WRITE_SINGLE_COIL:
    case MODBUS_FC_WRITE_SINGLE_REGISTER:
    case MODBUS_FC_WRITE_MULTIPLE_COILS:
    case MODBUS_FC_WRITE_MULTIPLE_REGISTERS:
    case MODBUS_FC_MASK_WRITE_REGISTER:
    case MODBUS_FC_WRITE_AND_READ_REGISTERS:
      return true;
    default:
      return false;
  }
}

/// Whether the PDU of a function HandledByLibmodbus has the length its function defines (the
/// frame is delimited by the MBAP length field; libmodbus's handlers read the fields the
/// function implies without checking that they were sent).
bool PduLengthOk(const uint8_t* req, int length) {
  const uint8_t* pdu = req + kMbapSize;
  const int pdu_len = length - kMbapSize;
  switch (pdu[0]) {
    case MODBUS_FC_WRITE_MULTIPLE_COILS:
    case MODBUS_FC_WRITE_MULTIPLE_REGISTERS:
      return pdu_len >= 6 && pdu_len == 6 + pdu[5];
    case MODBUS_FC_MASK_WRITE_REGISTER:
      return pdu_len == 7;
    case MODBUS_FC_WRITE_AND_READ_REGISTERS:
      return pdu_len >= 10 && pdu_len == 10 + pdu[9];
    default:  // reads, single writes: address + count or value
      return pdu_len == 5;
  }
}

/// The 9-byte exception ADU for request `req`: its transaction and unit id, function | 0x80.
std::array<uint8_t, 9> ExceptionAdu(const uint8_t* req, uint8_t code) {
  return {req[0], req[1], 0, 0, 0, 3, req[6], static_cast<uint8_t>(req[7] | 0x80), code};
}

/// An IPv4 network: an address matches when (address & mask) == net.
struct Network {
  uint32_t net = 0, mask = 0;
  bool Contains(uint32_t address) const { return (address & mask) == net; }
};

/// "a.b.c.d" or "a.b.c.d/N", N in 0..32.
std::optional<Network> ParseNetwork(const std::string& text) {
  const size_t slash = text.find('/');
  int prefix = 32;
  if (slash != std::string::npos) {
    const std::string bits = text.substr(slash + 1);
    if (bits.empty() || bits.size() > 2 ||
        bits.find_first_not_of("0123456789") != std::string::npos)
      return std::nullopt;
    prefix = std::stoi(bits);
    if (prefix > 32) return std::nullopt;
  }
  in_addr a{};
  if (inet_pton(AF_INET, text.substr(0, slash).c_str(), &a) != 1) return std::nullopt;
  Network n;
  n.mask = prefix == 0 ? 0 : ~uint32_t{0} << (32 - prefix);
  n.net = ntohl(a.s_addr) & n.mask;
  return n;
}

}  // namespace

Status ModbusServerConfig::Validate() const {
  in_addr addr{};
  if (inet_pton(AF_INET, listen_host.c_str(), &addr) != 1)
    return InvalidArgument("modbus.listen_host = '" + listen_host +
                           "', must be an IPv4 address such as 0.0.0.0 or 127.0.0.1");
  if (listen_port < 0 || listen_port > 65535)
    return RangeError("listen_port", listen_port, "in 0..65535");
  if (max_connections < 1 || max_connections > 64)
    return RangeError("max_connections", max_connections, "in 1..64");
  if (byte_timeout_ms < 1 || byte_timeout_ms > 10000)
    return RangeError("byte_timeout_ms", byte_timeout_ms, "in 1..10000");
  if (frame_timeout_ms < 1 || frame_timeout_ms > 60000)
    return RangeError("frame_timeout_ms", frame_timeout_ms, "in 1..60000");
  if (evict_idle_ms < 0 || evict_idle_ms > 3600000)
    return RangeError("evict_idle_ms", evict_idle_ms, "in 0..3600000");
  for (const std::string& peer : allowed_peers)
    if (!ParseNetwork(peer))
      return InvalidArgument("modbus.allowed_peers: '" + peer +
                             "' is not an IPv4 address or network such as 10.0.0.5 or 10.0.0.0/24");
  if (idle_timeout_ms != 0 && idle_timeout_ms < 100)
    return RangeError("idle_timeout_ms", idle_timeout_ms, "0 (never) or >= 100");
  if (sensor_poll_ms < 10 || sensor_poll_ms > 60000)
    return RangeError("sensor_poll_ms", sensor_poll_ms, "in 10..60000");
  return handshake.Validate();
}

Status SetListenAddress(std::string_view host_port, ModbusServerConfig* config) {
  const size_t colon = host_port.rfind(':');
  const std::string text(host_port);
  if (colon == std::string_view::npos || colon == 0 || colon + 1 == host_port.size())
    return InvalidArgument("listen address '" + text + "', must be HOST:PORT, e.g. 0.0.0.0:502");
  const std::string port = text.substr(colon + 1);
  if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos)
    return InvalidArgument("listen address '" + text + "': port '" + port + "' is not a number");
  config->listen_host = text.substr(0, colon);
  config->listen_port = std::stoi(port);
  return Status::Ok();
}

struct ModbusServer::Impl {
  using Clock = Handshake::Clock;
  struct Client {
    int fd = -1;
    Clock::time_point last_request;  ///< connect or last complete request
    Clock::time_point first_byte;    ///< of the frame being received (have > 0)
    Clock::time_point last_byte;
    std::array<uint8_t, MODBUS_TCP_MAX_ADU_LENGTH> frame{};
    int have = 0;  ///< bytes of the frame received so far
  };

  Impl(const ModbusServerConfig& c, PlcBackend* b)
      : config(c), backend(b), handshake(c.handshake, Clock::now()) {}
  ~Impl() {
    for (const Client& c : clients) ::close(c.fd);
    if (listen_fd >= 0) ::close(listen_fd);
    if (wake_fd >= 0) ::close(wake_fd);
    if (mapping) modbus_mapping_free(mapping);
    if (ctx) modbus_free(ctx);
  }

  ModbusServerConfig config;
  PlcBackend* backend;
  int listen_fd = -1;
  int wake_fd = -1;
  modbus_t* ctx = nullptr;
  modbus_mapping_t* mapping = nullptr;
  std::vector<Client> clients;   // Modbus thread only
  std::vector<Network> allowed;  // from config.allowed_peers; empty = any

  mutable std::mutex mu;            // guards handshake, stats, block_reads
  std::condition_variable read_cv;  ///< a read request was answered (Stop's linger)
  uint64_t block_reads = 0;         ///< read requests answered
  Handshake handshake;
  ModbusServerStats stats;
  std::atomic<bool> stop_flag{false};
  std::unique_ptr<BackendWorker> worker;
};

Expected<std::unique_ptr<ModbusServer>> ModbusServer::Start(const ModbusServerConfig& config,
                                                            PlcBackend* backend) {
  if (Status s = config.Validate(); !s.ok()) return s;
  if (!backend) return InvalidArgument("ModbusServer::Start: backend is null");
  auto impl = std::make_unique<Impl>(config, backend);
  impl->handshake.SetSensorOk(backend->SensorOk());
  for (const std::string& peer : config.allowed_peers) impl->allowed.push_back(*ParseNetwork(peer));

  impl->listen_fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (impl->listen_fd < 0)
    return Status(StatusCode::kUnavailable, std::string("socket: ") + std::strerror(errno));
  const int one = 1;
  ::setsockopt(impl->listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(config.listen_port));
  inet_pton(AF_INET, config.listen_host.c_str(), &addr.sin_addr);
  if (::bind(impl->listen_fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(impl->listen_fd, 16) != 0)
    return Status(StatusCode::kUnavailable, "modbus: cannot listen on " + config.listen_host + ":" +
                                                std::to_string(config.listen_port) + ": " +
                                                std::strerror(errno));
  socklen_t len = sizeof(addr);
  ::getsockname(impl->listen_fd, reinterpret_cast<sockaddr*>(&addr), &len);
  const uint16_t port = ntohs(addr.sin_port);

  impl->wake_fd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  // The context only frames requests and replies; its sockets are set per request.
  impl->ctx = modbus_new_tcp("127.0.0.1", port);
  impl->mapping = modbus_mapping_new_start_address(0, 0, 0, 0, 0, kRegisterCount, 0, 0);
  if (impl->wake_fd < 0 || !impl->ctx || !impl->mapping)
    return Internal("modbus: cannot allocate the context, mapping or eventfd");
  // Constant, in the configured word order: writes above the PLC block are refused.
  const auto pattern = TestPatternRegisters(config.handshake.word_order);
  std::copy(pattern.begin(), pattern.end(), impl->mapping->tab_registers + kTestPatternStart);
  if (impl->listen_fd >= FD_SETSIZE || impl->wake_fd >= FD_SETSIZE)
    return ResourceExhausted("modbus: descriptors above FD_SETSIZE (" + std::to_string(FD_SETSIZE) +
                             "), select() cannot watch them");
  // The context only frames replies (the loop below receives): libmodbus sleeps the response
  // timeout before some exception replies; keep it negligible (see BadCountException for the
  // cases we answer ourselves).
  modbus_set_response_timeout(impl->ctx, 0, 1000);

  std::unique_ptr<ModbusServer> server(new ModbusServer(std::move(impl)));
  server->port_ = port;
  Impl& i = *server->impl_;
  // The worker first: the Modbus thread submits to it from its first request on.
  i.worker =
      std::make_unique<BackendWorker>(i.backend, &i.mu, &i.handshake, i.config.sensor_poll_ms);
  server->modbus_thread_ = std::thread([s = server.get()] { s->ModbusLoop(); });
  return server;
}

ModbusServer::ModbusServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

ModbusServer::~ModbusServer() { Stop(); }

void ModbusServer::Stop() {
  // The PLC must learn how every command it was acked ends: refuse new backend commands,
  // finish the accepted one while the Modbus side keeps answering, then give a connected PLC
  // up to kStopLingerMs to read the final block before the sockets close.
  if (modbus_thread_.joinable() && impl_->worker) {
    {
      std::lock_guard<std::mutex> lock(impl_->mu);
      impl_->handshake.RefuseBackendCommands();
    }
    impl_->worker->Stop();
    std::unique_lock<std::mutex> lock(impl_->mu);
    const uint64_t reads = impl_->block_reads;
    if (impl_->stats.open_connections > 0)
      impl_->read_cv.wait_for(lock, std::chrono::milliseconds(kStopLingerMs),
                              [&] { return impl_->block_reads > reads; });
  }
  impl_->stop_flag = true;
  const uint64_t one = 1;
  if (impl_->wake_fd >= 0) (void)!::write(impl_->wake_fd, &one, sizeof(one));
  if (modbus_thread_.joinable()) modbus_thread_.join();
  if (impl_->worker) impl_->worker->Stop();
}

void ModbusServer::PublishResult(PlcResult result) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->handshake.Publish(std::move(result), Impl::Clock::now());
}

ModbusServerStats ModbusServer::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  ModbusServerStats st = impl_->stats;
  st.commands_run = impl_->worker ? impl_->worker->commands_run() : 0;
  return st;
}

Handshake::VisionBlock ModbusServer::VisionBlock() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->handshake.vision();
}

std::optional<PoseSlots> ModbusServer::LatchedRobotPose() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->handshake.latched_robot_pose();
}

void ModbusServer::ModbusLoop() {
  Impl& s = *impl_;
  using Clock = Impl::Clock;
  using std::chrono::milliseconds;
  auto count = [&s](uint64_t ModbusServerStats::*field) {
    std::lock_guard<std::mutex> lock(s.mu);
    ++(s.stats.*field);
  };
  // Answers one complete frame of `c`; false when the connection must close (`dropped`: our
  // decision, not the peer's).
  auto serve = [&s, &count](Impl::Client& c, bool* dropped) {
    uint8_t* req = c.frame.data();
    const int n = c.have;
    modbus_set_socket(s.ctx, c.fd);
    auto send_exception = [&](uint8_t code) {
      const auto adu = ExceptionAdu(req, code);
      if (::send(c.fd, adu.data(), adu.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(adu.size()))
        return true;
      *dropped = errno != ECONNRESET && errno != EPIPE;  // EAGAIN: it does not read its replies
      return false;
    };
    if (!HandledByLibmodbus(req[kMbapSize])) {
      count(&ModbusServerStats::requests);
      return send_exception(MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
    }
    if (!PduLengthOk(req, n)) {
      count(&ModbusServerStats::requests);
      return send_exception(MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
    }
    if (const int exc = BadCountException(req, n)) {
      count(&ModbusServerStats::requests);
      return send_exception(static_cast<uint8_t>(exc));
    }
    const std::optional<WriteRange> write = WriteRangeOf(req, n);
    if (write && write->address + write->count > kPlcBlockStart + kPlcBlockSize) {
      count(&ModbusServerStats::read_only_rejections);
      count(&ModbusServerStats::requests);
      return send_exception(MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);
    }
    {
      // One locked copy: whatever this request reads comes from one handshake state.
      std::lock_guard<std::mutex> lock(s.mu);
      s.handshake.Tick(Clock::now());
      std::copy(s.handshake.vision().begin(), s.handshake.vision().end(),
                s.mapping->tab_registers + kVisionBlockStart);
      ++s.stats.requests;
      if (!write) ++s.block_reads;
    }
    if (!write) s.read_cv.notify_all();
    if (modbus_reply(s.ctx, req, n, s.mapping) < 0) {
      *dropped = errno != ECONNRESET && errno != EPIPE;
      return false;
    }
    if (write) {
      std::lock_guard<std::mutex> lock(s.mu);
      std::optional<Work> work = s.handshake.OnPlcBlock(s.mapping->tab_registers, Clock::now());
      if (work) s.worker->Submit(*work);
    }
    return true;
  };
  // Reads what `c` has sent (never blocking) and answers every frame it completes; false when
  // the connection must close.
  auto receive = [&s, &serve](Impl::Client& c, bool* dropped) {
    for (int frames = 0; frames < 16; ++frames) {  // then the other connections get their turn
      // The MBAP header first, then as many bytes as its length field announces.
      const int need = c.have < kMbapSize ? kMbapSize : 6 + Be16(c.frame.data() + 4);
      const ssize_t got =
          ::recv(c.fd, c.frame.data() + c.have, static_cast<size_t>(need - c.have), MSG_DONTWAIT);
      if (got == 0) return false;  // the peer closed
      if (got < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return true;
        *dropped = errno != ECONNRESET;
        return false;
      }
      const Clock::time_point now = Clock::now();
      if (c.have == 0) c.first_byte = now;
      c.last_byte = now;
      c.have += static_cast<int>(got);
      if (c.have == kMbapSize) {
        // Protocol id 0, and a length that holds unit id + function and fits Modbus TCP: else
        // the frame cannot be delimited and resync is impossible.
        const int length = Be16(c.frame.data() + 4);
        if (Be16(c.frame.data() + 2) != 0 || length < 2 || 6 + length > MODBUS_TCP_MAX_ADU_LENGTH) {
          *dropped = true;
          return false;
        }
      }
      if (c.have < kMbapSize || c.have < 6 + Be16(c.frame.data() + 4)) continue;
      c.last_request = now;
      const bool keep = serve(c, dropped);
      c.have = 0;
      if (!keep) return false;
    }
    return true;
  };
  // The allow-list and the cap for a connection just accepted; false: close it.
  auto admit = [&s](int fd, Clock::time_point now) {
    sockaddr_in peer{};
    socklen_t len = sizeof(peer);
    const bool allowed = s.allowed.empty() ||
                         (::getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &len) == 0 &&
                          std::any_of(s.allowed.begin(), s.allowed.end(), [&](const Network& n) {
                            return n.Contains(ntohl(peer.sin_addr.s_addr));
                          }));
    std::lock_guard<std::mutex> lock(s.mu);
    if (!allowed) return ++s.stats.connections_not_allowed, false;
    // select() cannot watch an fd at or above FD_SETSIZE; in a process with many open files
    // such a connection is refused.
    if (fd >= FD_SETSIZE) return ++s.stats.connections_refused, false;
    if (static_cast<int>(s.clients.size()) >= s.config.max_connections) {
      auto idlest = std::min_element(s.clients.begin(), s.clients.end(),
                                     [](const Impl::Client& a, const Impl::Client& b) {
                                       return a.last_request < b.last_request;
                                     });
      if (idlest == s.clients.end() || idlest->have > 0 ||
          now - idlest->last_request < milliseconds(s.config.evict_idle_ms))
        return ++s.stats.connections_refused, false;
      ::close(idlest->fd);
      s.clients.erase(idlest);
      ++s.stats.connections_evicted;
    }
    return true;
  };

  while (!s.stop_flag) {
    fd_set rd;
    FD_ZERO(&rd);
    FD_SET(s.listen_fd, &rd);
    FD_SET(s.wake_fd, &rd);
    int max_fd = std::max(s.listen_fd, s.wake_fd);
    for (const auto& c : s.clients) {
      FD_SET(c.fd, &rd);
      max_fd = std::max(max_fd, c.fd);
    }
    // Wake at least every 20 ms: heartbeat, watchdog and the frame deadlines advance without
    // any request.
    timeval tv{0, 20000};
    const int ready = ::select(max_fd + 1, &rd, nullptr, nullptr, &tv);
    if (ready < 0 && errno != EINTR) break;
    const Clock::time_point now = Clock::now();
    {
      std::lock_guard<std::mutex> lock(s.mu);
      s.handshake.Tick(now);
    }
    if (ready <= 0) FD_ZERO(&rd);
    if (FD_ISSET(s.wake_fd, &rd)) break;
    for (size_t i = 0; i < s.clients.size();) {
      Impl::Client& c = s.clients[i];
      bool close_it = false;
      bool dropped = false;
      if (FD_ISSET(c.fd, &rd)) close_it = !receive(c, &dropped);
      const Clock::time_point t = Clock::now();
      if (!close_it && c.have > 0 &&
          (t - c.last_byte > milliseconds(s.config.byte_timeout_ms) ||
           t - c.first_byte > milliseconds(s.config.frame_timeout_ms)))
        close_it = dropped = true;  // a frame stalled, or dripped past its deadline
      if (!close_it && c.have == 0 && s.config.idle_timeout_ms > 0 &&
          t - c.last_request > milliseconds(s.config.idle_timeout_ms))
        close_it = dropped = true;
      if (close_it) {
        {
          // Counted before the close, so a peer that sees the close also sees the count.
          std::lock_guard<std::mutex> lock(s.mu);
          ++(dropped ? s.stats.connections_dropped : s.stats.connections_closed);
        }
        ::close(c.fd);
        s.clients.erase(s.clients.begin() + static_cast<long>(i));
      } else {
        ++i;
      }
    }
    // Accept after serving, so a slot freed by a close in this round is free for a newcomer.
    if (FD_ISSET(s.listen_fd, &rd)) {
      const int fd = ::accept4(s.listen_fd, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (fd >= 0) {
        if (!admit(fd, now)) {
          ::close(fd);
        } else {
          const int one = 1;
          ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
          Impl::Client c;
          c.fd = fd;
          c.last_request = now;
          std::lock_guard<std::mutex> lock(s.mu);
          s.clients.push_back(c);
          ++s.stats.connections_accepted;
        }
      }
    }
    std::lock_guard<std::mutex> lock(s.mu);
    s.stats.open_connections = static_cast<int>(s.clients.size());
  }
}

}  // namespace stevedore::plc
