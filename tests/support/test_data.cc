#include "test_data.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include <gtest/gtest.h>

namespace motionstyle::testing {

std::string DataDir() {
  const char* env = std::getenv("MOTIONSTYLE_DATA");
  if (env != nullptr && *env != '\0') return env;
  return MOTIONSTYLE_SOURCE_DIR "/../shared/data";
}

bool HaveRealData() {
  std::error_code ec;
  return std::filesystem::is_directory(DataDir() + "/bandai/dataset-1", ec) &&
         std::filesystem::is_directory(DataDir() + "/bandai/dataset-2", ec);
}

namespace {
std::vector<std::string> BvhFilesIn(const std::string& folder) {
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    if (entry.path().extension() == ".bvh") files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}
}  // namespace

std::vector<std::string> RealBvhFiles(const std::string& subfolder) { return BvhFilesIn(DataDir() + "/bandai/" + subfolder); }

std::vector<std::string> RealTakes(const std::string& subfolder, const std::string& prefix) {
  std::vector<std::string> takes;
  for (const std::string& path : RealBvhFiles(subfolder)) {
    const std::string name = std::filesystem::path(path).stem().string();
    if (name.rfind(prefix, 0) != 0) continue;
    if (std::atoi(name.substr(name.rfind('_') + 1).c_str()) % 5 == 0) continue;
    takes.push_back(path);
  }
  return takes;
}

std::vector<std::string> RigBvhFiles() { return BvhFilesIn(DataDir() + "/rigs"); }

const Model& BundledModel() {
  static const Model model = [] {
    auto loaded = LoadModel(DefaultModelPath());
    if (!loaded.ok()) throw std::runtime_error(std::string(loaded.status().message()));
    return *std::move(loaded);
  }();
  return model;
}

std::string ExamplePath(const std::string& name) { return MOTIONSTYLE_SOURCE_DIR "/examples/" + name; }
Clip ExampleClip(const std::string& name) { return ReadTestClip(ExamplePath(name)); }

Clip ReadTestClip(const std::string& path) {
  auto bvh = ReadBvhFile(path);
  EXPECT_TRUE(bvh.ok()) << bvh.status();
  if (!bvh.ok()) return {};
  auto clip = ClipFromBvh(*bvh);
  EXPECT_TRUE(clip.ok()) << clip.status();
  return clip.ok() ? *std::move(clip) : Clip{};
}

}  // namespace motionstyle::testing
