#include "args.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

#include "absl/strings/str_cat.h"

namespace motionstyle::cli {
namespace {

// (Debian's abseil has its own string_view, so these stay on the standard library.)
std::string_view Trim(std::string_view s) {
  const char* space = " \t\r\n";
  const std::size_t first = s.find_first_not_of(space);
  if (first == std::string_view::npos) return {};
  return s.substr(first, s.find_last_not_of(space) - first + 1);
}

// The whole of `text` as a number.
bool ParseDouble(std::string_view text, double* value) {
  const std::string s(text);
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *value = std::strtod(s.c_str(), &end);
  return errno == 0 && end == s.c_str() + s.size();
}

}  // namespace

absl::StatusOr<double> ParseSeconds(std::string_view text) {
  std::string_view number = Trim(text);
  double scale = 1;
  if (number.size() > 2 && number.substr(number.size() - 2) == "ms") {
    number.remove_suffix(2);
    scale = 1e-3;
  } else if (!number.empty() && number.back() == 's') {
    number.remove_suffix(1);
  }
  double value = 0;
  if (!ParseDouble(number, &value) || !std::isfinite(value) || value < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("'", std::string(text), "' is not a duration (seconds: 2, 1.5s or 500ms, >= 0)"));
  }
  return value * scale;
}

std::vector<std::string> SplitList(std::string_view text) {
  std::vector<std::string> items;
  while (true) {
    const std::size_t comma = text.find(',');
    std::string_view item = Trim(text.substr(0, comma));
    if (!item.empty()) items.emplace_back(item);
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  return items;
}

absl::StatusOr<std::vector<double>> ParseWeights(std::string_view text, int expected) {
  std::vector<double> weights;
  double sum = 0;
  for (const std::string& item : SplitList(text)) {
    double w = 0;
    if (!ParseDouble(item, &w) || !std::isfinite(w) || w < 0) {
      return absl::InvalidArgumentError(absl::StrCat("weight '", item, "' is not a finite number >= 0"));
    }
    weights.push_back(w);
    sum += w;
  }
  if (expected > 0 && static_cast<int>(weights.size()) != expected) {
    return absl::InvalidArgumentError(
        absl::StrCat("expected ", expected, " weights (one per --style), got ", weights.size()));
  }
  if (weights.empty() || !(sum > 0)) return absl::InvalidArgumentError("weights must not all be 0");
  return weights;
}

bool LooksLikeTarget(std::string_view target) {
  for (std::string_view scheme : {"dns:", "unix:", "ipv4:", "ipv6:", "xds:"}) {
    if (target.substr(0, scheme.size()) == scheme) return target.size() > scheme.size();
  }
  const std::size_t colon = target.rfind(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 == target.size()) return false;
  const std::string_view port = target.substr(colon + 1);
  if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string_view::npos) return false;
  if (std::stoi(std::string(port)) > 65535) return false;
  const std::string_view host = target.substr(0, colon);
  if (host.front() == '[') return host.back() == ']' && host.size() > 2;
  return host.find(':') == std::string_view::npos;
}

}  // namespace motionstyle::cli
