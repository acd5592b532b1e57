#include "sensors/lms4000/sweep.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>

namespace stevedore::sensors::lms4000 {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

Status SweepParams::Validate() const {
  if (!std::isfinite(ticks_per_unit) || ticks_per_unit == 0)
    return InvalidArgument("sweep.ticks_per_unit = " + Num(ticks_per_unit) + ", must be != 0");
  if (!std::isfinite(start) || !std::isfinite(end) || start == end)
    return InvalidArgument("sweep.start = " + Num(start) + ", sweep.end = " + Num(end) +
                           ", must be finite and differ");
  const double half_span = std::abs(end - start) / 2;
  if (!(tolerance > 0) || !(tolerance < half_span))
    return InvalidArgument("sweep.tolerance = " + Num(tolerance) + ", must be in (0, " +
                           Num(half_span) + ")");
  if (!std::isfinite(speed) || (speed != 0 && (speed > 0) != (end > start)))
    return InvalidArgument("sweep.speed = " + Num(speed) +
                           ", must be 0 (encoder) or point from sweep.start to sweep.end");
  if (expected_profiles < 0)
    return InvalidArgument("sweep.expected_profiles = " + std::to_string(expected_profiles) +
                           ", must be >= 0");
  if (max_profiles < 1)
    return InvalidArgument("sweep.max_profiles = " + std::to_string(max_profiles) +
                           ", must be >= 1");
  if (expected_profiles > max_profiles)
    return InvalidArgument("sweep.expected_profiles = " + std::to_string(expected_profiles) +
                           ", must be <= sweep.max_profiles (" + std::to_string(max_profiles) +
                           ")");
  if (!(min_range_m >= 0) || !(max_range_m > min_range_m))
    return InvalidArgument("sweep.min_range_m = " + Num(min_range_m) + ", sweep.max_range_m = " +
                           Num(max_range_m) + ", must satisfy 0 <= min < max");
  return Status::Ok();
}

Expected<ProfileRow> ConvertProfile(const LmdScanData& telegram,
                                    int64_t host_time_us,
                                    const SweepParams& params,
                                    double axis_given) {
  const LmdChannel16* dist = telegram.FindChannel16("DIST");
  if (!dist)
    return DataLoss("LMDscandata telegram " + std::to_string(telegram.telegram_counter) +
                    " has no 16-bit DIST channel");
  const LmdChannel16* rssi16 = telegram.FindChannel16("RSSI");
  const LmdChannel8* rssi8 = rssi16 ? nullptr : telegram.FindChannel8("RSSI");
  const size_t n = dist->data.size();
  if ((rssi16 && rssi16->data.size() != n) || (rssi8 && rssi8->data.size() != n))
    return DataLoss("LMDscandata telegram " + std::to_string(telegram.telegram_counter) + ": " +
                    std::to_string(n) + " distances but a different number of RSSI values");
  const bool from_encoder = params.speed == 0;
  if (from_encoder && telegram.encoders.empty())
    return DataLoss("LMDscandata telegram " + std::to_string(telegram.telegram_counter) +
                    " carries no encoder; a sweep needs the axis position (or sweep.speed)");

  ProfileRow row;
  // The encoder field is u32 on the wire; the axis counts through 0, so read it as signed.
  const int32_t ticks =
      telegram.encoders.empty() ? 0 : static_cast<int32_t>(telegram.encoders[0].position_ticks);
  row.info.encoder_ticks = ticks;
  row.info.device_time_us = telegram.time_since_startup_us;
  row.info.host_time_us = host_time_us;
  const double axis = from_encoder ? ticks / params.ticks_per_unit : axis_given;
  row.axis = axis;
  const bool tilt = params.axis == SweepParams::Axis::kTilt;
  if (tilt)
    row.info.sweep_angle_rad = axis * kDeg;
  else
    row.info.sweep_position_m = axis;
  const double cphi = tilt ? std::cos(axis * kDeg) : 1.0;
  const double sphi = tilt ? std::sin(axis * kDeg) : 0.0;
  const double z0 = tilt ? 0.0 : axis;

  row.points.assign(n, pcl::PointXYZ(kNaN, kNaN, kNaN));
  row.intensity.assign(n, 0.0F);
  row.status.assign(n, ReturnStatus::kNoEcho);
  for (size_t c = 0; c < n; ++c) {
    const uint16_t raw = dist->data[c];
    const unsigned rssi = rssi16 ? rssi16->data[c] : rssi8 ? rssi8->data[c] : 0U;
    if (raw == 0) continue;  // kNoEcho
    if (raw < 16) {
      row.status[c] = raw == 1 && rssi == 0xFFFF ? ReturnStatus::kDazzled : ReturnStatus::kInvalid;
      continue;
    }
    const double r = raw * double{dist->scale} / 1000.0 + dist->offset;
    if (r < params.min_range_m || r > params.max_range_m) {
      row.status[c] = ReturnStatus::kOutOfRange;
      continue;
    }
    const double theta =
        ((dist->start_angle + static_cast<double>(c) * dist->angular_step) / 1e4 - 90.0) * kDeg;
    const double x = r * std::cos(theta);
    const double y = r * std::sin(theta);
    // R_y(phi) (x, y, 0) = (x cos phi, y, -x sin phi): positive phi tilts the fan down.
    row.points[c] = pcl::PointXYZ(static_cast<float>(x * cphi), static_cast<float>(y),
                                  static_cast<float>(-x * sphi + z0));
    row.intensity[c] = static_cast<float>(rssi);
    row.status[c] = ReturnStatus::kValid;
  }
  return row;
}

SweepAssembler::SweepAssembler(const SweepParams& params) : params_(params) {
  assert(params_.Validate().ok());
}

double SweepAssembler::Progress(const ProfileRow& row) const {
  return params_.end > params_.start ? row.axis - params_.start : params_.start - row.axis;
}

Status SweepAssembler::Fail(std::string message) {
  const int n = static_cast<int>(rows_.size());
  rows_.clear();
  counters_.clear();
  in_sweep_ = false;
  ++failed_;
  return {StatusCode::kDataLoss,
          "sweep failed after " + std::to_string(n) + " profiles: " + std::move(message)};
}

namespace {

/// Telegrams between two received ones by their 16-bit counter, 1 when the counter says
/// nothing (it did not advance, or jumped further than a sweep: another stream).
int CounterStep(uint16_t from, uint16_t to, int max_profiles) {
  const int d = static_cast<uint16_t>(to - from);
  return d >= 1 && d <= max_profiles ? d : 1;
}

}  // namespace

Expected<Scan> SweepAssembler::Publish() {
  const size_t received = rows_.size();
  const int cols = static_cast<int>(rows_.front().points.size());
  const bool tilt = params_.axis == SweepParams::Axis::kTilt;
  SweepCompleteness done;
  done.received = static_cast<int>(received);

  // The axis step: the median change per telegram between neighbours (robust to the gaps
  // themselves as long as fewer than half of the neighbour pairs straddle one; the counter
  // makes even those count right).
  std::vector<double> steps;
  for (size_t k = 1; k < received; ++k) {
    const double d = Progress(rows_[k]) - Progress(rows_[k - 1]);
    if (d > 0)
      steps.push_back(d / CounterStep(counters_[k - 1], counters_[k], params_.max_profiles));
  }
  if (!steps.empty()) {
    std::nth_element(steps.begin(), steps.begin() + static_cast<long>(steps.size() / 2),
                     steps.end());
    done.step = steps[steps.size() / 2];
  }
  // Rows each received profile goes to, and the empty rows before it.
  std::vector<int> row_of(received, 0);
  auto missing_between = [&](double distance) {
    if (!(done.step > 0)) return 0;
    const double n = std::round(distance / done.step);
    return n > 1 ? static_cast<int>(std::min(n - 1, double(params_.max_profiles))) : 0;
  };
  auto note_gap = [&](int missing, double distance) {
    done.missing += missing;
    if (missing > done.longest_gap_profiles) {
      done.longest_gap_profiles = missing;
      done.longest_gap = distance - done.step;
    }
  };
  const int leading = missing_between(Progress(rows_.front()) + done.step);
  note_gap(leading, Progress(rows_.front()) + done.step);
  row_of[0] = leading;
  for (size_t k = 1; k < received; ++k) {
    const double d = Progress(rows_[k]) - Progress(rows_[k - 1]);
    const int missing = missing_between(d);
    note_gap(missing, d);
    row_of[k] = row_of[k - 1] + 1 + missing;
    const int lost = static_cast<uint16_t>(counters_[k] - counters_[k - 1] - 1);
    if (CounterStep(counters_[k - 1], counters_[k], params_.max_profiles) == lost + 1)
      done.lost_telegrams += static_cast<uint64_t>(lost);
    if (row_of[k] >= params_.max_profiles)
      return Fail("more than sweep.max_profiles = " + std::to_string(params_.max_profiles) +
                  " rows with the " + std::to_string(row_of[k] + 1 - static_cast<int>(k + 1)) +
                  " missing profiles");
  }
  const int rows = row_of.back() + 1;
  done.rows = rows;
  if (params_.expected_profiles > 0 && rows != params_.expected_profiles)
    return Fail(std::to_string(received) + " profiles and " + std::to_string(done.missing) +
                " missing, sweep.expected_profiles = " + std::to_string(params_.expected_profiles));

  Scan scan = Scan::Organised(rows, cols);
  scan.intensity.assign(scan.size(), 0.0F);
  std::fill(scan.status.begin(), scan.status.end(), ReturnStatus::kInvalid);
  scan.profiles.resize(static_cast<size_t>(rows));
  // Empty rows: the axis interpolated between the received neighbours (leading ones: a step
  // apart before the first), no times, no encoder.
  const double dir = params_.end > params_.start ? 1.0 : -1.0;
  auto set_axis = [&](ProfileInfo& info, double axis) {
    if (tilt)
      info.sweep_angle_rad = axis * kDeg;
    else
      info.sweep_position_m = axis;
  };
  for (int r = 0; r < leading; ++r)
    set_axis(scan.profiles[static_cast<size_t>(r)],
             rows_.front().axis - dir * done.step * (leading - r));
  for (size_t k = 0; k < received; ++k) {
    ProfileRow& row = rows_[k];
    const int r = row_of[k];
    if (k + 1 < received) {
      const int next = row_of[k + 1];
      for (int g = r + 1; g < next; ++g)
        set_axis(scan.profiles[static_cast<size_t>(g)],
                 row.axis + (rows_[k + 1].axis - row.axis) * (g - r) / (next - r));
    }
    const size_t base = static_cast<size_t>(r) * static_cast<size_t>(cols);
    for (int c = 0; c < cols; ++c) {
      const size_t i = base + static_cast<size_t>(c);
      (*scan.points)[i] = row.points[static_cast<size_t>(c)];
      scan.intensity[i] = row.intensity[static_cast<size_t>(c)];
      scan.status[i] = row.status[static_cast<size_t>(c)];
    }
    scan.profiles[static_cast<size_t>(r)] = row.info;
  }
  rows_.clear();
  counters_.clear();
  in_sweep_ = false;
  ++completed_;
  last_completeness_ = done;
  return scan;
}

std::optional<Expected<Scan>> SweepAssembler::Add(const LmdScanData& telegram,
                                                  int64_t host_time_us) {
  const int64_t device_us = UnwrapDeviceTime(telegram.time_since_startup_us);
  double axis = 0;
  if (params_.speed != 0) {
    // Constant speed: a profile outside a sweep opens the next one at `start`.
    if (!in_sweep_) sweep_start_device_us_ = device_us;
    axis = params_.start +
           params_.speed * static_cast<double>(device_us - sweep_start_device_us_) / 1e6;
  }
  auto row = ConvertProfile(telegram, host_time_us, params_, axis);
  if (row.ok()) row->info.device_time_us = device_us;
  if (!row.ok()) {
    if (in_sweep_) return Expected<Scan>(Fail(row.status().message()));
    return std::nullopt;  // outside a sweep a bad telegram costs nothing
  }
  const double span = std::abs(params_.end - params_.start);
  const double progress = Progress(*row);
  std::optional<Expected<Scan>> outcome;

  if (in_sweep_) {
    if (progress < last_progress_ - params_.tolerance) {
      outcome = Expected<Scan>(Fail("the axis turned back (progress " + Num(progress) + " of " +
                                    Num(span) + ") before reaching sweep.end"));
    } else if (row->points.size() != rows_.front().points.size()) {
      return Expected<Scan>(Fail("beam count changed from " +
                                 std::to_string(rows_.front().points.size()) + " to " +
                                 std::to_string(row->points.size())));
    } else if (static_cast<int>(rows_.size()) >= params_.max_profiles) {
      return Expected<Scan>(
          Fail("more than sweep.max_profiles = " + std::to_string(params_.max_profiles)));
    }
  }
  if (!in_sweep_) {
    if (std::abs(progress) > params_.tolerance) return outcome;  // wait for the axis at start
    in_sweep_ = true;
  }
  last_progress_ = std::max(last_progress_, progress);
  if (rows_.empty()) last_progress_ = progress;
  rows_.push_back(std::move(*row));
  counters_.push_back(telegram.telegram_counter);

  if (progress >= span - params_.tolerance) return Publish();
  return outcome;
}

int64_t SweepAssembler::UnwrapDeviceTime(uint32_t raw) {
  constexpr uint32_t kHalf = 1u << 31;
  if (have_device_time_ && raw < last_device_time_ && last_device_time_ - raw > kHalf) {
    ++device_time_wraps_;
  }
  have_device_time_ = true;
  last_device_time_ = raw;
  return device_time_wraps_ * (int64_t{1} << 32) + raw;
}

std::optional<Status> SweepAssembler::Interrupt(const Status& why) {
  have_device_time_ = false;
  device_time_wraps_ = 0;
  if (!in_sweep_) return std::nullopt;
  Status s = Fail("interrupted: " + why.ToString());
  return Status(why.code() == StatusCode::kOk ? StatusCode::kDataLoss : why.code(), s.message());
}

}  // namespace stevedore::sensors::lms4000
