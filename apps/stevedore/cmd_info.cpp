// stevedore info: what a scan file holds.
#include <chrono>
#include <cmath>
#include <cstdio>

#include "apps/stevedore/cli.hpp"
#include "apps/stevedore/commands.hpp"
#include "vision/io/scan_io.hpp"

namespace stevedore::cli {

int RunInfo(int argc, char** argv) {
  const std::string cmd = "info";
  Args args(argc, argv, {"help"});
  if (Status s = args.CheckKnown({"help"}); !s.ok()) return Fail(cmd, s);
  if (args.Has("help") || args.positionals().size() != 1) {
    if (args.Has("help")) {
      std::printf("usage: stevedore info SCAN.(ply|pcd)\n");
      return kExitOk;
    }
    return FailUsage(cmd, "expects exactly one scan file (usage: stevedore info SCAN)");
  }
  const std::string path = args.positionals()[0];
  const auto t0 = std::chrono::steady_clock::now();
  auto scan = ReadScan(path);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!scan) return Fail(cmd, scan.status());
  float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  size_t valid = 0;
  for (size_t i = 0; i < scan->size(); ++i) {
    if (!scan->IsValid(i)) continue;
    ++valid;
    const auto& p = (*scan->points)[i];
    const float v[3] = {p.x, p.y, p.z};
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], v[k]), hi[k] = std::max(hi[k], v[k]);
  }
  std::printf("%s\n", path.c_str());
  std::printf("  points     %zu (%zu valid)\n", scan->size(), valid);
  if (scan->IsOrganised())
    std::printf("  organised  %d rows x %d cols\n", scan->rows(), scan->cols());
  else
    std::printf("  organised  no\n");
  std::printf("  attributes%s%s%s%s\n", scan->HasIntensity() ? " intensity" : "",
              scan->HasRgb() ? " rgb" : "", scan->HasLabel() ? " label" : "",
              scan->profiles.empty() ? "" : " profiles");
  std::printf("  bounds     x [%.3f, %.3f]  y [%.3f, %.3f]  z [%.3f, %.3f] m\n", lo[0], hi[0],
              lo[1], hi[1], lo[2], hi[2]);
  std::printf("  loaded in  %.1f ms\n", ms);
  return kExitOk;
}

}  // namespace stevedore::cli
