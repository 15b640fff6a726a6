// What the subcommands share: loading the model and clips with errors a person can act on.
#pragma once

#include <string>

#include "motionstyle/clip.h"
#include "motionstyle/model.h"

namespace motionstyle::cli {

// The model at `path`, or the default one when `path` is empty. Exits(1) with the error.
Model LoadModelOrExit(const std::string& path);

// The clip in the BVH file at `path`, with the parsed file (for its channel layout).
// Exits(1) with the error.
Clip LoadClipOrExit(const std::string& path, Bvh* bvh = nullptr);

// Prints "error: <message>" to stderr and exits(1).
[[noreturn]] void Fail(const std::string& message);

}  // namespace motionstyle::cli
