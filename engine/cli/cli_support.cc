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

RigOptions RigOptionsOrExit(const RigArgs& args) {
  auto options = ReadRigOptions(args);
  if (!options.ok()) Fail(std::string(options.status().message()));
  return *std::move(options);
}

RigBinding BindRigOrExit(const Model& model, const Clip& clip, const std::string& path, const RigOptions& options) {
  auto binding = BindRig(model, clip, options);
  if (!binding.ok()) Fail(path + ": " + std::string(binding.status().message()));
  return *std::move(binding);
}

}  // namespace motionstyle::cli
