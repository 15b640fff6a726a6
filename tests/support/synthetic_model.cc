#include "synthetic_model.h"

#include <filesystem>
#include <stdexcept>

#include <unistd.h>

#include "motionstyle/clip.h"
#include "motionstyle/trainer.h"

namespace motionstyle::testing {

Bvh SyntheticBvhLayout() {
  const Skeleton s = SyntheticSkeleton();
  std::vector<bool> positioned(s.num_joints(), false);
  positioned[0] = true;
  return ZxyBvhLayout(s, positioned, 30);
}

TrainingData WriteAndLoadSyntheticWalks(const std::string& folder, const std::vector<SyntheticWalk>& walks,
                                        double validation_fraction) {
  std::filesystem::remove_all(folder);
  std::filesystem::create_directories(folder);
  const Bvh layout = SyntheticBvhLayout();
  for (std::size_t i = 0; i < walks.size(); ++i) {
    auto bvh = BvhFromClip(MakeSyntheticWalk(walks[i]), layout);
    if (!bvh.ok()) throw std::runtime_error(std::string(bvh.status().message()));
    const auto status = WriteBvhFile(*bvh, folder + "/walk_" + std::to_string(i) + ".bvh");
    if (!status.ok()) throw std::runtime_error(std::string(status.message()));
  }
  auto data = LoadTrainingData({folder}, validation_fraction, [](const std::string&) {});
  if (!data.ok()) throw std::runtime_error(std::string(data.status().message()));
  return *std::move(data);
}

namespace {

Model TrainSyntheticModel() {
  std::vector<SyntheticWalk> walks;
  for (int i = 0; i < 13; ++i) {
    SyntheticWalk walk;
    walk.frames = 240;
    walk.cadence = 1.3 + 0.1 * i;
    walk.speed = 80 + 5 * i;
    walk.turn_rate = 0.08 * (i % 5 - 2);
    walk.arm_swing = 0.3 + 0.03 * i;
    walk.phase = i;
    walks.push_back(walk);
  }
  // One folder per process: ctest runs test programs in parallel.
  const std::string folder = (std::filesystem::temp_directory_path() /
                              ("motionstyle_synthetic_model_" + std::to_string(getpid()))).string();
  const TrainingData data = WriteAndLoadSyntheticWalks(folder, walks, 0.1);
  std::filesystem::remove_all(folder);
  TrainOptions options;
  options.shape.hidden = 64;
  options.shape.latent = 16;
  options.batch_size = 8;
  options.window = 120;
  options.steps = 400;
  options.learning_rate = 3e-3f;
  auto result = Train(data, options);
  if (!result.ok()) throw std::runtime_error(std::string(result.status().message()));
  return result->model;
}

}  // namespace

const Model& SyntheticModel() {
  // ctest runs every test in a process of its own, and training takes seconds (minutes under
  // the sanitizers), so the first process saves the model in the build tree and the rest load
  // it. Saving is atomic, so processes that train at the same time cannot leave a torn file.
  static const Model model = [] {
    const std::string cache = std::string(MOTIONSTYLE_TEST_CACHE_DIR) + "/synthetic_test_model_v1.safetensors";
    if (auto cached = LoadModel(cache); cached.ok()) return *std::move(cached);
    const Model trained = TrainSyntheticModel();
    if (SaveModel(trained, cache).ok())
      if (auto cached = LoadModel(cache); cached.ok()) return *std::move(cached);
    Model m = trained;
    m.id = "synthetic-test-model";
    return m;
  }();
  return model;
}

}  // namespace motionstyle::testing
