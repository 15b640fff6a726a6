#include "rig_flags.h"

namespace motionstyle::cli {

void AddRigOptions(CLI::App* cmd, RigArgs* args) {
  cmd->add_option("--map", args->map_path, "Rig map: JSON of role -> joint name (roles the map leaves out come from the naming conventions)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--units", args->options.units, "Length unit of the file")
      ->check(CLI::IsMember({"auto", "cm", "m", "mm", "dm", "in"}))->capture_default_str();
  cmd->add_option("--up", args->options.up, "Up axis of the file")
      ->check(CLI::IsMember({"auto", "y", "z", "x", "-y", "-z", "-x"}))->capture_default_str();
}

absl::StatusOr<RigOptions> ReadRigOptions(const RigArgs& args) {
  RigOptions options = args.options;
  if (args.map_path.empty()) return options;
  auto map = ReadRigMap(args.map_path);
  if (!map.ok()) return map.status();
  options.map = *std::move(map);
  return options;
}

}  // namespace motionstyle::cli
