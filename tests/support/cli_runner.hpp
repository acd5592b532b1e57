#pragma once
// Runs the built `stevedore` binary as a user would, for the CLI tests.

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

#include "tests/support/test_paths.hpp"

namespace stevedore::testing {

struct CliRun {
  int exit_code = -1;
  std::string out;  ///< stdout and stderr together
};

/// `BINARY ARGS`, its exit code and everything it printed.
inline CliRun RunProgram(const std::string& binary, const std::string& args) {
  const std::string cmd = binary + " " + args + " 2>&1";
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

/// `stevedore ARGS`.
inline CliRun RunStevedore(const std::string& args) { return RunProgram(StevedoreBinary(), args); }

inline int CountLines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace stevedore::testing
