#pragma once
// Small argument-parsing helpers shared by the subcommands. Errors are one line on stderr and
// exit code 2 (kExitUsage); success is 0; an internal failure is 1.

#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace stevedore::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;
inline constexpr int kExitUsage = 2;

/// Arguments of one subcommand: flags (--name value / --name=value / --switch) and positionals.
class Args {
 public:
  /// `switches` are flags that take no value; every other --flag takes one.
  Args(int argc, char** argv, std::vector<std::string> switches);

  bool Has(const std::string& flag) const;
  std::optional<std::string> Get(const std::string& flag) const;
  /// Every value of a repeatable flag, in order.
  std::vector<std::string> GetAll(const std::string& flag) const;
  std::string GetOr(const std::string& flag, const std::string& fallback) const;
  /// Parses a number flag with the parameter tables' parsers (core/param_table.hpp): the
  /// whole text, no overflow; a malformed value sets the returned status.
  Expected<long long> GetInt(const std::string& flag, long long fallback) const;
  Expected<double> GetDouble(const std::string& flag, double fallback) const;
  const std::vector<std::string>& positionals() const { return positionals_; }
  /// Flags given that are not in `known`: an error naming the first one; then a known flag
  /// given last without its value. In that order, so that `x --bogus` says what is wrong
  /// with --bogus, not that it lacks a value.
  Status CheckKnown(const std::vector<std::string>& known) const;

 private:
  std::vector<std::pair<std::string, std::string>> flags_;
  std::vector<std::string> positionals_;
  std::vector<std::string> switches_;
  std::string missing_value_;  ///< the last flag, when it needed a value and had none
};

/// Output paths are checked before the work starts, so that a typo costs a moment instead of
/// a detection or a replay: each makes the missing directories (as every --out does) and
/// proves it can write by writing. Errors name the flag and the path (INVALID_ARGUMENT).
/// An output file `path` ("-", stdout, passes): not a directory, its file openable for
/// writing (left untouched when it exists, removed again when it did not).
Status PrepareOutputFile(const std::string& flag, const std::string& path);
/// An output directory `dir`: a directory in which a file can be created.
Status PrepareOutputDir(const std::string& flag, const std::string& dir);

/// The start of a subcommand that takes no positional argument: a flag not in `known` fails,
/// --help prints `usage`, a positional argument fails. The exit code when the command ends
/// there, else nullopt.
std::optional<int> StartCommand(const std::string& command,
                                const Args& args,
                                const std::vector<std::string>& known,
                                const char* usage);

/// Prints "stevedore <command>: <message>" on stderr and returns kExitUsage (or kExitInternal
/// for kInternal statuses).
int Fail(const std::string& command, const Status& status);
int FailUsage(const std::string& command, const std::string& message);

}  // namespace stevedore::cli
