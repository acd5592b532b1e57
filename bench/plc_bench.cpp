// PLC poll latency and throughput: K clients (1, 2, 4) each reading the whole vision block
// (FC03, 120 registers at 100) back to back for a fixed time, against
//   ours       the real ModbusServer (fake backend, results published at 1 kHz meanwhile)
//   reference  a bare libmodbus server in the same process (tests/support/stand_in_plc.hpp): one
//              select() thread over the same clients, modbus_receive + modbus_reply on a
//              mapping under one uncontended lock, no checks
// measured in the same run on loopback. Prints per configuration the median over runs of p50,
// p99 [us] and reads/s, and the ratios ours / reference (latency > 1: we are slower).
//
//   bench_plc [--runs N] [--seconds S]     (defaults 5 runs of 1 s; --benchmark_* ignored)

#include <modbus/modbus.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "plc/modbus_server.hpp"
#include "tests/support/fake_backend.hpp"
#include "tests/support/stand_in_plc.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using stevedore::plc::kRegisterCount;
using stevedore::plc::kVisionBlockSize;
using stevedore::plc::kVisionBlockStart;

struct Measurement {
  double p50_us = 0, p99_us = 0, reads_per_s = 0;
  int errors = 0;
};

Measurement Poll(uint16_t port, int clients, double seconds) {
  std::vector<std::vector<double>> lat(clients);
  std::vector<int> errors(clients, 0);
  std::atomic<int> ready{0};
  std::atomic<bool> go{false};
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c)
    threads.emplace_back([&, c] {
      modbus_t* ctx = modbus_new_tcp("127.0.0.1", port);
      if (modbus_connect(ctx) != 0) {
        ++errors[c];
        ++ready;
        modbus_free(ctx);
        return;
      }
      uint16_t regs[kVisionBlockSize];
      modbus_read_registers(ctx, kVisionBlockStart, kVisionBlockSize, regs);  // warm up
      ++ready;
      while (!go) std::this_thread::yield();
      const auto end = Clock::now() + std::chrono::duration<double>(seconds);
      lat[c].reserve(200000);
      for (auto t0 = Clock::now(); t0 < end; t0 = Clock::now()) {
        if (modbus_read_registers(ctx, kVisionBlockStart, kVisionBlockSize, regs) !=
            kVisionBlockSize)
          ++errors[c];
        lat[c].push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      }
      modbus_close(ctx);
      modbus_free(ctx);
    });
  while (ready < clients) std::this_thread::yield();
  go = true;
  for (auto& t : threads) t.join();
  std::vector<double> all;
  Measurement m;
  for (int c = 0; c < clients; ++c) {
    all.insert(all.end(), lat[c].begin(), lat[c].end());
    m.errors += errors[c];
  }
  if (all.empty()) return m;
  std::sort(all.begin(), all.end());
  m.p50_us = all[all.size() / 2];
  m.p99_us = all[std::min(all.size() - 1, all.size() * 99 / 100)];
  m.reads_per_s = all.size() / seconds;
  return m;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5;
  double seconds = 1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc)
      runs = std::max(1, std::atoi(argv[++i]));
    else if (a == "--seconds" && i + 1 < argc)
      seconds = std::max(0.1, std::atof(argv[++i]));
    else if (a.rfind("--benchmark_", 0) != 0) {
      std::fprintf(stderr, "usage: bench_plc [--runs N] [--seconds S]\n");
      return 2;
    }
  }
  stevedore::plc::testing::FakeBackend backend;
  stevedore::plc::ModbusServerConfig config;
  config.listen_host = "127.0.0.1";
  config.listen_port = 0;
  auto server = stevedore::plc::ModbusServer::Start(config, &backend);
  if (!server) {
    std::fprintf(stderr, "bench_plc: %s\n", server.status().ToString().c_str());
    return 1;
  }
  // Results change under the readers, as in production (1 kHz, far above a real scan rate).
  std::atomic<bool> stop{false};
  std::thread publisher([&] {
    for (uint32_t k = 1; !stop; ++k) {
      (*server)->PublishResult(stevedore::plc::testing::MakeResult(k, 4));
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  stevedore::plc::testing::StandInPlc reference(
      {.registers = kRegisterCount, .tcp_no_delay = true});
  std::printf("PLC poll: FC03 of %d registers back to back, %d runs x %.1f s, medians\n",
              kVisionBlockSize, runs, seconds);
  std::printf("%-8s %-10s %10s %10s %12s\n", "clients", "server", "p50 [us]", "p99 [us]",
              "reads/s");
  for (int clients : {1, 2, 4}) {
    std::vector<double> p50[2], p99[2], rate[2];
    int errors = 0;
    for (int r = 0; r < runs; ++r) {
      for (int which = 0; which < 2; ++which) {  // interleaved so drift hits both alike
        const Measurement m =
            Poll(which == 0 ? (*server)->port() : reference.port(), clients, seconds);
        p50[which].push_back(m.p50_us);
        p99[which].push_back(m.p99_us);
        rate[which].push_back(m.reads_per_s);
        errors += m.errors;
      }
    }
    const char* names[2] = {"ours", "reference"};
    for (int which = 0; which < 2; ++which)
      std::printf("%-8d %-10s %10.1f %10.1f %12.0f\n", clients, names[which], Median(p50[which]),
                  Median(p99[which]), Median(rate[which]));
    std::printf("%-8d %-10s %10.2f %10.2f %12.2f%s\n", clients, "ratio",
                Median(p50[0]) / Median(p50[1]), Median(p99[0]) / Median(p99[1]),
                Median(rate[0]) / Median(rate[1]), errors ? "  (read errors!)" : "");
  }
  stop = true;
  publisher.join();
  return 0;
}
