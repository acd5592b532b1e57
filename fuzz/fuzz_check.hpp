#pragma once
// What the fuzz targets share: a property check that libFuzzer reports as a crash (abort), and
// the one-line rule for error messages of outside input.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/status.hpp"

namespace stevedore::fuzz {

inline void Check(bool condition) {
  if (!condition) std::abort();
}

/// A refusal must say something, on one line (the CLI and the logs print it as one).
inline void CheckRefusal(const Status& status) {
  if (status.ok() || status.message().empty() || status.message().find('\n') != std::string::npos) {
    std::fprintf(stderr, "fuzz: refusal without a one-line message: [%s]\n",
                 status.ToString().c_str());
    std::abort();
  }
}

}  // namespace stevedore::fuzz
