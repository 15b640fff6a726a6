// The bundled default model: it loads, describes the bandai skeleton, and reconstructs
// held-out real clips it never trained on (the last check needs MOTIONSTYLE_DATA).
#include <gtest/gtest.h>

#include <filesystem>

#include "motionstyle/bvh.h"
#include "motionstyle/metrics.h"
#include "motionstyle/model.h"
#include "motionstyle/motion_codec.h"
#include "motionstyle/training_data.h"
#include "test_data.h"

namespace motionstyle {
namespace {

TEST(DefaultModelTest, LoadsWithItsSkeletonAndProvenance) {
  auto model = LoadModel(DefaultModelPath());
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->layout.skeleton.num_joints(), 22);
  EXPECT_EQ(model->layout.skeleton.names[model->layout.trajectory_joint], "Hips");
  EXPECT_EQ(model->layout.pose_dim(), 63);
  EXPECT_EQ(model->weights.shape().hidden, 256);
  EXPECT_EQ(model->weights.shape().latent, 32);
  EXPECT_EQ(model->weights.shape().kernel, 15);
  EXPECT_NEAR(model->layout.frame_rate, 30, 1e-3);  // the files say Frame Time: 0.0333333
  EXPECT_TRUE(model->provenance.count("command"));
  EXPECT_TRUE(model->provenance.count("validation_error_cm"));
}

TEST(DefaultModelRealDataTest, ReconstructsHeldOutWalksWithinTwoCentimetres) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  auto model = LoadModel(DefaultModelPath());
  ASSERT_TRUE(model.ok()) << model.status();
  const double fraction = std::stod(model->provenance.at("validation_fraction"));
  int checked = 0;
  for (const std::string& file : testing::RealBvhFiles("dataset-2")) {
    if (!IsValidationFile(std::filesystem::path(file).filename().string(), fraction)) continue;
    if (file.find("_walk_") == std::string::npos) continue;
    auto clip = ClipFromBvh(*ReadBvhFile(file));
    ASSERT_TRUE(clip.ok());
    auto out = ReconstructClip(*model, *clip);
    ASSERT_TRUE(out.ok()) << out.status();
    EXPECT_LT(MeanJointPositionError(model->layout, *clip, *out), 2.0) << file;
    if (++checked == 5) break;
  }
  EXPECT_GT(checked, 0) << "no held-out dataset-2 walk found";
}

}  // namespace
}  // namespace motionstyle
