// stevedored: the Stevedore vision service for the robot cell (docs/api.md, deploy/). The flags
// and exit codes are kUsage below.

#include <signal.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "apps/common/scan_heap.hpp"
#include "service/config.hpp"
#include "service/engine.hpp"
#include "service/grpc_server.hpp"
#include "service/log.hpp"
#include "service/plc_backend.hpp"
#include "service/sources.hpp"

namespace {

using namespace stevedore;
using namespace stevedore::service;

constexpr const char* kUsage =
    "usage: stevedored [OPTION...]\n"
    "Serves box detection over gRPC (docs/api.md) and, with a PLC address, Modbus TCP\n"
    "(docs/plc-register-map.md). The options override the cell configuration\n"
    "(docs/configuration.md). Exit 0 on SIGTERM/SIGINT, 2 on bad configuration or usage (one\n"
    "line on stderr), 1 when the server cannot start.\n"
    "  --config FILE              the cell configuration (YAML); default: the built-in one\n"
    "  --listen HOST:PORT         gRPC address (server.listen, default 127.0.0.1:50051; port 0:\n"
    "                             any free port)\n"
    "  --modbus-listen HOST:PORT  serve the PLC's registers (plc.listen, default: no PLC bridge)\n"
    "  --source SPEC              scans from simulator:SCENE, replay:DIR or lms4000:HOST:PORT\n"
    "                             (source.spec, default simulator:default)\n"
    "  --log-level LEVEL          debug, info, warning or error (log_level, default info)\n"
    "  --ready-file PATH          once serving, write the gRPC port (line 1) and the Modbus port\n"
    "                             (line 2, 0 without a PLC bridge) to PATH\n"
    "  --print-default-config     print the complete commented configuration and exit\n"
    "  --parameters-markdown      print every parameter as Markdown (docs/parameters.md), exit\n"
    "  --version                  print the version and exit\n"
    "  --help                     print this text and exit\n";

int Fail(const std::string& line) {
  std::fprintf(stderr, "stevedored: %s\n", line.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  // Scan-sized buffers stay in one huge-page heap (apps/common/scan_heap.hpp): p50 at one
  // client 565 -> 404 ms when freed buffers stopped going back to the OS; one arena kept RSS
  // flat under 4 clients (bench/service_load.cpp --inline).
  ScanHeapOptions heap_options;
  heap_options.max_arenas = 1;
  const ScanHeapReport heap = ConfigureScanHeap(heap_options);
  std::string config_path, listen, modbus_listen, source, log_level, ready_file;
  bool print_default = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& out) -> bool {
      if (i + 1 >= argc) return false;
      out = argv[++i];
      return true;
    };
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "--version") {
      std::printf("stevedored %s\n", STEVEDORE_VERSION);
      return 0;
    } else if (a == "--print-default-config") {
      print_default = true;
    } else if (a == "--parameters-markdown") {
      std::fputs(ParametersMarkdown().c_str(), stdout);
      return 0;
    } else if (a == "--config") {
      if (!value(config_path)) return Fail("--config needs a file");
    } else if (a == "--listen") {
      if (!value(listen)) return Fail("--listen needs HOST:PORT");
    } else if (a == "--modbus-listen") {
      if (!value(modbus_listen)) return Fail("--modbus-listen needs HOST:PORT");
    } else if (a == "--source") {
      if (!value(source))
        return Fail("--source needs simulator:SCENE, replay:DIR or lms4000:HOST:PORT");
    } else if (a == "--log-level") {
      if (!value(log_level)) return Fail("--log-level needs debug|info|warning|error");
    } else if (a == "--ready-file") {
      if (!value(ready_file)) return Fail("--ready-file needs a path");
    } else if (a.rfind("--", 0) == 0) {
      return Fail("unknown option " + a + " (see --help)");
    } else {
      return Fail("unexpected argument '" + a + "' (see --help)");
    }
  }
  if (print_default) {
    const CellConfig defaults;  // (a named object: GCC 12 warns falsely on the temporary)
    std::fputs(ToYaml(defaults).c_str(), stdout);
    return 0;
  }

  // Scripts and tests wait for the ready file to learn the port: one that cannot be written
  // would keep them waiting on a running server, so it is refused before anything starts.
  if (!ready_file.empty()) {
    const std::string tmp = ready_file + ".tmp";
    std::FILE* probe = std::fopen(tmp.c_str(), "w");
    if (!probe)
      return Fail("--ready-file " + ready_file + ": cannot write: " + std::strerror(errno));
    std::fclose(probe);
    std::remove(tmp.c_str());
  }

  CellConfig config;
  if (!config_path.empty()) {
    auto loaded = LoadConfigFile(config_path);
    if (!loaded.ok()) return Fail(loaded.status().message());
    config = std::move(loaded.value());
  }
  if (!listen.empty()) config.server.listen = listen;
  if (!modbus_listen.empty()) config.plc.listen = modbus_listen;
  if (!source.empty()) config.source.spec = source;
  if (!log_level.empty()) config.log_level = log_level;
  if (Status s = config.Validate(); !s.ok()) return Fail(s.message());
  LogLevel level = LogLevel::kInfo;
  ParseLogLevel(config.log_level, level);
  SetLogLevel(level);
  Log(LogLevel::kInfo, "heap", {F("detail", heap.detail)});

  auto src = MakeSource(config.source, /*keep_raw=*/!config.recording.dir.empty());
  if (!src.ok()) return Fail(src.status().message());

  // Signals are taken by sigwait below: block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  std::unique_ptr<record::Recorder> recorder;
  if (!config.recording.dir.empty()) {
    auto opened = record::Recorder::Open(config.recording);
    if (!opened.ok())
      return Fail("recording.dir = '" + config.recording.dir + "': " + opened.status().message());
    recorder = std::move(opened.value());
  }
  Engine engine(config, std::move(src.value()), std::move(recorder));
  auto server = GrpcServer::Start(&engine);
  if (!server.ok()) {
    std::fprintf(stderr, "stevedored: %s\n", server.status().message().c_str());
    return 1;
  }
  const int port = server.value()->port();

  // The PLC bridge (Modbus TCP server), when plc.listen / --modbus-listen is set.
  std::unique_ptr<EnginePlcBackend> plc_backend;
  std::unique_ptr<plc::ModbusServer> modbus;
  if (!config.plc.listen.empty()) {
    auto server_config = PlcServerConfig(config);
    if (!server_config.ok()) return Fail(server_config.status().message());
    const plc::ModbusServerConfig& mc = server_config.value();
    plc_backend = std::make_unique<EnginePlcBackend>(&engine, mc.handshake.frame);
    auto started = plc::ModbusServer::Start(mc, plc_backend.get());
    if (!started.ok()) {
      std::fprintf(stderr, "stevedored: plc.listen = '%s': %s\n", config.plc.listen.c_str(),
                   started.status().message().c_str());
      server.value()->Shutdown(std::chrono::seconds(0));
      return 1;
    }
    modbus = std::move(started.value());
    Log(LogLevel::kInfo, "modbus_listening",
        {F("address", config.plc.listen), F("port", static_cast<int>(modbus->port())),
         F("frame", plc::FrameName(mc.handshake.frame))});
  }
  std::unique_ptr<plc::ModbusPushClient> push;
  if (!config.plc.push.empty()) {
    auto pc = PushClientConfig(config);
    if (!pc.ok()) return Fail(pc.status().message());
    if (!plc_backend)
      plc_backend = std::make_unique<EnginePlcBackend>(&engine, pc.value().handshake.frame);
    auto started = plc::ModbusPushClient::Start(pc.value(), plc_backend.get());
    if (!started.ok()) return Fail("plc.push: " + started.status().message());
    push = std::move(started.value());
    Log(LogLevel::kInfo, "modbus_push",
        {F("plc", config.plc.push), F("command_address", pc.value().command_address),
         F("result_address", pc.value().result_address)});
  }
  if (!ready_file.empty()) {
    // Line 1: the gRPC port; line 2: the Modbus port (0 = no PLC bridge).
    const std::string tmp = ready_file + ".tmp";
    std::ofstream(tmp) << port << "\n" << (modbus ? modbus->port() : 0) << "\n";
    std::rename(tmp.c_str(), ready_file.c_str());
  }
  Log(LogLevel::kInfo, "ready",
      {F("port", port), F("source", config.source.spec), F("workers", config.server.workers)});

  int sig = 0;
  sigwait(&signals, &sig);
  Log(LogLevel::kInfo, "shutdown", {F("signal", sig == SIGTERM ? "SIGTERM" : "SIGINT")});
  server.value()->Shutdown(std::chrono::seconds(config.server.shutdown_grace_s));
  Log(LogLevel::kDebug, "grpc_stopped");
  if (modbus) modbus->Stop();  // before the engine: its worker may be waiting for a detection
  if (push) push->Stop();
  engine.Shutdown();
  engine.FlushRecordings();
  Log(LogLevel::kDebug, "engine_stopped");
  const EngineStats st = engine.stats();
  Log(LogLevel::kInfo, "stopped",
      {F("completed", static_cast<unsigned long long>(st.completed)),
       F("failed", static_cast<unsigned long long>(st.failed)),
       F("cancelled", static_cast<unsigned long long>(st.cancelled)),
       F("rejected_full", static_cast<unsigned long long>(st.rejected_full))});
  return 0;
}
