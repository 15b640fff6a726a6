#include "test_data.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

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

std::vector<std::string> RigBvhFiles() { return BvhFilesIn(DataDir() + "/rigs"); }

}  // namespace motionstyle::testing
