#pragma once
// Where tests find the real recordings (tests/data/real in the tree, with their licences and
// checksums) and the built binaries.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace stevedore::testing {

inline std::string RealDataDir() { return std::string(STEVEDORE_SOURCE_DIR) + "/tests/data/real"; }
/// The path of a real recording; a missing file fails the calling test with a message that
/// says where it was looked for (a skipped test would hide the missing data).
inline std::string RealDataFile(const std::string& name) {
  const std::string path = RealDataDir() + "/" + name;
  if (!std::filesystem::exists(path))
    ADD_FAILURE() << "real data file missing: " << path << " (see tests/data/real/SOURCES.md)";
  return path;
}
inline std::string BinaryDir() { return STEVEDORE_BINARY_DIR; }
inline std::string StevedoreBinary() { return BinaryDir() + "/apps/stevedore/stevedore"; }
inline std::string StevedoredBinary() { return BinaryDir() + "/apps/stevedored/stevedored"; }

}  // namespace stevedore::testing
