#pragma once
// Sweep assembly: LMS4000 profiles (LMDscandata telegrams) -> one organised Scan in the sensor
// frame of docs/frames.md.
//
// Per profile k and beam c (docs/frames.md, "Sensor frame" and "Sweeps"):
//   theta_c = (start_angle + c * angular_step) / 10000 deg - 90 deg   (device is 90 deg ahead)
//   r       = DIST raw * scale [mm] / 1000 + offset [m]
//   tilt:   phi_k = encoder ticks / ticks_per_unit [deg];  p = R_y(phi_k) r (cos t, sin t, 0)
//   linear: s_k   = encoder ticks / ticks_per_unit [m];    p = (r cos t, r sin t, s_k)
// Row = the profile's place along the sweep, column = beam. Invalid cells (x = y = z = NaN,
// intensity 0): raw 0 -> kNoEcho; raw 1 with RSSI 0xFFFF -> kDazzled; raw 1..15 otherwise
// (reserved) -> kInvalid; a range outside [min_range_m, max_range_m] -> kOutOfRange.
//
// Rows are placed by the measured axis position (the encoder, or the device clock with a
// constant speed), not by arrival: the axis step between profiles is measured (the median over
// neighbouring profiles of the axis change per telegram-counter step), and where two received
// profiles lie n steps apart (rounded) the n - 1 profiles between them were lost (dropped
// telegrams, bad checksums): their rows are inserted empty, so the rest of the sweep keeps its
// place. A first profile a step or more past `start` gets the missing rows before it. An empty
// row has every cell kInvalid (NaN, intensity 0) and a ProfileInfo with host and device time
// 0, encoder 0 and the interpolated sweep angle or position; last_completeness() counts them.
// A received profile never shares a row: a step rounding to 0 counts as 1 (an axis that slows
// down), one rounding to 2 or more inserts rows (an axis that speeds up by half a step or more
// does so too; real tilt units keep the speed constant inside the sweep range).
//
// A sweep starts at the first profile whose axis position is within `tolerance` of `start`,
// runs while the position moves towards `end` (never back by more than `tolerance`) and is
// complete at the first profile within `tolerance` of `end` (or past it). Then, and only then, a
// Scan is published. A sweep that reverses early, exceeds max_profiles (received or in the
// grid), changes its beam count, whose grid rows miss `expected_profiles`, or is interrupted
// (Interrupt(), e.g. a disconnect) is reported as a failed Status and its profiles are discarded.

#include <cstdint>
#include <optional>
#include <vector>

#include "core/status.hpp"
#include "sensors/lms4000/lmd_scandata.hpp"
#include "vision/scan.hpp"

namespace stevedore::sensors::lms4000 {

struct SweepParams {
  enum class Axis { kTilt, kLinear };
  Axis axis = Axis::kTilt;  ///< tilt about the sensor y axis, or travel along the sensor z axis
  /// Encoder ticks per degree (tilt) or per metre (linear); != 0. The simulator uses 10000
  /// (encoder_ticks = round(angle_deg * 10000)); a negative value flips the encoder direction.
  double ticks_per_unit = 10000.0;
  double start = -24.0;  ///< first axis position [deg or m] (simulator presets: -24 deg)
  double end = 38.0;     ///< last axis position [deg or m], != start (simulator presets: 38 deg)
  /// How far from start / end a profile may be and still open / close the sweep, and how far the
  /// axis may move backwards inside a sweep [deg or m]; > 0 and < |end - start| / 2. Must exceed
  /// half the axis step between profiles (62 deg / 1200 profiles = 0.05 deg).
  double tolerance = 0.5;
  /// 0: the axis position comes from the encoder in each telegram. Otherwise the axis moves at
  /// this constant speed [deg/s or m/s], its sign pointing from start to end, and no encoder is
  /// needed: a sweep starts at `start` with the first profile after the previous sweep ended
  /// (sweeps back to back) and the position is start + speed x (device time since then).
  double speed = 0;
  int expected_profiles = 0;  ///< grid rows (received + missing) a sweep must have; 0 = any; >= 0
  int max_profiles = 20000;   ///< a longer sweep fails (bounds memory: 20000 x 841 cells); >= 1
  double min_range_m = 0.0;   ///< shorter ranges -> kOutOfRange [m]; >= 0
  double max_range_m = 1e9;   ///< longer ranges -> kOutOfRange [m]; > min_range_m

