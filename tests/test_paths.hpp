#pragma once
// Where tests find the real recordings (../shared/data/real beside the project root, or
// $STEVEDORE_SHARED_DIR/data/real) and the built binaries.

#include <cstdlib>
#include <string>

namespace stevedore::testing {

inline std::string RealDataDir() {
  if (const char* shared = std::getenv("STEVEDORE_SHARED_DIR"))
    return std::string(shared) + "/data/real";
  return std::string(STEVEDORE_SOURCE_DIR) + "/../shared/data/real";
}
inline std::string RealDataFile(const std::string& name) { return RealDataDir() + "/" + name; }
inline std::string BinaryDir() { return STEVEDORE_BINARY_DIR; }
inline std::string StevedoreBinary() { return BinaryDir() + "/apps/stevedore/stevedore"; }

}  // namespace stevedore::testing
