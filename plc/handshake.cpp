#include "plc/handshake.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace stevedore::plc {

Status HandshakeConfig::Validate() const {
  if (objects_per_page < 1 || objects_per_page > kObjectSlots)
    return OutOfRange("handshake.objects_per_page = " + std::to_string(objects_per_page) +
                      ", must be in 1.." + std::to_string(kObjectSlots));
  if (watchdog_ms != 0 && (watchdog_ms < 100 || watchdog_ms > 600000))
    return OutOfRange("handshake.watchdog_ms = " + std::to_string(watchdog_ms) +
                      ", must be 0 (off) or in 100..600000");
  if (heartbeat_period_ms < 10 || heartbeat_period_ms > 1000)
    return OutOfRange("handshake.heartbeat_period_ms = " + std::to_string(heartbeat_period_ms) +
                      ", must be in 10..1000 (the heartbeat must tick at >= 1 Hz)");
  return Status::Ok();
}

Handshake::Handshake(const HandshakeConfig& config, Clock::time_point now)
    : config_(config), heartbeat_changed_(now), result_time_(now), heartbeat_time_(now), now_(now) {
  WriteHeader();
  WritePage();
}

void Handshake::AdoptPlcBlock(const uint16_t* plc) {
  last_command_seq_ = plc[reg::kCommandSeq];
  last_result_ack_ = plc[reg::kResultAckSeq];
  last_heartbeat_ = plc[reg::kPlcHeartbeat];
}

std::optional<Work> Handshake::OnPlcBlock(const uint16_t* plc, Clock::time_point now) {
  if (plc[reg::kPlcHeartbeat] != last_heartbeat_) {
    last_heartbeat_ = plc[reg::kPlcHeartbeat];
    heartbeat_changed_ = now;
    watchdog_lost_ = false;
  }
  const uint16_t ack = plc[reg::kResultAckSeq];
  if (ack != last_result_ack_) {
    last_result_ack_ = ack;
    if (result_seq_ != 0 && ack == result_seq_) {
      result_valid_ = false;
      overrun_ = false;
      done_state_ = State::kReady;
    }
  }
  std::optional<Work> work;
  const uint16_t seq = plc[reg::kCommandSeq];
  if (seq != last_command_seq_) {
    last_command_seq_ = seq;
    const auto code = static_cast<Command>(plc[reg::kCommandCode]);
    const bool known = plc[reg::kCommandCode] >= 1 && plc[reg::kCommandCode] <= 6;
    if (!known) {
      Nack(seq, ResultCode::kUnknownCommand);
    } else if (busy_) {
      overrun_ = true;
      Nack(seq, ResultCode::kBusy);
    } else if (refuse_backend_ &&
               (code == Command::kCaptureDetect || code == Command::kDetectLast ||
                code == Command::kSelectParameterSet)) {
      Nack(seq, ResultCode::kShuttingDown);
    } else if (code == Command::kGetPage || code == Command::kNextPage) {
      const int page = code == Command::kGetPage ? plc[reg::kRequestPage] : page_ + 1;
      if (result_seq_ == 0 || page >= PageCount()) {
        Nack(seq, ResultCode::kBadParameter);
      } else {
        Ack(seq);
        page_ = page;
        done_seq_ = seq;
        WritePage();
      }
    } else if (code == Command::kClearResults) {
      Ack(seq);
      ClearResult();
      Done(seq, ResultCode::kOk);
      done_state_ = State::kReady;
    } else {
      Ack(seq);
      busy_ = true;
      Work w;
      w.command = code;
      w.seq = seq;
      w.parameter_set = plc[reg::kParameterSet];
      w.max_objects = plc[reg::kMaxObjects];
      if (code != Command::kSelectParameterSet) {
        // The old result is no longer "the" result once a new capture starts.
        result_valid_ = false;
        if (plc[reg::kRobotPoseValid] != 0)
          latched_robot_pose_ = GetPose(plc + reg::kRobotPose, config_.word_order);
        else
          latched_robot_pose_.reset();
      }
      work = w;
    }
  }
  WriteHeader();
  return work;
}

