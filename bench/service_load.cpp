// Load benchmark of stevedored: sustained Detect requests from concurrent clients for a fixed
// time against the real daemon on loopback. Reports throughput, p50/p99 latency and the
// daemon's memory over the run (peak and the first vs last quarter, which must be flat), and
// the same scan detected in this process as the reference: the service's overhead is the
// ratio of the two.
//   bench_service_load [--clients 1,4,8] [--seconds 20] [--profiles 1200] [--inline]
//                      [--workers 1]

#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "convert.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "stevedore/v1/service.grpc.pb.h"
#include "tests/support/daemon.hpp"
#include "vision/detect/detect.hpp"

namespace {

using namespace stevedore;
using Clock = std::chrono::steady_clock;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5));
  return v[k];
}

// Uploads the chunks and names the upload in `request`. A Detect releases its upload, so
// every request needs its own; retried while the server's upload-stream limits are reached.
bool UploadFor(v1::Stevedore::Stub& stub,
               const std::vector<v1::ScanChunk>& chunks,
               v1::DetectRequest& request) {
  for (int attempt = 0; attempt < 1000; ++attempt) {
    grpc::ClientContext ctx;
    v1::UploadScanResponse resp;
    auto w = stub.UploadScan(&ctx, &resp);
    for (const auto& c : chunks) {
      if (!w->Write(c)) break;
    }
    w->WritesDone();
    const grpc::Status s = w->Finish();
    if (s.ok()) {
      request.set_scan_id(resp.scan_id());
      return true;
    }
    if (s.error_code() != grpc::StatusCode::RESOURCE_EXHAUSTED) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

long RssKb(pid_t pid, const char* key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + std::strlen(key));
  }
  return 0;
}

// The daemon as the service tests start it (tests/service/daemon.hpp): a real stevedored on
// 127.0.0.1:0 with a cell config; RSS is read from /proc of its pid.
std::unique_ptr<testing::Daemon> StartDaemon(int workers, int queue_depth) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("stevedore_load_" + std::to_string(getpid()));
  std::ostringstream yaml;
  yaml << "server:\n  workers: " << workers << "\n  queue_depth: " << queue_depth
       << "\nlog_level: \"warning\"\n";
  return std::make_unique<testing::Daemon>(
      std::vector<std::string>{"--config", testing::WriteConfig(dir, "cell.yaml", yaml.str())});
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> clients = {1, 4, 8};
  double seconds = 20;
  int profiles = 1200;
  int workers = 1;
  bool inline_scan = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--clients" && i + 1 < argc) {
      clients.clear();
      std::stringstream ss(argv[++i]);
      for (std::string t; std::getline(ss, t, ',');) clients.push_back(std::stoi(t));
    } else if (a == "--seconds" && i + 1 < argc) {
      seconds = std::stod(argv[++i]);
    } else if (a == "--profiles" && i + 1 < argc) {
      profiles = std::stoi(argv[++i]);
    } else if (a == "--workers" && i + 1 < argc) {
      workers = std::stoi(argv[++i]);
    } else if (a == "--inline") {
      inline_scan = true;
    } else {
      std::fprintf(stderr,
                   "usage: bench_service_load [--clients 1,4,8] [--seconds S] "
                   "[--profiles N] [--workers N] [--inline]\n");
      return 2;
    }
  }
  const sim::ScenePreset preset = sim::DefaultPreset();
  sim::SimParams sp = sim::ParamsForPreset(preset);
  sp.sweep.profiles = profiles;
  const Scan scan = sim::Simulate(sim::BuildScene(preset, 1), sp, 1).value().scan;

  // Reference: the same detection in this process, median of 5.
  std::vector<double> ref_ms;
  for (int i = 0; i < 5; ++i) {
    const auto t = Clock::now();
    const Detection d = DetectBoxes(scan);
    ref_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
  }
  const double ref = Percentile(ref_ms, 0.5);
  std::printf("scan: %s, %zu points; in-process DetectBoxes median %.1f ms (reference)\n",
              preset.name.c_str(), scan.size(), ref);
  std::printf(
      "| clients | mode | requests | throughput [1/s] | p50 [ms] | p99 [ms] | p50 / reference "
      "| busy | RSS first/last quarter [MB] | peak RSS [MB] "
      "|\n|---|---|---|---|---|---|---|---|---|---|\n");

  const int max_clients = *std::max_element(clients.begin(), clients.end());
  const auto daemon = StartDaemon(workers, max_clients);
  const testing::Daemon& d = *daemon;
  if (!d.running()) {
    std::fprintf(stderr, "stevedored did not start\n");
    return 1;
  }
  const std::string address = d.address();
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);
  args.SetMaxSendMessageSize(256 << 20);

  v1::DetectRequest request;
  std::vector<v1::ScanChunk> chunks;
  if (inline_scan) {
    wire::ScanToProto(scan, request.mutable_scan());
  } else {
    chunks = wire::ScanToChunks(scan, 65536);
  }
  for (int n : clients) {
    std::mutex mu;
    std::vector<double> latencies;
    std::atomic<int> busy{0}, errors{0};
    std::atomic<bool> stop{false};
    std::vector<long> rss;
    std::thread sampler([&] {
      while (!stop) {
        rss.push_back(RssKb(d.pid(), "VmRSS:"));
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
    });
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    std::vector<std::thread> threads;
    for (int c = 0; c < n; ++c) {
      threads.emplace_back([&] {
        auto stub = v1::Stevedore::NewStub(
            grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
        v1::DetectRequest mine = request;
        while (Clock::now() < end) {
          // Upload mode: the upload is not part of the measured latency.
          if (!inline_scan && !UploadFor(*stub, chunks, mine)) {
            ++errors;
            continue;
          }
          grpc::ClientContext ctx;
          v1::DetectResult r;
          const auto t = Clock::now();
          grpc::Status s = stub->Detect(&ctx, mine, &r);
          const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t).count();
          if (s.ok()) {
            std::lock_guard lock(mu);
            latencies.push_back(ms);
          } else if (s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) {
            ++busy;
          } else {
            ++errors;
          }
        }
      });
    }
    const auto t0 = Clock::now();
    for (auto& t : threads) t.join();
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    stop = true;
    sampler.join();
    const size_t q = std::max<size_t>(1, rss.size() / 4);
    const long first = *std::max_element(rss.begin(), rss.begin() + static_cast<long>(q));
    const long last = *std::max_element(rss.end() - static_cast<long>(q), rss.end());
    const double p50 = Percentile(latencies, 0.5);
    std::printf("| %d | %s | %zu | %.2f | %.0f | %.0f | %.2f | %d | %.0f / %.0f | %.0f |\n", n,
                inline_scan ? "inline" : "upload", latencies.size(), latencies.size() / elapsed,
                p50, Percentile(latencies, 0.99), p50 / ref, busy.load(), first / 1024.0,
                last / 1024.0, RssKb(d.pid(), "VmHWM:") / 1024.0);
    if (errors > 0) std::printf("  %d requests failed with other errors\n", errors.load());
    std::fflush(stdout);
  }
  const int code = daemon->Stop();
  std::filesystem::remove_all(std::filesystem::temp_directory_path() /
                              ("stevedore_load_" + std::to_string(getpid())));
  return code == 0 ? 0 : 1;
}
