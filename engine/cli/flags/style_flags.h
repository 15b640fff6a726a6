// The per-style flags of every command line that takes several --style (motionstyle
// stylize, motionstyle-client stylize and blend): --stance, and the one-per-style rule it shares
// with --parts and --weights. One wording, one set of choices.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionstyle/stylizer.h"

namespace motionstyle::cli {

// --stance on `cmd`, filling `stances`: one per --style, in order, each any, stepping or
// standing (CLI11 rejects another word before the command runs).
void AddStanceOption(CLI::App* cmd, std::vector<std::string>* stances);

// A per-style flag given `given` times for `styles` styles: none or one per style, else
// INVALID_ARGUMENT ("--parts: expected 2 (one per --style, in order), got 3").
absl::Status CheckOnePerStyle(const std::string& flag, std::size_t given, std::size_t styles);

// The styles' stances from --stance: kAny for each when none is given; CheckOnePerStyle's
// and ParseStance's errors otherwise.
absl::StatusOr<std::vector<Stance>> ParseStances(const std::vector<std::string>& names, std::size_t styles);

}  // namespace motionstyle::cli
