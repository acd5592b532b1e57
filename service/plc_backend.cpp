#include "service/plc_backend.hpp"

#include <cmath>

#include "plc/detection_result.hpp"
#include "service/log.hpp"

namespace stevedore::service {

plc::PlcResult ToPlcResult(const Result& result, plc::Frame frame) {
  plc::PlcResult out = plc::PlcResultOf(*result.detection, frame);
  if (result.message->scan_quality() == v1::SCAN_QUALITY_DEGRADED) {
    out = plc::PlcResult{};  // a degraded scan offers nothing to pick (engine.cpp)
    out.code = plc::ResultCode::kScanIncomplete;
  }
  out.id = static_cast<uint32_t>(result.message->result_id());
  for (const auto& t : result.message->timing_ms()) {
    if (t.stage() == "service_total") out.processing_ms = t.ms();
  }
  return out;
}

Expected<std::string> EnginePlcBackend::SetName(int k) const {
  if (k == 0) return std::string();
  const auto config = engine_->config();
  int i = 1;
  for (const auto& [name, _] : config->parameter_sets) {
    if (i++ == k) return name;
  }
  return OutOfRange("parameter_set = " + std::to_string(k) + ", must be 0 (defaults) or 1.." +
                    std::to_string(config->parameter_sets.size()) +
                    " (the configured parameter_sets in name order)");
}

Status EnginePlcBackend::SelectParameterSet(int parameter_set) {
  auto name = SetName(parameter_set);
  return name.ok() ? Status() : name.status();
}

plc::PlcResult EnginePlcBackend::CaptureAndDetect(int parameter_set) {
  return Run(parameter_set, false);
}

plc::PlcResult EnginePlcBackend::DetectLast(int parameter_set) { return Run(parameter_set, true); }

plc::PlcResult EnginePlcBackend::Run(int parameter_set, bool last_capture) {
  plc::PlcResult failed;
  auto name = SetName(parameter_set);
  if (!name.ok()) {
    failed.code = plc::ResultCode::kBadParameter;
    return failed;
  }
  JobRequest job;
  job.parameter_set = name.value();
  job.reuse_last_capture = last_capture;
  auto future = engine_->Submit(std::move(job));
  if (!future.ok()) {
    failed.code = future.status().code() == StatusCode::kResourceExhausted
                      ? plc::ResultCode::kBusy
                      : plc::ResultCode::kBadParameter;
    Log(LogLevel::kWarning, "plc_command_refused", {F("error", future.status().ToString())});
    return failed;
  }
  Outcome out = future.value().get();
  if (!out.result.message) {
    // Acquisition failed (sensor, no capture yet) or the engine is shutting down.
    failed.code = out.status.code() == StatusCode::kInternal ? plc::ResultCode::kInternalError
                                                             : plc::ResultCode::kCaptureFailed;
    Log(LogLevel::kWarning, "plc_capture_failed", {F("error", out.status.ToString())});
    return failed;
  }
  plc::PlcResult r = ToPlcResult(out.result, frame_);
  r.parameter_set = parameter_set;
  return r;
}

}  // namespace stevedore::service