void Handshake::OnWorkDone(const Work& work, PlcResult result, Clock::time_point now) {
  busy_ = false;
  if (work.command == Command::kSelectParameterSet) {
    if (result.code == ResultCode::kOk) active_parameter_set_ = work.parameter_set;
    Done(work.seq, result.code);
  } else {
    if (work.max_objects > 0 && static_cast<int>(result.objects.size()) > work.max_objects)
      result.objects.resize(work.max_objects);
    if (result.code == ResultCode::kOk && result.objects.empty())
      result.code = ResultCode::kNoObjects;
    const ResultCode code = result.code;
    if (IsResultCode(code))
      SetResult(std::move(result), now);
    else
      ClearResult();
    Done(work.seq, code);
  }
  WriteHeader();
}

void Handshake::Publish(PlcResult result, Clock::time_point now) {
  if (result.code == ResultCode::kOk && result.objects.empty())
    result.code = ResultCode::kNoObjects;
  result_code_ = result.code;
  error_ = !IsResultCode(result.code);
  if (!error_)
    SetResult(std::move(result), now);
  else
    ClearResult();
  WriteHeader();
}

void Handshake::Tick(Clock::time_point now) {
  now_ = now;
  const auto period = std::chrono::milliseconds(config_.heartbeat_period_ms);
  while (now - heartbeat_time_ >= period) {
    heartbeat_time_ += period;
    ++heartbeat_;  // wraps 65535 -> 0
  }
  if (config_.watchdog_ms > 0 &&
      now - heartbeat_changed_ >= std::chrono::milliseconds(config_.watchdog_ms))
    watchdog_lost_ = true;
  WriteHeader();
}

void Handshake::SetSensorOk(bool ok) {
  sensor_ok_ = ok;
  WriteHeader();
}

void Handshake::Nack(uint16_t seq, ResultCode reason) {
  ack_seq_ = seq;
  ack_ = false;
  nack_ = true;
  result_code_ = reason;
}

void Handshake::Ack(uint16_t seq) {
  ack_seq_ = seq;
  ack_ = true;
  nack_ = false;
}

void Handshake::Done(uint16_t seq, ResultCode code) {
  done_seq_ = seq;
  result_code_ = code;
  const bool ok = code == ResultCode::kOk;
  error_ = !IsResultCode(code);
  done_state_ = ok ? State::kDoneOk : State::kDoneNotOk;
}

void Handshake::SetResult(PlcResult result, Clock::time_point now) {
  if (result_valid_) overrun_ = true;               // the PLC never acked the one we replace
  if (++result_counter_ == 0) result_counter_ = 1;  // 0 means "no result"
  result_seq_ = result_counter_;
  result_ = std::move(result);
  for (size_t i = 0; i < result_.objects.size(); ++i)
    if (result_.objects[i].rank <= 0) result_.objects[i].rank = static_cast<int>(i) + 1;
  result_time_ = now;
  result_valid_ = true;
  active_parameter_set_ = result_.parameter_set;
  page_ = 0;
  WritePage();
}

void Handshake::ClearResult() {
  result_ = PlcResult{};
  result_seq_ = 0;
  result_valid_ = false;
  page_ = 0;
  WritePage();
}

int Handshake::PageCount() const {
  const int n = static_cast<int>(result_.objects.size());
  return std::max(1, (n + config_.objects_per_page - 1) / config_.objects_per_page);
}

void Handshake::WritePage() {
  const WordOrder wo = config_.word_order;
  const int first = page_ * config_.objects_per_page;
  const int n = static_cast<int>(result_.objects.size());
  for (int slot = 0; slot < kObjectSlots; ++slot) {
    uint16_t* r = vision_.data() + ObjectAddress(slot, 0) - kVisionBlockStart;
    std::fill(r, r + kObjectSlotSize, uint16_t{0});
    const int i = first + slot;
    if (slot >= config_.objects_per_page || i >= n) continue;
    const PlcObject& o = result_.objects[i];
    bool clamped = false;
    const PoseSlots pose = EncodePose(o.pose, config_.orientation, &clamped);
    uint16_t flags = o.flags;
    // Any component: an unmeasured depth is 0 while width and height are known.
    if ((o.size_m.array() == 0.0).any()) flags |= object_flag::kSizeUnknown;
    std::array<int32_t, 3> size{};
    for (int k = 0; k < 3; ++k) size[k] = ScaleToInt32(o.size_m[k], kMetresToMicrometres, &clamped);
    if (clamped) flags |= object_flag::kPoseClamped;
    r[reg::kObjRank] = static_cast<uint16_t>(std::clamp(o.rank, 0, 65535));
    r[reg::kObjLabel] = static_cast<uint16_t>(std::clamp(o.label, 0, 65535));
    const double score = std::isfinite(o.score) ? std::clamp(o.score, 0.0, 1.0) : 0.0;
    r[reg::kObjScore] = static_cast<uint16_t>(std::lround(score * 1e4));
    r[reg::kObjFlags] = flags;
    PutPose(pose, wo, r + reg::kObjPose);
    for (int k = 0; k < 3; ++k) PutI32(size[k], wo, r + reg::kObjSize + 2 * k);
  }
}

