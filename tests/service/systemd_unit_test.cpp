// deploy/stevedored.service against what the daemon needs: a port below 1024 (Modbus 502) under
// DynamicUser needs CAP_NET_BIND_SERVICE, and systemd must wait longer than the daemon's
// longest drain on SIGTERM or it kills a clean shutdown (and the recordings still queued).

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "service/config.hpp"
#include "tests/support/cli_runner.hpp"
#include "tests/support/test_paths.hpp"

namespace stevedore {
namespace {

const std::string kUnit = std::string(STEVEDORE_SOURCE_DIR) + "/deploy/stevedored.service";

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The [Service] section's keys (the last assignment wins, as in systemd).
std::map<std::string, std::string> ServiceKeys(const std::string& text) {
  std::map<std::string, std::string> keys;
  std::istringstream in(text);
  std::string line, section;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[') {
      section = line;
      continue;
    }
    const size_t eq = line.find('=');
    if (section == "[Service]" && eq != std::string::npos)
      keys[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return keys;
}

TEST(SystemdUnit, BindsPrivilegedPortsUnderDynamicUser) {
  auto keys = ServiceKeys(ReadFile(kUnit));
  ASSERT_EQ(keys["DynamicUser"], "yes");
  EXPECT_EQ(keys["AmbientCapabilities"], "CAP_NET_BIND_SERVICE");
  EXPECT_EQ(keys["CapabilityBoundingSet"], "CAP_NET_BIND_SERVICE");
}

TEST(SystemdUnit, StopTimeoutOutlastsTheLongestDrain) {
  // On SIGTERM stevedored drains gRPC calls for server.shutdown_grace_s, then joins the
  // running detection, whose acquisition may wait up to source.timeout_s for its sweep, then
  // writes the queued recordings. 20 s of reserve cover one detection and the recording flush
  // (docs/reliability.md, "Stopping").
  const service::CellConfig defaults;
  const int longest_s = defaults.server.shutdown_grace_s + defaults.source.timeout_s + 20;
  auto keys = ServiceKeys(ReadFile(kUnit));
  ASSERT_FALSE(keys["TimeoutStopSec"].empty());
  EXPECT_GE(std::atoi(keys["TimeoutStopSec"].c_str()), longest_s)
      << "TimeoutStopSec=" << keys["TimeoutStopSec"];
}

TEST(SystemdUnit, SystemdAnalyzeVerifiesItCleanly) {
  // deploy/setup.sh installs it (Debian package systemd); a missing one fails, not skips.
  ASSERT_EQ(std::system("command -v systemd-analyze >/dev/null 2>&1"), 0)
      << "systemd-analyze not installed: run deploy/setup.sh (Debian package systemd)";
  // The installed binary path does not exist here: verify checks that ExecStart exists.
  std::string unit = ReadFile(kUnit);
  const std::string installed = "/usr/local/bin/stevedored";
  const size_t at = unit.find(installed);
  ASSERT_NE(at, std::string::npos);
  unit.replace(at, installed.size(), testing::StevedoredBinary());
  const auto dir = std::filesystem::temp_directory_path() / "stevedore_systemd_unit";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "stevedored.service").string();
  std::ofstream(path) << unit;
  // verify exits 0 even for keys it ignores: any output is a finding.
  const testing::CliRun r = testing::RunProgram("systemd-analyze", "verify " + path);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(r.out, "");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace stevedore
