// The stevedore binary as a user runs it: exit codes, one-line errors, reproducible output.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/test_paths.hpp"

namespace {

struct CliRun {
  int exit_code = -1;
  std::string out;  // stdout and stderr together
};

CliRun Stevedore(const std::string& args) {
  const std::string cmd = stevedore::testing::StevedoreBinary() + " " + args + " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

int Lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

TEST(Cli, NoCommandIsUsageError) {
  EXPECT_EQ(Stevedore("").exit_code, 2);
  const CliRun r = Stevedore("frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(Lines(r.out), 1) << r.out;
}

TEST(Cli, SimulateListsPresets) {
  const CliRun r = Stevedore("simulate --list");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* name :
       {"standard", "uniform_large", "uniform_medium", "uniform_small", "mixed_sizes", "touching",
        "rotated", "sparse_far_corner", "unloaded_rows", "misaligned_column", "sacks"})
    EXPECT_NE(r.out.find(name), std::string::npos) << name;
}

TEST(Cli, SimulateSameSeedGivesIdenticalFiles) {
  namespace fs = std::filesystem;
  const fs::path base = fs::temp_directory_path() / "stevedore_cli_sim";
  fs::remove_all(base);
  const CliRun a =
      Stevedore("simulate --scene rotated --seed 42 --profiles 200 --out " + (base / "a").string());
  ASSERT_EQ(a.exit_code, 0) << a.out;
  const CliRun b =
      Stevedore("simulate --scene rotated --seed 42 --profiles 200 --threads 1 --out " +
                (base / "b").string());
  ASSERT_EQ(b.exit_code, 0) << b.out;
  const CliRun c =
      Stevedore("simulate --scene rotated --seed 43 --profiles 200 --out " + (base / "c").string());
  ASSERT_EQ(c.exit_code, 0) << c.out;
  for (const char* f :
       {"scan.ply", "scan_unorganised.ply", "ground_truth.json", "labels_instance.bin",
        "labels_plane.bin", "range.png", "intensity.png", "truth.png"}) {
    const std::string fa = Slurp(base / "a" / f);
    EXPECT_FALSE(fa.empty()) << f;
    EXPECT_EQ(fa, Slurp(base / "b" / f)) << f << " differs between two runs with one seed";
  }
  EXPECT_NE(Slurp(base / "a" / "scan.ply"), Slurp(base / "c" / "scan.ply"));
  const CliRun info = Stevedore("info " + (base / "a" / "scan.ply").string());
  EXPECT_EQ(info.exit_code, 0) << info.out;
  EXPECT_NE(info.out.find("200 rows x 841 cols"), std::string::npos) << info.out;
  fs::remove_all(base);
}

TEST(Cli, BadArgumentsGiveOneLineAndExit2) {
  for (const char* args : {"simulate --scene nowhere", "simulate --seed x", "simulate --bogus 1",
                           "simulate --profiles 0", "simulate extra", "info",
                           "info /nonexistent/scan.ply", "info /etc/hostname"}) {
    const CliRun r = Stevedore(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.out;
    EXPECT_EQ(Lines(r.out), 1) << args << ": " << r.out;
  }
}

TEST(Cli, BadScanFilesGiveOneLineAndExit2) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "stevedore_cli_bad";
  fs::create_directories(dir);
  const std::pair<const char*, const char*> cases[] = {
      {"truncated.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n\x01\x02\x03"},
      {"noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n"},
      {"empty.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\n"
       "HEIGHT 1\nPOINTS 0\nDATA ascii\n"},
      {"nan.pcd",
       "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\n"
       "HEIGHT 1\nPOINTS 1\nDATA ascii\nnan nan nan\n"},
      {"absurd.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
       "property float x\nproperty float y\nproperty float z\nend_header\n"},
  };
  for (const auto& [name, text] : cases) {
    std::ofstream(dir / name, std::ios::binary) << text;
    const CliRun r = Stevedore("info " + (dir / name).string());
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.out;
    EXPECT_EQ(Lines(r.out), 1) << name << ": " << r.out;
    EXPECT_NE(r.out.find(name), std::string::npos) << "the message must name the file: " << r.out;
  }
  fs::remove_all(dir);
}

}  // namespace
