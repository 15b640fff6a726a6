// What the subcommands share: loading the model and clips with errors a person can act on.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "motionstyle/clip.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/rig.h"
#include "motionstyle/model.h"
#include "rig_flags.h"

namespace motionstyle::cli {

// The model at `path`, or the default one when `path` is empty. Exits(1) with the error.
Model LoadModelOrExit(const std::string& path);

// The clip in the BVH file at `path`, with the parsed file (for its channel layout).
// Exits(1) with the error.
Clip LoadClipOrExit(const std::string& path, Bvh* bvh = nullptr);

// The options of AddRigOptions's flags (rig_flags.h) with the map file read. Exits(1) with
// the error.
RigOptions RigOptionsOrExit(const RigArgs& args);

// The binding of the clip at `path` (loaded as LoadClipOrExit) to the model. Exits(1) with
// the error, naming the file.
RigBinding BindRigOrExit(const Model& model, const Clip& clip, const std::string& path, const RigOptions& options);

// Prints "error: <message>" to stderr and exits(1).
[[noreturn]] void Fail(const std::string& message);

}  // namespace motionstyle::cli
