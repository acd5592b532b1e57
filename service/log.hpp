#pragma once
// Structured logs: one JSON object per line on stderr, so journald and log shippers can index
// the fields. {"ts":"2026-12-12T15:04:05.123Z","level":"info","event":"detect","ms":412.5}

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace stevedore::service {

enum class LogLevel { kDebug, kInfo, kWarning, kError };

/// Messages below this level are dropped (default info).
void SetLogLevel(LogLevel level);
bool ParseLogLevel(const std::string& name, LogLevel& level);

/// A field value written as a JSON number when `number` is true, else as a string.
struct LogField {
  std::string key;
  std::string value;
  bool number = false;
};
LogField F(std::string key, std::string value);
LogField F(std::string key, const char* value);
LogField F(std::string key, double value);
LogField F(std::string key, long long value);
LogField F(std::string key, unsigned long long value);
LogField F(std::string key, int value);
LogField F(std::string key, size_t value);

void Log(LogLevel level, std::string_view event, const std::vector<LogField>& fields = {});

}  // namespace stevedore::service
