#include "plc/backend_worker.hpp"

namespace stevedore::plc {

BackendWorker::BackendWorker(PlcBackend* backend,
                             std::mutex* mu,
                             Handshake* handshake,
                             int sensor_poll_ms)
    : backend_(backend), mu_(mu), handshake_(handshake), sensor_poll_ms_(sensor_poll_ms) {
  thread_ = std::thread([this] { Loop(); });
}

BackendWorker::~BackendWorker() { Stop(); }

void BackendWorker::Submit(const Work& work) {
  pending_ = work;
  cv_.notify_one();
}

void BackendWorker::Stop() {
  {
    std::lock_guard<std::mutex> lock(*mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void BackendWorker::Loop() {
  std::unique_lock<std::mutex> lock(*mu_);
  while (!stop_ || pending_) {
    cv_.wait_for(lock, std::chrono::milliseconds(sensor_poll_ms_),
                 [this] { return stop_ || pending_.has_value(); });
    if (stop_ && !pending_) break;
    std::optional<Work> work = std::move(pending_);
    pending_.reset();
    lock.unlock();
    PlcResult result;
    bool sensor_ok = false;
    // The backend must not throw; if it does anyway, the PLC sees internal_error, not a dead
    // thread.
    try {
      if (work) {
        switch (work->command) {
          case Command::kCaptureDetect:
            result = backend_->CaptureAndDetect(work->parameter_set);
            break;
          case Command::kDetectLast:
            result = backend_->DetectLast(work->parameter_set);
            break;
          case Command::kSelectParameterSet: {
            const Status st = backend_->SelectParameterSet(work->parameter_set);
            result.code = st.ok() ? ResultCode::kOk : ResultCode::kBadParameter;
            break;
          }
          default:
            result.code = ResultCode::kInternalError;
        }
      }
      sensor_ok = backend_->SensorOk();
    } catch (...) {
      result = PlcResult{};
      result.code = ResultCode::kInternalError;
    }
    lock.lock();
    const auto now = Handshake::Clock::now();
    if (work) {
      handshake_->OnWorkDone(*work, std::move(result), now);
      ++commands_run_;
    }
    handshake_->SetSensorOk(sensor_ok);
  }
}

}  // namespace stevedore::plc