void Handshake::WriteHeader() {
  auto at = [this](int address) -> uint16_t& { return vision_[address - kVisionBlockStart]; };
  const WordOrder wo = config_.word_order;
  at(reg::kInterfaceVersionReg) = kInterfaceVersion;
  at(reg::kVisionHeartbeat) = heartbeat_;
  State state = done_state_;
  if (busy_)
    state = State::kBusy;
  else if (!sensor_ok_)
    state = State::kError;
  at(reg::kState) = static_cast<uint16_t>(state);
  uint16_t bits = 0;
  if (!busy_ && sensor_ok_) bits |= status_bit::kReady;
  if (ack_) bits |= status_bit::kAck;
  if (nack_) bits |= status_bit::kNack;
  if (busy_) bits |= status_bit::kBusy;
  if (result_valid_) bits |= status_bit::kResultValid;
  if (error_) bits |= status_bit::kError;
  if (watchdog_lost_) bits |= status_bit::kWatchdogLost;
  if (sensor_ok_) bits |= status_bit::kSensorOk;
  if (overrun_) bits |= status_bit::kOverrun;
  at(reg::kStatusBits) = bits;
  at(reg::kAckSeq) = ack_seq_;
  at(reg::kDoneSeq) = done_seq_;
  at(reg::kResultCode) = static_cast<uint16_t>(result_code_);
  at(reg::kResultSeq) = result_seq_;
  const int n = static_cast<int>(result_.objects.size());
  const int first = page_ * config_.objects_per_page;
  const int in_page = std::clamp(n - first, 0, config_.objects_per_page);
  at(reg::kObjectCount) = static_cast<uint16_t>(std::min(n, 65535));
  at(reg::kPageIndex) = static_cast<uint16_t>(page_);
  at(reg::kObjectsInPage) = static_cast<uint16_t>(in_page);
  at(reg::kObjectsRemaining) = static_cast<uint16_t>(std::clamp(n - first - in_page, 0, 65535));
  at(reg::kOrientation) = static_cast<uint16_t>(config_.orientation);
  at(reg::kFrame) = static_cast<uint16_t>(config_.frame);
  at(reg::kActiveParameterSet) = static_cast<uint16_t>(std::clamp(active_parameter_set_, 0, 65535));
  at(reg::kPageSize) = static_cast<uint16_t>(config_.objects_per_page);
  const auto age_ms =
      result_seq_ == 0
          ? 0
          : std::chrono::duration_cast<std::chrono::milliseconds>(now_ - result_time_).count();
  PutU32(static_cast<uint32_t>(std::clamp<long long>(age_ms, 0, 0xFFFFFFFFll)), wo,
         &at(reg::kResultAgeMs));
  const double us = result_seq_ == 0 ? 0.0 : result_.processing_ms * 1000.0;
  PutU32(static_cast<uint32_t>(std::clamp(std::isfinite(us) ? us : 0.0, 0.0, 4294967295.0)), wo,
         &at(reg::kProcessingTimeUs));
  PutU32(result_seq_ == 0 ? 0u : result_.id, wo, &at(reg::kResultId));
  at(reg::kUnpickableCount) =
      static_cast<uint16_t>(result_seq_ == 0 ? 0 : std::clamp(result_.unpickable_count, 0, 65535));
  at(reg::kUnpickableReason) =
      static_cast<uint16_t>(result_seq_ == 0 ? UnpickableReason::kNone : result_.unpickable_reason);
}

}  // namespace stevedore::plc
