// A short training run on generated walks: the loss falls, runs repeat for a seed, a resumed
// run continues exactly, and a divergent run stops with a message.
#include "motionstyle/trainer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>

#include <filesystem>

#include "synthetic_model.h"

namespace motionstyle {
namespace {

// Generated walks, written as BVH files into a fresh folder and loaded as training data.
TrainingData GeneratedData() {
  // One folder per test: ctest runs the tests of this file in parallel processes.
  const auto folder = std::filesystem::temp_directory_path() /
                      ("motionstyle_trainer_test_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  std::vector<SyntheticWalk> walks;
  for (int i = 0; i < 12; ++i) {
    SyntheticWalk walk;
    walk.frames = 100 + 25 * i;
    walk.cadence = 1.5 + 0.1 * i;
    walk.turn_rate = 0.1 * (i - 6);
    walk.phase = i;
    walks.push_back(walk);
  }
  return testing::WriteAndLoadSyntheticWalks(folder.string(), walks, 0.25);
}

TrainOptions SmallRun(long steps) {
  TrainOptions o;
  o.shape.hidden = 32;
  o.shape.latent = 8;
  o.shape.kernel = 5;
  o.batch_size = 4;
  o.window = 60;
  o.steps = steps;
  o.learning_rate = 3e-3f;
  o.seed = 3;
  return o;
}

TEST(TrainerTest, LossFallsAndValidationErrorIsReported) {
  const TrainingData data = GeneratedData();
  ASSERT_FALSE(data.validation.empty());
  TrainOptions o = SmallRun(1);
  auto before = Train(data, o);
  ASSERT_TRUE(before.ok()) << before.status();
  o.steps = 400;
  auto after = Train(data, o);
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_LT(after->validation_mse, 0.3 * before->validation_mse);
  EXPECT_LT(after->validation_cm, before->validation_cm);
  EXPECT_GT(after->validation_cm, 0);
}

TEST(TrainerTest, ProgressShowsNoValueBeforeTheFirstValidation) {
  const TrainingData data = GeneratedData();
  TrainOptions o = SmallRun(20);
  std::ostringstream progress;
  o.progress = &progress;
  ASSERT_TRUE(Train(data, o).ok());
  EXPECT_EQ(progress.str().find("nan"), std::string::npos) << progress.str();
  EXPECT_NE(progress.str().find("val -"), std::string::npos) << progress.str();  // the first line, before validating
  EXPECT_NE(progress.str().find(" cm)"), std::string::npos) << progress.str();   // the last, after
}

TEST(TrainerTest, SameSeedSameModel) {
  const TrainingData data = GeneratedData();
  auto a = Train(data, SmallRun(30));
  auto b = Train(data, SmallRun(30));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->model.weights.w1, b->model.weights.w1);
  EXPECT_EQ(a->model.weights.b2, b->model.weights.b2);
}

TEST(TrainerTest, ResumeContinuesExactly) {
  const TrainingData data = GeneratedData();
  const std::string checkpoint =
      (std::filesystem::temp_directory_path() / "motionstyle_trainer_test.checkpoint").string();
  auto straight = Train(data, SmallRun(40));
  ASSERT_TRUE(straight.ok());

  TrainOptions first_half = SmallRun(40);
  first_half.checkpoint_path = checkpoint;
  first_half.stop_after = 20;
  auto partial = Train(data, first_half);
  ASSERT_TRUE(partial.ok()) << partial.status();
  EXPECT_EQ(partial->steps, 20);

  TrainOptions second_half = SmallRun(40);
  second_half.resume_from = checkpoint;
  auto rest = Train(data, second_half);
  ASSERT_TRUE(rest.ok()) << rest.status();
  EXPECT_EQ(rest->steps, 40);
  EXPECT_EQ(rest->model.weights.w1, straight->model.weights.w1);
  EXPECT_EQ(rest->model.weights.b1, straight->model.weights.b1);

  TrainOptions other_shape = SmallRun(40);
  other_shape.shape.hidden = 16;
  other_shape.resume_from = checkpoint;
  auto refused = Train(data, other_shape);
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(std::string(refused.status().message()), ::testing::HasSubstr("architecture differs"));
}

TEST(TrainerTest, StopsOnNaN) {
  const TrainingData data = GeneratedData();
  TrainOptions o = SmallRun(200);
  o.learning_rate = 1e9f;
  auto result = Train(data, o);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(result.status().message()), ::testing::HasSubstr("training diverged"));
}

}  // namespace
}  // namespace motionstyle
