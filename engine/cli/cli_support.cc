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
  auto clip = ClipFromBvh(*bvh);
  if (!clip.ok()) Fail(path + ": " + std::string(clip.status().message()));
  if (bvh_out != nullptr) *bvh_out = *std::move(bvh);
  return *std::move(clip);
}

}  // namespace motionstyle::cli
