#pragma once
// The gRPC front end of stevedored: the Stevedore service (proto/stevedore/v1/service.proto),
// standard health checking (grpc.health.v1) and server reflection, over plaintext on loopback
// or TLS / mutual TLS from the configured PEM files.
//
// Health: "" is SERVING while the server runs; "stevedore.v1.Stevedore" follows the scan
// source (NOT_SERVING while Engine::SourceHealthy() is false: Trigger would fail UNAVAILABLE,
// while Detect of a sent scan still works). Idle clients cannot starve the others: uploads
// hold no thread and are dropped when they stall (server.upload_stall_s), and uploads and
// watchers are capped in total and per client host (server.max_*_streams*).

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>

#include "core/status.hpp"
#include "service/engine.hpp"

namespace grpc {
class Server;
}

namespace stevedore::service {

class StevedoreServiceImpl;

class GrpcServer {
 public:
  /// Listens on engine->config()->server.listen; UNAVAILABLE if the address cannot be bound,
  /// INVALID_ARGUMENT/NOT_FOUND for unreadable TLS files.
  static Expected<std::unique_ptr<GrpcServer>> Start(Engine* engine);
  ~GrpcServer();

  int port() const { return port_; }
  /// Health goes NOT_SERVING, new calls are refused, in-flight calls get `grace` to finish and
  /// are then cancelled.
  void Shutdown(std::chrono::milliseconds grace);

 private:
  GrpcServer() = default;
  // Every 100 ms: drops stalled uploads, sets detection's health from the source.
  void Monitor();
  void StopMonitor();

  std::unique_ptr<StevedoreServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  bool shut_down_ = false;
  bool source_healthy_ = false;  // as last told to the health service (monitor thread)
  std::mutex monitor_mutex_;
  std::condition_variable monitor_cv_;
  bool stop_monitor_ = false;
  std::thread monitor_;
};

}  // namespace stevedore::service
