// Parsing helpers for motionstyle-client's arguments, kept apart from main.cc so they are
// unit-tested (tests/client_test.cc).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace motionstyle::cli {

// Seconds from "2", "2s", "1.5s" or "500ms"; non-negative and finite. INVALID_ARGUMENT
// naming the text otherwise.
absl::StatusOr<double> ParseSeconds(std::string_view text);

// Comma-separated items, spaces around them trimmed, empty items dropped: "a, b,,c" -> a b c.
std::vector<std::string> SplitList(std::string_view text);

// Blend weights "0.7,0.3": every weight finite and >= 0, at least one > 0, and exactly
// `expected` of them when expected > 0 ("expected 2 weights, got 3").
absl::StatusOr<std::vector<double>> ParseWeights(std::string_view text, int expected = 0);

// True when `target` looks like HOST:PORT, [IPv6]:PORT or a gRPC URI (dns:, unix:, ipv4:...).
bool LooksLikeTarget(std::string_view target);

}  // namespace motionstyle::cli
