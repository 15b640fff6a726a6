// Where tests find the real motion capture, and how they skip without it.
#pragma once

#include <string>
#include <vector>

#include "motionstyle/clip.h"
#include "motionstyle/model.h"

namespace motionstyle::testing {

// The data folder: $MOTIONSTYLE_DATA, or ../shared/data beside the checkout.
std::string DataDir();

// True when DataDir() holds the bandai folders.
bool HaveRealData();

// Every *.bvh file below DataDir()/bandai/<subfolder>, sorted by name.
std::vector<std::string> RealBvhFiles(const std::string& subfolder);

// RealBvhFiles(subfolder) whose names start with `prefix` ("dataset-2_walk_elderly_"),
// without held-out takes: take ids that are multiples of 5 are kept out of the data for
// independent evaluation, and never looked for.
std::vector<std::string> RealTakes(const std::string& subfolder, const std::string& prefix);

// The bundled default model, loaded once per process; throws when it cannot be read.
const Model& BundledModel();

// The clip in the BVH file at `path`, or an empty clip and a test failure naming the error.
Clip ReadTestClip(const std::string& path);

// The bundled demo clip examples/`name` (on the model's skeleton; in every checkout), and
// its file's path.
Clip ExampleClip(const std::string& name);
std::string ExamplePath(const std::string& name);

// Every *.bvh file in DataDir()/rigs (other tools' skeletons), sorted by name.
std::vector<std::string> RigBvhFiles();

}  // namespace motionstyle::testing

// Skips the current test, with a message that says how to run it, when the data is absent.
#define MOTIONSTYLE_REQUIRE_REAL_DATA()                                                  \
  do {                                                                                   \
    if (!::motionstyle::testing::HaveRealData())                                         \
      GTEST_SKIP() << "real motion capture not found at '"                               \
                   << ::motionstyle::testing::DataDir()                                  \
                   << "': set MOTIONSTYLE_DATA to the shared data folder to run this test"; \
  } while (0)
