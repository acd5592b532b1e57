#pragma once
// A software LMS4000 on a loopback TCP port, for tests and bench work without the device.
//
// It answers the CoLa-B start-up sequence the way the device does (SICK LMS4000 operating
// instructions 8023198, telegram listing; reply forms as read in SICKAG/sick_scan_xd
// sick_scan_common.cpp) and, once "sEN LMDscandata 1" arrived, streams one "sSN LMDscandata"
// telegram per row of an organised Scan (a simulator sweep), looping over the rows:
//   DIST1: raw = round(|p - origin| / 0.1 mm), scale 0.1 (mm), 0 for invalid cells; origin is
//          (0, 0, 0) for tilt sweeps and (0, 0, sweep_position_m) for linear sweeps;
//   RSSI1: the cell's intensity (0 for invalid cells), clamped to 0..65535;
//   841 points (the scan's column count), start angle 550000, step 833 [1/10000 deg] (device
//   convention: sensor-frame theta = device angle - 90 deg);
//   one encoder, position = ProfileInfo::encoder_ticks (two's complement in the u32 field);
//   telegram and scan counters (u16, wrapping); time since start-up and time of transmission =
//   ProfileInfo::device_time_us + sweep_index * sweep duration (u32, wrapping).
// Faults are injected on request (see Lms4000EmulatorParams): closed connections, stalls,
// split and merged writes, dropped telegrams and bad checksums. One client at a time; a new
// connection starts in the "not logged in, not streaming" state but keeps the row cursor (the
// tilt axis of a real cell keeps moving while the host reconnects).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>

#include "core/status.hpp"
#include "vision/scan.hpp"

namespace stevedore::sensors::lms4000 {

struct Lms4000EmulatorParams {
  uint16_t port = 0;       ///< TCP port on 127.0.0.1; 0 = a free port chosen by the kernel
  double rate_hz = 600.0;  ///< telegrams per second (LMS4000: 600); 0 = as fast as the socket
                           ///< takes. Valid: >= 0
  /// Close the connection after this many telegrams on it; 0 = never. Applied to the first
  /// `drop_connections` connections that stream, so a test can check the recovery.
  int drop_after_telegrams = 0;
  int drop_connections = 1;  ///< how many connections the drop applies to; >= 0
  int corrupt_every = 0;     ///< flip the checksum of every Nth telegram sent; 0 = never; >= 0
  int split_bytes = 0;       ///< write each buffer in send() calls of this many bytes (TCP_NODELAY
                             ///< set); 0 = one call per buffer; >= 0
  int merge_frames = 1;      ///< telegrams concatenated into one write; >= 1
  /// After this many telegrams on a connection, send nothing for `stall_ms` (once per
  /// connection that streams, for the first `stall_connections`); 0 = never.
  int stall_after_telegrams = 0;
  int stall_ms = 0;           ///< stall duration [ms]; >= 0
  int stall_connections = 1;  ///< connections the stall applies to; >= 0
  /// Telegram loss, as a lossy link or a device that skips scans would cause: a dropped
  /// telegram is never sent, but its counter and time pass, as on the device. Each pass over
  /// the scan drops rows [drop_burst_row, drop_burst_row + drop_burst) (once per sweep).
  int drop_burst = 0;           ///< consecutive telegrams dropped per sweep; 0 = none; >= 0
  int drop_burst_row = -1;      ///< first row of the burst; -1 = centred in the sweep; >= -1
  double drop_fraction = 0;     ///< each other telegram is dropped with this chance; [0, 1]
  double corrupt_fraction = 0;  ///< each sent telegram's checksum is flipped with this
                                ///< chance (the client skips it); [0, 1]
  uint64_t fault_seed = 1;      ///< seed of drop_fraction and corrupt_fraction (std::mt19937_64)
  uint32_t serial_number = 21280001;  ///< reported in every telegram (made up)

  Status Validate() const;
};

/// Counters, readable at any time.
struct Lms4000EmulatorStats {
  uint64_t connections = 0;       ///< accepted connections
  uint64_t commands = 0;          ///< CoLa-B requests answered (including sFA answers)
  uint64_t unknown_commands = 0;  ///< requests answered with sFA
  uint64_t telegrams = 0;         ///< LMDscandata telegrams sent
  uint64_t corrupted = 0;         ///< telegrams sent with a wrong checksum
  uint64_t drops = 0;             ///< connections closed by fault injection
  uint64_t stalls = 0;            ///< stalls performed
  uint64_t dropped = 0;           ///< telegrams dropped by drop_burst or drop_fraction
};

/// The emulated device: a listening socket and one thread (state lives across calls).
class Lms4000Emulator {
 public:
  /// `scan` must be organised with profiles (one ProfileInfo per row); Start() checks it.
  Lms4000Emulator(Scan scan, const Lms4000EmulatorParams& params = {});
  ~Lms4000Emulator();  ///< Stop()s
  Lms4000Emulator(const Lms4000Emulator&) = delete;
  Lms4000Emulator& operator=(const Lms4000Emulator&) = delete;

  /// Validates, binds 127.0.0.1:port, listens and starts the thread. Errors: bad params or
  /// scan (kInvalidArgument), bind/listen failure (kUnavailable), already started.
  Status Start();
  /// Closes the sockets and joins the thread. Idempotent.
  void Stop();

  uint16_t port() const { return port_; }  ///< bound port; valid after a successful Start()
  Lms4000EmulatorStats stats() const;
  /// Blocks until `telegrams` telegrams have been sent in total or `timeout_ms` passed; returns
  /// whether the count was reached (for tests that must not sleep).
  bool WaitForTelegrams(uint64_t telegrams, int timeout_ms) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  uint16_t port_ = 0;
};

}  // namespace stevedore::sensors::lms4000
