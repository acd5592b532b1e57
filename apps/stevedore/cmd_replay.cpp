// stevedore replay: the command of replay/replay.hpp (recordings and PLY/PCD scans through the
// detection pipeline again, a report, a comparison that can gate a parameter change, a PLC
// dry run): arguments, progress on stderr, the report on stdout, exit codes.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <thread>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "apps/stevedore/detect_common.hpp"
#include "plc/modbus_server.hpp"
#include "record/detect_yaml.hpp"
#include "replay/plc_dry_run.hpp"
#include "replay/replay.hpp"
#include "replay/report.hpp"
#include "vision/detect/detect_params.hpp"
#include "vision/pose/orientation.hpp"

namespace stevedore::cli {

namespace {

namespace fs = std::filesystem;

constexpr int kExitCompareExceeded = 3;

constexpr const char* kUsage =
    "usage: stevedore replay PATH... [--out DIR] [--jobs N] [--params default|thesis]\n"
    "                        [--config CELL.yaml] [--set STAGE.FIELD=VALUE ...] [--no-pictures]\n"
    "                        [--compare | --compare-to REPLAY_DIR] [--tolerance-mm MM]\n"
    "                        [--tolerance-deg DEG] [--tolerance-boxes N] [--match-mm MM]\n"
    "PATH: recordings (.stvrec), PLY/PCD scans, or directories of them (searched recursively;\n"
    "a simulator output directory contributes its scan.ply). Each scan is detected again:\n"
    "recordings with the parameters stored in them, then --config's detect: mapping, then --set;\n"
    "scans with --params, --config, --set. Writes DIR/scans/NAME/{result.json, pictures},\n"
    "DIR/summary.json, DIR/report.md and DIR/report.html (metrics where ground truth is present:\n"
    "a recording's, or ground_truth.json beside a PLY). Default DIR: out/replay, jobs: 2.\n"
    "--compare: against the results stored in the recordings; --compare-to: against a previous\n"
    "replay's DIR. Per scan: boxes added/removed (matched by centre within --match-mm, default\n"
    "100), largest centre [mm] and normal [deg] change. Exit 3 when a scan exceeds\n"
    "--tolerance-boxes (default 0), --tolerance-mm (default 5) or --tolerance-deg (default 1),\n"
    "or has nothing to compare with; 2 on bad input.\n"
    "--plc-push HOST:PORT: a dry run for the PLC: afterwards, serve the results in push mode to\n"
    "the PLC's registers (--plc-command-address, default 0; --plc-result-address, default 100),\n"
    "one per capture command of the PLC, objects flagged 'replayed'; --plc-frame sensor|\n"
    "robot_base (default sensor), --plc-word-order abcd|cdab, --plc-orientation, --plc-timeout-s\n"
    "(default 600; exit 1 if the PLC has not fetched and acknowledged every result by then).\n";

std::string Clock(double s) {
  const long t = std::lround(s);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

/// One stderr line, redrawn in place on a terminal, one line per update otherwise.
class Progress {
 public:
  explicit Progress(size_t total) : total_(total), tty_(::isatty(STDERR_FILENO) != 0) {}
  void Done(size_t done, const std::string& name) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    const double per = elapsed / static_cast<double>(done);
    std::fprintf(stderr, "%s[%zu/%zu] %3.0f%% %.1f s/scan ETA %s  %s%s", tty_ ? "\r\033[K" : "",
                 done, total_, 100.0 * static_cast<double>(done) / static_cast<double>(total_), per,
                 Clock(per * static_cast<double>(total_ - done)).c_str(), name.c_str(),
                 tty_ && done < total_ ? "" : "\n");
    std::fflush(stderr);
  }

 private:
  size_t total_;
  bool tty_;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

/// The --plc-* options; INVALID_ARGUMENT naming the option. Only called with --plc-push set.
Expected<replay::PlcPushOptions> ParsePlcPushOptions(const Args& args) {
  replay::PlcPushOptions o;
  plc::ModbusServerConfig listen;  // reuse its HOST:PORT parser
  const std::string target = args.GetOr("plc-push", "");
  if (Status s = plc::SetListenAddress(target, &listen); !s.ok() || listen.listen_port == 0) {
    return InvalidArgument("--plc-push = '" + target + "' is not HOST:PORT of the PLC");
  }
  o.config.plc_host = listen.listen_host;
  o.config.plc_port = listen.listen_port;
  auto& h = o.config.handshake;
  h.frame = plc::Frame::kSensor;  // replays have no base frame unless their parameters had one
  if (auto f = args.Get("plc-frame")) {
    auto v = plc::ParseFrame(*f);
    if (!v.ok())
      return InvalidArgument("--plc-frame = '" + *f + "' is not one of sensor|robot_base");
    h.frame = v.value();
  }
  if (auto w = args.Get("plc-word-order")) {
    auto v = plc::ParseWordOrder(*w);
    if (!v.ok()) return InvalidArgument("--plc-word-order = '" + *w + "' is not one of abcd|cdab");
    h.word_order = v.value();
  }
  if (auto c = args.Get("plc-orientation")) {
    auto v = ParseEulerConvention(*c);
    if (!v.ok())
      return InvalidArgument("--plc-orientation = '" + *c +
                             "' is not one of zyx_kuka_abc|xyz_fixed|quaternion");
    h.orientation = v.value();
  }
  h.watchdog_ms = 0;  // a commissioning PLC may not send a heartbeat
  for (const auto& [flag, field] :
       {std::pair<const char*, int*>{"plc-command-address", &o.config.command_address},
        {"plc-result-address", &o.config.result_address}}) {
    auto v = args.GetInt(flag, *field);
    if (!v) return v.status();
    *field = static_cast<int>(*v);
  }
  auto t = args.GetDouble("plc-timeout-s", o.timeout_s);
  if (!t) return t.status();
  if (!(*t > 0)) return InvalidArgument("--plc-timeout-s must be > 0");
  o.timeout_s = *t;
  if (Status s = o.config.Validate(); !s.ok()) return InvalidArgument("--plc-*: " + s.message());
  return o;
}

}  // namespace

int RunReplay(int argc, char** argv) {
  const std::string cmd = "replay";
  Args args(argc, argv, {"help", "compare", "no-pictures"});
  if (Status s = args.CheckKnown({"help",
                                  "out",
                                  "jobs",
                                  "params",
                                  "config",
                                  "set",
                                  "no-pictures",
                                  "compare",
                                  "compare-to",
                                  "tolerance-mm",
                                  "tolerance-deg",
                                  "tolerance-boxes",
                                  "match-mm",
                                  "plc-push",
                                  "plc-frame",
                                  "plc-word-order",
                                  "plc-orientation",
                                  "plc-command-address",
                                  "plc-result-address",
                                  "plc-timeout-s"});
      !s.ok())
    return Fail(cmd, s);
  if (args.Has("help")) {
    std::printf("%s", kUsage);
    return kExitOk;
  }
  if (args.positionals().empty()) return FailUsage(cmd, "expects at least one PATH (see --help)");
  replay::ReplayOptions opt;
  auto base = ParamsByName(args.GetOr("params", "default"));
  if (!base) return Fail(cmd, base.status());
  opt.base = *base;
  opt.config = args.Get("config");
  opt.sets = args.GetAll("set");
  opt.out = args.GetOr("out", "out/replay");
  opt.pictures = !args.Has("no-pictures");
  auto jobs = args.GetInt("jobs", 2);
  if (!jobs) return Fail(cmd, jobs.status());
  if (*jobs < 1 || *jobs > 64) return FailUsage(cmd, "--jobs must be in [1, 64]");
  opt.jobs = static_cast<int>(*jobs);
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  opt.threads_per_job = std::max(1, cores / opt.jobs);
  if (args.Has("compare") && args.Has("compare-to"))
    return FailUsage(cmd, "--compare and --compare-to exclude each other");
  if (args.Has("compare")) opt.compare = replay::CompareMode::kStored;
  if (auto d = args.Get("compare-to")) {
    opt.compare = replay::CompareMode::kDir;
    opt.compare_dir = *d;
    if (!fs::is_directory(opt.compare_dir)) return Fail(cmd, NotFound(*d + ": no such directory"));
  }
  for (const auto& [flag, field] : {std::pair<const char*, double*>{"tolerance-mm", &opt.tol.mm},
                                    {"tolerance-deg", &opt.tol.deg},
                                    {"match-mm", &opt.tol.match_mm}}) {
    auto v = args.GetDouble(flag, *field);
    if (!v) return Fail(cmd, v.status());
    if (!(*v >= 0)) return FailUsage(cmd, std::string("--") + flag + " must be >= 0");
    *field = *v;
  }
  auto tb = args.GetInt("tolerance-boxes", 0);
  if (!tb) return Fail(cmd, tb.status());
  if (*tb < 0) return FailUsage(cmd, "--tolerance-boxes must be >= 0");
  opt.tol.boxes = static_cast<int>(*tb);
  std::optional<replay::PlcPushOptions> plc_push;
  if (args.Get("plc-push")) {
    auto push = ParsePlcPushOptions(args);
    if (!push) return Fail(cmd, push.status());
    plc_push = *push;
    opt.plc_frame = push->config.handshake.frame;
  }
  // Bad --config or --set: said once, before any scan is read.
  {
    DetectParams check = opt.base;
    if (opt.config)
      if (Status s = record::ApplyCellYamlFile(*opt.config, check); !s.ok()) return Fail(cmd, s);
    if (Status s = ApplyDetectOverrides(check, opt.sets); !s.ok()) return Fail(cmd, s);
  }
  auto items = replay::CollectInputs(args.positionals(), opt.out);
  if (!items) return Fail(cmd, items.status());
  if (Status s = PrepareOutputDir("out", opt.out.string()); !s.ok()) return Fail(cmd, s);

  Progress progress(items->size());
  const auto t0 = std::chrono::steady_clock::now();
  auto rows = replay::ReplayAll(
      *items, opt, [&](size_t done, const std::string& name) { progress.Done(done, name); });
  if (!rows) return Fail(cmd, rows.status());
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int exceeded = replay::CountExceeded(*rows);
  const replay::ReportFiles report = replay::MakeReport(*items, *rows, opt, wall_s);
  if (Status s = replay::WriteReport(report, opt.out); !s.ok()) return Fail(cmd, s);
  std::printf("%s", report.markdown.c_str());
  if (plc_push) {
    std::vector<plc::PlcResult> results;
    for (const replay::ScanResult& r : *rows) results.push_back(r.plc);
    if (Status s = replay::PushReplayToPlc(std::move(results), *plc_push, stderr); !s.ok()) {
      std::fprintf(stderr, "stevedore replay: %s\n", s.message().c_str());
      return kExitInternal;
    }
  }
  if (exceeded > 0) {
    std::string names;
    for (size_t i = 0; i < rows->size(); ++i)
      if ((*rows)[i].compare && (*rows)[i].compare->exceeded) names += " " + (*items)[i].name;
    std::fprintf(stderr, "stevedore replay: %d scan(s) changed beyond tolerance:%s\n", exceeded,
                 names.c_str());
    return kExitCompareExceeded;
  }
  return kExitOk;
}

}  // namespace stevedore::cli
