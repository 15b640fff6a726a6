#include "logging.h"

#include <atomic>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "nlohmann/json.hpp"

namespace motionstyle::server {
namespace {

std::atomic<LogFormat> g_format{LogFormat::kText};

}  // namespace

void InitLogging(LogFormat format) {
  g_format = format;
  if (format == LogFormat::kJson) {
    // Events through LogEvent are whole JSON objects; other lines are wrapped as "msg".
    spdlog::set_pattern("%v");
  } else {
    spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  }
}

LogField Field(std::string key, std::string value) { return {std::move(key), std::move(value), false}; }
LogField Field(std::string key, double value) {
  // Whole numbers (counts, bytes) in full; measurements to 6 significant digits.
  const bool whole = value == std::floor(value) && std::abs(value) < 9e15;
  return {std::move(key), whole ? absl::StrFormat("%.0f", value) : absl::StrFormat("%.6g", value), true};
}

void LogEvent(spdlog::level::level_enum level, const std::string& message, const std::vector<LogField>& fields) {
  if (!spdlog::should_log(level)) return;
  if (g_format == LogFormat::kJson) {
    nlohmann::json line;
    line["time"] = absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", absl::Now(), absl::UTCTimeZone());
    line["level"] = spdlog::level::to_string_view(level).data();
    line["msg"] = message;
    for (const LogField& f : fields) {
      if (f.is_number) {
        // Counts print as integers, not 64.0.
        if (f.text.find_first_of(".en") == std::string::npos)
          line[f.key] = std::stoll(f.text);
        else
          line[f.key] = std::stod(f.text);
      }
      else
        line[f.key] = f.text;
    }
    spdlog::log(level, "{}", line.dump());
    return;
  }
  std::string text = message;
  for (const LogField& f : fields) absl::StrAppend(&text, " ", f.key, "=", f.text);
  spdlog::log(level, "{}", text);
}

}  // namespace motionstyle::server
