#include "cli_support.h"

#include <cstdio>
#include <cstdlib>

namespace motionstyle::cli {

void Fail(const std::string& message) {
  std::fprintf(stderr, "error: %s\n", message.c_str());
  std::exit(1);
}

Model LoadModelOrExit(const std::string& path) {
  const std::string resolved = path.empty() ? DefaultModelPath() : path;
  auto model = LoadModel(resolved);
  if (!model.ok()) Fail(std::string(model.status().message()) + (path.empty() ? " (the default model; give --model FILE)" : ""));
  return *std::move(model);
}

Clip LoadClipOrExit(const std::string& path, Bvh* bvh_out) {
  auto bvh = ReadBvhFile(path);
  if (!bvh.ok()) Fail(std::string(bvh.status().message()));
  for (const std::string& warning : bvh->warnings) std::fprintf(stderr, "warning: %s\n", warning.c_str());
  auto clip = ClipFromBvh(*bvh);
  if (!clip.ok()) Fail(path + ": " + std::string(clip.status().message()));
  if (bvh_out != nullptr) *bvh_out = *std::move(bvh);
  return *std::move(clip);
}

void AddRigOptions(CLI::App* cmd, RigArgs* args) {
  cmd->add_option("--map", args->map_path, "Rig map: JSON of role -> joint name (roles the map leaves out come from the naming conventions)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--units", args->options.units, "Length unit of the file")
      ->check(CLI::IsMember({"auto", "cm", "m", "mm", "dm", "in"}))->capture_default_str();
  cmd->add_option("--up", args->options.up, "Up axis of the file")
      ->check(CLI::IsMember({"auto", "y", "z", "x", "-y", "-z", "-x"}))->capture_default_str();
}

RigOptions RigOptionsOrExit(const RigArgs& args) {
  RigOptions options = args.options;
  if (!args.map_path.empty()) {
    auto map = ReadRigMap(args.map_path);
    if (!map.ok()) Fail(std::string(map.status().message()));
    options.map = *std::move(map);
  }
  return options;
}

RigBinding BindRigOrExit(const Model& model, const Clip& clip, const std::string& path, const RigOptions& options) {
  auto binding = BindRig(model, clip, options);
  if (!binding.ok()) Fail(path + ": " + std::string(binding.status().message()));
  return *std::move(binding);
}

}  // namespace motionstyle::cli
