#pragma once
// The thread that runs a PlcBackend's blocking commands for a Handshake, shared by the Modbus
// server and the push client: the Modbus side never waits for a capture.

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <thread>

#include "plc/backend.hpp"
#include "plc/handshake.hpp"

namespace stevedore::plc {

class BackendWorker {
 public:
  /// `mu` guards `handshake`; backend, mutex and handshake must outlive the worker. Polls
  /// backend->SensorOk() every `sensor_poll_ms` when idle and after every command.
  BackendWorker(PlcBackend* backend, std::mutex* mu, Handshake* handshake, int sensor_poll_ms);
  ~BackendWorker();
  BackendWorker(const BackendWorker&) = delete;
  BackendWorker& operator=(const BackendWorker&) = delete;

  /// Queues `work` (the Handshake accepts one backend command at a time). Call with *mu held.
  void Submit(const Work& work);
  /// Commands finished so far. Call with *mu held.
  uint64_t commands_run() const { return commands_run_; }
  /// Runs the command submitted but not started yet, if any, waits for the running one (each
  /// reaches the handshake), then ends the thread: an accepted command is never dropped. The
  /// caller refuses new ones first (Handshake::RefuseBackendCommands). Idempotent.
  void Stop();

 private:
  void Loop();

  PlcBackend* backend_;
  std::mutex* mu_;
  Handshake* handshake_;
  int sensor_poll_ms_;
  std::condition_variable cv_;
  std::optional<Work> pending_;  // guarded by *mu_
  bool stop_ = false;            // guarded by *mu_
  uint64_t commands_run_ = 0;    // guarded by *mu_
  std::thread thread_;
};

}  // namespace stevedore::plc
