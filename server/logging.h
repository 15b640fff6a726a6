// Structured logs on spdlog: one line per event, either "text" (message then key=value
// pairs, for people) or "json" (one JSON object per line, for log collectors).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "spdlog/spdlog.h"

namespace motionstyle::server {

enum class LogFormat { kText, kJson };

// Sets the default logger's pattern for `format`; call once at start.
void InitLogging(LogFormat format);

// A field of a log line: a key and a value already formatted as text or a number.
struct LogField {
  std::string key;
  std::string text;
  bool is_number = false;
};
LogField Field(std::string key, std::string value);
LogField Field(std::string key, double value);

// Logs `message` with `fields` at `level` in the format InitLogging chose.
void LogEvent(spdlog::level::level_enum level, const std::string& message, const std::vector<LogField>& fields);

}  // namespace motionstyle::server
