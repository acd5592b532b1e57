// stevedore lms4000-emulator: serve a simulated LMS4000 sweep over CoLa-B on a loopback port.
#include <csignal>
#include <cstdio>
#include <string>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "sensors/lms4000/emulator.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"

namespace stevedore::cli {
namespace {

constexpr const char* kUsage =
    "usage: stevedore lms4000-emulator [--scene NAME] [--seed N] [--port P] [--rate HZ]\n"
    "                                  [--profiles N] [--drop-burst N] [--drop-burst-row R]\n"
    "                                  [--drop-fraction F] [--corrupt-fraction F]\n"
    "                                  [--fault-seed S]\n"
    "Simulates one sweep of a container scene (see 'stevedore simulate --list') and serves it as\n"
    "a SICK LMS4000 on 127.0.0.1:P (CoLa-B; 0 = a free port, printed on stdout): answers the\n"
    "start-up commands, then streams sSN LMDscandata at HZ telegrams/s (default 600; 0 = as fast\n"
    "as the client reads), looping over the sweep. Runs until SIGINT or SIGTERM.\n"
    "Faults (each sweep; a dropped telegram is not sent, its counter and time pass):\n"
    "  --drop-burst N        drop N consecutive telegrams, from row R (default: centred)\n"
    "  --drop-fraction F     drop each other telegram with chance F (0..1)\n"
    "  --corrupt-fraction F  flip the checksum of each sent telegram with chance F (0..1)\n"
    "  --fault-seed S        seed of the random faults (default 1)\n";

}  // namespace

int RunLms4000Emulator(int argc, char** argv) {
  const std::string cmd = "lms4000-emulator";
  Args args(argc, argv, {"help"});
  if (auto done =
          StartCommand(cmd, args,
                       {"help", "scene", "seed", "port", "rate", "profiles", "drop-burst",
                        "drop-burst-row", "drop-fraction", "corrupt-fraction", "fault-seed"},
                       kUsage))
    return *done;
  auto preset = sim::FindPreset(args.GetOr("scene", sim::DefaultPreset().name));
  if (!preset) return Fail(cmd, preset.status());
  auto seed = args.GetInt("seed", 1);
  if (!seed) return Fail(cmd, seed.status());
  if (*seed < 0) return FailUsage(cmd, "--seed must be >= 0");
  auto port = args.GetInt("port", 2112);
  if (!port) return Fail(cmd, port.status());
  if (*port < 0 || *port > 65535) return FailUsage(cmd, "--port must be in 0..65535");
  auto rate = args.GetDouble("rate", 600.0);
  if (!rate) return Fail(cmd, rate.status());
  sim::SimParams params = sim::ParamsForPreset(*preset);
  auto profiles = args.GetInt("profiles", params.sweep.profiles);
  if (!profiles) return Fail(cmd, profiles.status());
  params.sweep.profiles = static_cast<int>(*profiles);
  if (Status s = params.Validate(); !s.ok()) return Fail(cmd, s);

  auto sim = sim::Simulate(sim::BuildScene(*preset, static_cast<uint64_t>(*seed)), params,
                           static_cast<uint64_t>(*seed));
  if (!sim) return Fail(cmd, sim.status());

  sensors::lms4000::Lms4000EmulatorParams ep;
  ep.port = static_cast<uint16_t>(*port);
  ep.rate_hz = *rate;
  auto burst = args.GetInt("drop-burst", 0);
  auto burst_row = args.GetInt("drop-burst-row", -1);
  auto drop = args.GetDouble("drop-fraction", 0.0);
  auto corrupt = args.GetDouble("corrupt-fraction", 0.0);
  auto fault_seed = args.GetInt("fault-seed", 1);
  for (const Status& s :
       {burst.status(), burst_row.status(), drop.status(), corrupt.status(), fault_seed.status()})
    if (!s.ok()) return Fail(cmd, s);
  if (*burst < 0 || *burst > 1000000) return FailUsage(cmd, "--drop-burst must be in 0..1000000");
  if (*burst_row < -1 || *burst_row > 1000000)
    return FailUsage(cmd, "--drop-burst-row must be in -1..1000000");
  if (*fault_seed < 0) return FailUsage(cmd, "--fault-seed must be >= 0");
  ep.drop_burst = static_cast<int>(*burst);
  ep.drop_burst_row = static_cast<int>(*burst_row);
  ep.drop_fraction = *drop;
  ep.corrupt_fraction = *corrupt;
  ep.fault_seed = static_cast<uint64_t>(*fault_seed);
  if (Status s = ep.Validate(); !s.ok()) return FailUsage(cmd, s.message());

  // Block the signals before the emulator thread starts so that only sigwait below sees them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  sensors::lms4000::Lms4000Emulator emulator(std::move(sim->scan), ep);
  if (Status s = emulator.Start(); !s.ok()) return Fail(cmd, s);
  std::printf("lms4000-emulator: scene %s seed %lld, %d profiles, listening on 127.0.0.1:%u\n",
              preset->name.c_str(), *seed, params.sweep.profiles, emulator.port());
  std::fflush(stdout);
  int sig = 0;
  sigwait(&signals, &sig);
  emulator.Stop();
  const auto st = emulator.stats();
  std::printf(
      "lms4000-emulator: %llu connections, %llu commands, %llu telegrams, %llu dropped, %llu "
      "corrupted\n",
      static_cast<unsigned long long>(st.connections), static_cast<unsigned long long>(st.commands),
      static_cast<unsigned long long>(st.telegrams), static_cast<unsigned long long>(st.dropped),
      static_cast<unsigned long long>(st.corrupted));
  return kExitOk;
}

}  // namespace stevedore::cli