  Status Validate() const;
};

/// The cells of one profile, converted (no sweep logic); used by SweepAssembler and by tests.
/// Errors: no DIST channel, an RSSI channel of a different length, no encoder.
struct ProfileRow {
  double axis = 0;                    ///< axis position [deg or m]
  std::vector<pcl::PointXYZ> points;  ///< NaN for invalid cells
  std::vector<float> intensity;       ///< RSSI, 0 for invalid cells (0 everywhere without RSSI)
  std::vector<ReturnStatus> status;
  ProfileInfo info;
};
/// With params.speed != 0 the caller gives the axis position (`axis`, deg or m); otherwise
/// it is read from the telegram's first encoder (an error without one).
Expected<ProfileRow> ConvertProfile(const LmdScanData& telegram,
                                    int64_t host_time_us,
                                    const SweepParams& params,
                                    double axis = 0);

/// How complete the last published sweep was (SweepAssembler::last_completeness()).
struct SweepCompleteness {
  int rows = 0;                  ///< grid rows: received + missing
  int received = 0;              ///< profiles that arrived
  int missing = 0;               ///< empty rows inserted for lost profiles
  int longest_gap_profiles = 0;  ///< missing profiles in the longest run of them; 0 = none
  double longest_gap = 0;        ///< axis span of that run (its neighbours' distance minus one
                                 ///< step) [deg or m]; 0 = none
  double step = 0;               ///< measured axis step between profiles [deg or m]; 0 = unknown
  uint64_t lost_telegrams = 0;   ///< gaps of the telegram counter inside the sweep (dropped or
                                 ///< skipped for a bad checksum)
  double missing_fraction() const { return rows > 0 ? double(missing) / rows : 0.0; }
};

/// Collects profiles into sweeps (state lives across calls, hence a class).
class SweepAssembler {
 public:
  explicit SweepAssembler(const SweepParams& params = {});  ///< params must validate (asserted)

  /// Adds one profile. Returns nullopt while no sweep finished, a Scan when this profile
  /// completed one, or a Status when a sweep in progress failed (the profile may then have opened
  /// the next sweep).
  std::optional<Expected<Scan>> Add(const LmdScanData& telegram, int64_t host_time_us);

  /// The stream was interrupted (disconnect, timeout): the sweep in progress, if any, fails with
  /// a Status carrying `why`. nullopt when no sweep was in progress.
  std::optional<Status> Interrupt(const Status& why);

  bool in_sweep() const { return in_sweep_; }
  int profiles_in_sweep() const { return static_cast<int>(rows_.size()); }
  uint64_t completed() const { return completed_; }
  /// The completeness of the last sweep Add() returned as a Scan (all 0 before the first).
  /// profiles_in_sweep() == 1 right after Add(): that profile opened a sweep.
  const SweepCompleteness& last_completeness() const { return last_completeness_; }
  uint64_t failed() const { return failed_; }

 private:
  /// Position along the sweep, 0 at start, |end - start| at end.
  double Progress(const ProfileRow& row) const;
  Status Fail(std::string message);
  /// The grid of the sweep in rows_ (empty rows where profiles are missing), or a failure when
  /// the grid would exceed max_profiles or miss expected_profiles.
  Expected<Scan> Publish();

  /// The device clock (time_since_startup_us) is 32-bit and wraps every 2^32 us (71.6 min):
  /// the assembler unwraps it into ProfileInfo::device_time_us, so device times increase
  /// across a wrap, also inside one sweep. A step back by more than half the range counts as a
  /// wrap; Interrupt() (a lost connection, possibly a device restart) resets the unwrapping.
  int64_t UnwrapDeviceTime(uint32_t raw);

  SweepParams params_;
  int64_t sweep_start_device_us_ = 0;  ///< constant speed: device time of the sweep's start
  bool have_device_time_ = false;
  uint32_t last_device_time_ = 0;
  int64_t device_time_wraps_ = 0;
  bool in_sweep_ = false;
  double last_progress_ = 0;
  std::vector<ProfileRow> rows_;
  std::vector<uint16_t> counters_;  ///< telegram counter of each row in rows_
  SweepCompleteness last_completeness_;
  uint64_t completed_ = 0;
  uint64_t failed_ = 0;
};

}  // namespace stevedore::sensors::lms4000
