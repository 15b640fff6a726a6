// The --map, --units and --up flags of every command line that reads a user's rig
// (motionstyle's subcommands and motionstyle-client's): one wording, one set of choices.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "absl/status/statusor.h"
#include "motionstyle/rig.h"

namespace motionstyle::cli {

struct RigArgs {
  std::string map_path;  // --map: a rig map file, read by ReadRigOptions
  RigOptions options;    // --units, --up
};

// --map, --units and --up on `cmd`, filling `args`. CLI11 rejects a missing map file and a
// unit or axis outside the engine's choices before the command runs.
void AddRigOptions(CLI::App* cmd, RigArgs* args);

// The options with the map file read into options.map (ReadRigMap's errors: the file and
// the key).
absl::StatusOr<RigOptions> ReadRigOptions(const RigArgs& args);

}  // namespace motionstyle::cli
