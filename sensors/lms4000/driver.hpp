#pragma once
// Live acquisition from a SICK LMS4000 over CoLa-B / TCP (port 2112).
//
// The driver owns one thread that connects (POSIX sockets, connect and reply timeouts), runs the
// start-up sequence, subscribes to the LMDscandata event and hands every parsed telegram to the
// caller's callback. On any failure (refused connection, closed socket, a receive timeout, a
// refused command) it reports the Status through `on_interrupted`, closes the socket and
// reconnects with exponential back-off. Nothing throws out of the thread: callbacks that throw
// are caught and counted as an error.
//
// Start-up sequence (SICK LMS4000 operating instructions 8023198; order and reply forms as in
// SICKAG/sick_scan_xd sick_scan_common.cpp, which for LMS4xxx also writes sWN LMPoutputRange and
// skips FREchoFilter, not available on the LMS4000):
//   sMN SetAccessMode 03 F4724744  -> sAN SetAccessMode 01
//   sRN LMPoutputRange            -> sRA LMPoutputRange (read, not checked; the range is not
//                                    written: the device's configured output range is used)
//   sWN LMDscandatacfg ...        -> sWA LMDscandatacfg
//   sMN LMCstartmeas              -> sAN LMCstartmeas 00
//   sMN Run                       -> sAN Run 01
//   sEN LMDscandata 01            -> sEA LMDscandata 01, then sSN LMDscandata telegrams.
// An sFA answer to any of them fails the connection attempt with its SOPAS error name.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "core/status.hpp"
#include "sensors/lms4000/lmd_scandata.hpp"

namespace stevedore::sensors::lms4000 {

struct Lms4000DriverParams {
  std::string host = "192.168.0.1";  ///< device IPv4 address (LMS4000 factory default)
  uint16_t port = 2112;              ///< CoLa-B port (SICK default 2112); >= 1
  int connect_timeout_ms = 2000;     ///< TCP connect timeout [ms]; >= 1
  int reply_timeout_ms = 2000;       ///< wait for the answer of one command [ms]; >= 1
  /// No telegram for this long while streaming = the device stalled [ms]; >= 1. The LMS4000
  /// sends at 600 Hz, so 500 ms is 300 missed telegrams.
  int receive_timeout_ms = 500;
  int reconnect_min_ms = 100;   ///< first back-off after a failure [ms]; >= 0
  int reconnect_max_ms = 5000;  ///< back-off doubles up to this [ms]; >= reconnect_min_ms
  bool login = true;            ///< send SetAccessMode (level 3, authorized client)
  /// sWN LMDscandatacfg argument bytes (sick_scan_xd: channel bitmask, remission, resolution,
  /// unit, encoder, position, name, comment, time, output rate). Default: DIST1 + RSSI1 (16 bit),
  /// encoder on, no position/name/comment/time, every scan.
  std::vector<uint8_t> scandatacfg = {0x01, 0x00, 0x01, 0x01, 0x00, 0x01, 0x00,
                                      0x00, 0x00, 0x00, 0x00, 0x00, 0x01};

  Status Validate() const;
};

/// Health of the connection. Counters only grow; `last_error` is the most recent failure.
struct Lms4000DriverHealth {
  uint64_t connects = 0;           ///< successful start-up sequences
  uint64_t connect_failures = 0;   ///< connection or start-up attempts that failed
  uint64_t disconnects = 0;        ///< streaming connections lost (closed, timeout, error)
  uint64_t timeouts = 0;           ///< receive timeouts while streaming
  uint64_t profiles = 0;           ///< telegrams delivered to on_profile
  uint64_t dropped_telegrams = 0;  ///< gaps in the telegram counter (within one connection)
  uint64_t checksum_errors = 0;    ///< CoLa-B frames with a bad XOR (skipped), counted in
                                   ///< stream order: on_profile sees those before its telegram
  uint64_t parse_errors = 0;       ///< well-framed payloads that did not parse (skipped)
  uint64_t callback_errors = 0;    ///< exceptions caught from the callbacks
  bool streaming = false;          ///< currently connected and subscribed
  Status last_error;               ///< OK until the first failure
};

/// The live driver (connection state and a thread live across calls, hence a class).
class Lms4000Driver {
 public:
  /// One telegram, with the host clock when its last byte arrived [us since the epoch of
  /// std::chrono::system_clock].
  using ProfileCallback = std::function<void(const LmdScanData& telegram, int64_t host_time_us)>;
  /// The stream stopped (disconnect, timeout, a stall): the sweep in progress is incomplete.
  using InterruptCallback = std::function<void(const Status& why)>;

  Lms4000Driver(const Lms4000DriverParams& params,
                ProfileCallback on_profile,
                InterruptCallback on_interrupted = {});
  ~Lms4000Driver();  ///< Stop()s
  Lms4000Driver(const Lms4000Driver&) = delete;
  Lms4000Driver& operator=(const Lms4000Driver&) = delete;

  /// Validates the params and starts the thread (which connects and keeps reconnecting).
  Status Start();
  /// Unsubscribes (best effort), closes the socket and joins the thread. Idempotent. Callbacks
  /// are not called after Stop() returns.
  void Stop();

  Lms4000DriverHealth health() const;
  /// Blocks until `profiles` profiles were delivered in total, or the timeout; for tests.
  bool WaitForProfiles(uint64_t profiles, int timeout_ms) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stevedore::sensors::lms4000
