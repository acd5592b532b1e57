#include "apps/stevedore/segmenters_exec.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "apps/stevedore/cli.hpp"

namespace stevedore::cli {

int RunInSegmentersBinary(const char* command, int argc, char** argv) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) {
    std::fprintf(stderr, "stevedore %s: cannot find this executable (/proc/self/exe: %s)\n",
                 command, ec.message().c_str());
    return kExitInternal;
  }
  const std::string sibling = (self.parent_path() / "stevedore-segmenters").string();
  std::vector<char*> args;
  std::string name = "stevedore-segmenters", cmd = command;
  args.push_back(name.data());
  args.push_back(cmd.data());
  for (int i = 0; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  std::fflush(stdout);
  std::fflush(stderr);
  ::execv(sibling.c_str(), args.data());
  std::fprintf(stderr, "stevedore %s: cannot run %s: %s\n", command, sibling.c_str(),
               std::strerror(errno));
  return kExitInternal;
}

}  // namespace stevedore::cli
