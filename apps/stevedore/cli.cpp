#include "apps/stevedore/cli.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "core/param_table.hpp"

namespace stevedore::cli {

Args::Args(int argc, char** argv, std::vector<std::string> switches)
    : switches_(std::move(switches)) {
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a.size() > 2 && a.rfind("--", 0) == 0) {
      std::string name = a.substr(2), value;
      if (auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
      } else if (std::find(switches_.begin(), switches_.end(), name) == switches_.end()) {
        if (i + 1 >= argc) {
          missing_value_ = name;
        } else {
          value = argv[++i];
        }
      }
      flags_.emplace_back(name, value);
    } else {
      positionals_.push_back(a);
    }
  }
}

bool Args::Has(const std::string& flag) const {
  return std::any_of(flags_.begin(), flags_.end(), [&](const auto& f) { return f.first == flag; });
}

std::optional<std::string> Args::Get(const std::string& flag) const {
  for (auto it = flags_.rbegin(); it != flags_.rend(); ++it)
    if (it->first == flag) return it->second;
  return std::nullopt;
}

std::vector<std::string> Args::GetAll(const std::string& flag) const {
  std::vector<std::string> out;
  for (const auto& f : flags_)
    if (f.first == flag) out.push_back(f.second);
  return out;
}

std::string Args::GetOr(const std::string& flag, const std::string& fallback) const {
  auto v = Get(flag);
  return v ? *v : fallback;
}

Expected<long long> Args::GetInt(const std::string& flag, long long fallback) const {
  auto v = Get(flag);
  if (!v) return fallback;
  long long out = 0;
  if (Status s = ParseParamInt("--" + flag, *v, out); !s.ok()) return s;
  return out;
}

Expected<double> Args::GetDouble(const std::string& flag, double fallback) const {
  auto v = Get(flag);
  if (!v) return fallback;
  double out = 0;
  if (Status s = ParseParamDouble("--" + flag, *v, out); !s.ok()) return s;
  return out;
}

Status Args::CheckKnown(const std::vector<std::string>& known) const {
  for (const auto& f : flags_)
    if (std::find(known.begin(), known.end(), f.first) == known.end())
      return InvalidArgument("unknown option --" + f.first);
  if (!missing_value_.empty()) return InvalidArgument("--" + missing_value_ + " needs a value");
  return {};
}

namespace {

/// `dir` and its parents; an error names --flag and the path it was given (`given`).
Status MakeDirectories(const std::string& flag,
                       const std::string& given,
                       const std::filesystem::path& dir) {
  std::error_code ec;
  if (!dir.empty()) std::filesystem::create_directories(dir, ec);
  if (ec) {
    std::string message = "--" + flag + " " + given + ": cannot create directory";
    // (append, not " " + string: GCC 12 warns falsely on that temporary, -Wrestrict)
    if (dir.string() != given) message.append(" ").append(dir.string());
    return InvalidArgument(message.append(": ").append(ec.message()));
  }
  return {};
}

}  // namespace

Status PrepareOutputFile(const std::string& flag, const std::string& path) {
  if (path == "-") return {};
  const auto where = [&] { return "--" + flag + " " + path + ": "; };
  if (path.empty()) return InvalidArgument("--" + flag + " needs a file name");
  if (Status s = MakeDirectories(flag, path, std::filesystem::path(path).parent_path()); !s.ok())
    return s;
  if (std::filesystem::is_directory(path))
    return InvalidArgument(where() + "is a directory, not a file");
  // Opening is the only test that holds for root, read-only mounts and ACLs alike.
  const bool existed = std::filesystem::exists(path);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return InvalidArgument(where() + "cannot write: " + std::strerror(errno));
  ::close(fd);
  if (!existed) ::unlink(path.c_str());
  return {};
}

Status PrepareOutputDir(const std::string& flag, const std::string& dir) {
  if (dir.empty()) return InvalidArgument("--" + flag + " needs a directory");
  if (Status s = MakeDirectories(flag, dir, dir); !s.ok()) return s;
  const std::string probe = dir + "/.stevedore-write-test-" + std::to_string(::getpid());
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0)
    return InvalidArgument("--" + flag + " " + dir + ": cannot write: " + std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
  return {};
}

int Fail(const std::string& command, const Status& status) {
  std::fprintf(stderr, "stevedore %s: %s\n", command.c_str(), status.message().c_str());
  return status.code() == StatusCode::kInternal ? kExitInternal : kExitUsage;
}

int FailUsage(const std::string& command, const std::string& message) {
  return Fail(command, InvalidArgument(message));
}

std::optional<int> StartCommand(const std::string& command,
                                const Args& args,
                                const std::vector<std::string>& known,
                                const char* usage) {
  if (Status s = args.CheckKnown(known); !s.ok()) return Fail(command, s);
  if (args.Has("help")) {
    std::printf("%s", usage);
    return kExitOk;
  }
  if (!args.positionals().empty())
    return FailUsage(command, "unexpected argument '" + args.positionals()[0] + "'");
  return std::nullopt;
}

}  // namespace stevedore::cli
