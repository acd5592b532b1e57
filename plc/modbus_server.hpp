#pragma once
// Stevedore as the Modbus TCP server the PLC polls.
//
// Threads: one Modbus thread owns the libmodbus context, the listening socket and every client
// socket (select() over all of them, one request answered at a time); one worker thread runs the
// backend's blocking commands. The Handshake sits under a mutex shared by both and by
// PublishResult. Before each request the Modbus thread copies the vision block out of the
// Handshake in one locked step, so a single read of 100..219 always returns one result's status
// and page, never a mix (the torn-block guarantee).
//
// Requests: FC03 reads anywhere in 0..219 (addresses 32..99 are reserved and read 0); FC06/16/
// 22/23 writes only into 0..31, anything touching 32..219 gets exception 02 (illegal data
// address) and changes nothing. Counts beyond the Modbus limits get exception 03; coils and
// input registers, which the map has none of, exception 02; every other function code
// (including 0x00, 0x07, 0x11 report-server-id and codes >= 0x80) exception 01, answered here
// with function | 0x80, never by libmodbus's own handlers (which close the connection, or tell
// the library version).
//
// Connections: each has its own receive buffer and the Modbus thread never blocks on one of
// them: frames are assembled from whatever bytes arrived (non-blocking reads), so a client
// that drips a frame byte by byte delays nobody. A frame whose MBAP header is inconsistent
// (protocol id != 0, a length that is not Modbus TCP), that stalls longer than byte_timeout_ms
// between bytes, or that is not complete frame_timeout_ms after its first byte closes that
// connection only, as does a peer that does not read its replies. Only addresses in
// allowed_peers may connect (empty: any). At max_connections a newcomer takes the slot of the
// connection idle the longest if that one has been idle evict_idle_ms or more (a PLC that
// polls is never idle that long; a forgotten or hostile connection is), else it is refused.
// select() is what the loop uses, so the server refuses descriptors >= FD_SETSIZE (1024)
// rather than corrupting memory.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "plc/backend.hpp"
#include "plc/handshake.hpp"

namespace stevedore::plc {

struct ModbusServerConfig {
  std::string listen_host = "0.0.0.0";  ///< IPv4 address to bind ("127.0.0.1": loopback only)
  int listen_port = 502;                ///< TCP port, 0..65535; 0 = ephemeral (tests: port())
  int max_connections = 4;    ///< simultaneous PLC connections, 1..64; more are accepted and closed
  int byte_timeout_ms = 100;  ///< longest gap inside one request [ms], 1..10000; then: dropped
  int frame_timeout_ms = 1000;  ///< a request must be complete this long after its first byte
                                ///< [ms], 1..60000; then: dropped (one frame is <= 260 bytes)
  int evict_idle_ms = 2000;     ///< at max_connections, a newcomer replaces the connection idle the
                                ///< longest if it has been idle this long [ms], 0..3600000; a PLC
                                ///< polls every 10-100 ms, so it is never the one evicted
  /// IPv4 addresses or networks ("192.168.0.10", "10.0.0.0/24") allowed to connect; empty =
  /// any. Others are accepted and closed at once.
  std::vector<std::string> allowed_peers;
  int idle_timeout_ms = 60000;  ///< close a connection silent this long [ms] (a PLC that lost
                                ///< power leaves a half-open socket); 0 = never, else >= 100
  int sensor_poll_ms = 500;     ///< how often the idle worker asks the backend SensorOk() [ms],
                                ///< 10..60000
  HandshakeConfig handshake;    ///< word order, orientation, frame, page size, watchdog
  /// "modbus.listen_port = 70000, must be in 0..65535" for the first bad field.
  Status Validate() const;
};

/// Sets listen_host and listen_port from "HOST:PORT" (the service's --modbus-listen), e.g.
/// "0.0.0.0:502", "127.0.0.1:0"; INVALID_ARGUMENT naming the text otherwise. Validate() checks
/// the values.
Status SetListenAddress(std::string_view host_port, ModbusServerConfig* config);

struct ModbusServerStats {
  uint64_t connections_accepted = 0;
  uint64_t connections_refused = 0;      ///< over max_connections, nobody idle enough to evict
  uint64_t connections_not_allowed = 0;  ///< peer address not in allowed_peers
  uint64_t connections_evicted = 0;      ///< idle connections closed for a newcomer at the cap
  uint64_t connections_dropped = 0;      ///< malformed frame, timeout mid-frame, idle timeout or a
                                         ///< peer that does not read its replies
  uint64_t connections_closed = 0;       ///< closed by the peer
  uint64_t requests = 0;                 ///< well-formed requests answered
  uint64_t read_only_rejections = 0;     ///< writes into the read-only block (exception 02)
  uint64_t commands_run = 0;             ///< backend commands finished by the worker
  int open_connections = 0;
};

class ModbusServer {
 public:
  /// Validates `config`, binds and starts both threads; `backend` must outlive the server.
  /// UNAVAILABLE when the address cannot be bound.
  static Expected<std::unique_ptr<ModbusServer>> Start(const ModbusServerConfig& config,
                                                       PlcBackend* backend);
  ~ModbusServer();
  ModbusServer(const ModbusServer&) = delete;
  ModbusServer& operator=(const ModbusServer&) = delete;

  /// The bound port (the ephemeral one when listen_port was 0).
  uint16_t port() const { return port_; }
  /// Shows `result` to the PLC as a new result (see Handshake::Publish). Thread-safe.
  void PublishResult(PlcResult result);
  ModbusServerStats stats() const;
  /// A copy of the vision block as the next read would see it. Thread-safe.
  Handshake::VisionBlock VisionBlock() const;
  /// The robot pose the PLC latched with the last capture command, if it sent one.
  std::optional<PoseSlots> LatchedRobotPose() const;
  /// Refuses new backend commands (NACK shutting_down), finishes the accepted one while the
  /// Modbus side keeps answering, lets a connected PLC read the final block (up to 1 s), then
  /// stops both threads and closes every socket. Idempotent.
  void Stop();

 private:
  struct Impl;
  explicit ModbusServer(std::unique_ptr<Impl> impl);
  void ModbusLoop();

  std::unique_ptr<Impl> impl_;
  uint16_t port_ = 0;
  std::thread modbus_thread_;
};

}  // namespace stevedore::plc
