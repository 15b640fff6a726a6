// The gesture term (arm_reach.h, ConverterOptions::keep_gestures): where the hands are, how
// far a source hand is from every hand of a style clip, moving an arm toward the source's, and
// what the converter does with it: a raised, waving hand survives a walking style, a walk
// against a walking style is hardly touched, the stream is still the offline result, and
// style banks carry the hands (and old bank files without them still load). On the bundled
// model and demo clips: these run in every checkout.
#include "motionstyle/arm_reach.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "example_styles.h"
#include "motionstyle/features.h"
#include "motionstyle/rotation.h"
#include "motionstyle/style_bank.h"
#include "motionstyle/stylizer.h"
#include "streamed.h"
#include "test_data.h"

namespace motionstyle {
namespace {

ArmReachRows ReachOf(const Model& model, const Clip& clip) {
  const ArmChains arms = *FindArmChains(model);
  return ArmReachOf(model.layout, arms, ToFeatures(model.layout, clip)->pose);
}

// The highest either hand gets over the clip, in arm lengths above its shoulder.
float HighestHand(const ArmReachRows& reach) { return std::max(reach.col(1).maxCoeff(), reach.col(4).maxCoeff()); }

TEST(ArmReach, WalkingHandsHangAndAWaveRaisesOne) {
  const Model& model = testing::BundledModel();
  const ArmReachRows walk = ReachOf(model, testing::ExampleClip("dataset-2_walk_normal_001.bvh"));
  const ArmReachRows bye = ReachOf(model, testing::ExampleClip("dataset-1_bye_active_001.bvh"));
  // In arm lengths: a walk's hands swing below the shoulder, never far from straight down.
  EXPECT_LT(HighestHand(walk), -0.6f);
  for (int a = 0; a < 2; ++a)
    EXPECT_LE(walk.middleCols<3>(3 * a).rowwise().squaredNorm().maxCoeff(), 1.0f + 1e-4f);  // no longer than the arm
  // Waving goodbye: a hand up beside the head.
  EXPECT_GT(HighestHand(bye), 0.3f);
}

TEST(ArmReach, GestureWeightIsASmoothStepOfTheNearestStyleHand) {
  ArmReachRows style(2, kArmReachValues);
  style << 0, -1, 0, 0, -1, 0,  //
      0.2f, -0.9f, 0.1f, 0, -0.5f, 0;
  ArmReachRow hand;
  hand << 0, -0.95f, 0, 0, 1, 0;
  EXPECT_EQ(GestureWeight(style, hand, 0, 0.4, 0.75), 0.0f);  // 0.05 from the first frame's
  EXPECT_EQ(GestureWeight(style, hand, 1, 0.4, 0.75), 1.0f);  // 1.5 from the nearest
  float previous = 0;
  for (float y = -0.5f; y <= 0.5f; y += 0.05f) {  // the right hand rising past the style's
    hand[4] = y;
    const float w = GestureWeight(style, hand, 1, 0.4, 0.75);
    EXPECT_GE(w, previous);
    EXPECT_GE(w, 0.0f);
    EXPECT_LE(w, 1.0f);
    previous = w;
  }
  EXPECT_EQ(GestureWeight(ArmReachRows(0, kArmReachValues), hand, 1, 0.4, 0.75), 0.0f);  // no hands known
}

// The rotation of rotating row r in the body's frame: the product from the root down.
Quat BodyRotation(const FeatureLayout& layout, const Eigen::RowVectorXf& pose, int joint) {
  Quat q = Quat::Identity();
  for (int j = joint; j >= 0; j = layout.skeleton.parents[j]) {
    const auto it = std::find(layout.rotating_joints.begin(), layout.rotating_joints.end(), j);
    if (it == layout.rotating_joints.end()) continue;
    const int r = static_cast<int>(it - layout.rotating_joints.begin());
    q = layout.reference[r] * QuatFromExpMap(pose.segment<3>(3 * r).transpose().cast<double>()) * q;
  }
  return q;
}

TEST(ArmReach, AMovedArmKeepsTheSourcesOrientationOverAnotherSpine) {
  const Model& model = testing::BundledModel();
  const FeatureLayout& layout = model.layout;
  const ArmChains arms = *FindArmChains(model);
  const Features bye = *ToFeatures(layout, testing::ExampleClip("dataset-1_bye_active_001.bvh"));
  const Features walk = *ToFeatures(layout, testing::ExampleClip("dataset-2_walk_elderly_009.bvh"));
  const Eigen::RowVectorXf own = bye.pose.row(60), styled = walk.pose.row(40);
  for (int a = 0; a < 2; ++a) {
    const ArmChains::Arm& arm = arms.arms[a];
    Eigen::RowVectorXf unmoved = styled;
    MoveArmToward(layout, arms, a, 0, own, &unmoved);
    EXPECT_EQ((unmoved - styled).cwiseAbs().maxCoeff(), 0.0f);
    Eigen::RowVectorXf moved = styled;
    MoveArmToward(layout, arms, a, 1, own, &moved);
    // Every joint of the arm points as in the source, in the body's frame, on the style's spine.
    for (int j : arm.joints) {
      const Quat got = BodyRotation(layout, moved, j), want = BodyRotation(layout, own, j);
      EXPECT_LT(got.angularDistance(want), 1e-4) << layout.skeleton.names[j];
    }
    // Nothing but the arm moved.
    for (std::size_t r = 0; r < layout.rotating_joints.size(); ++r)
      if (std::find(arm.rotating.begin(), arm.rotating.end(), static_cast<int>(r)) == arm.rotating.end()) {
        EXPECT_EQ((moved.segment<3>(3 * r) - styled.segment<3>(3 * r)).cwiseAbs().maxCoeff(), 0.0f);
      }
  }
}

struct Gestures : testing::ExampleStyles {
  Clip Stylized(const Clip& source, const StyleBank& bank, bool keep_gestures, bool keep_standing = true) const {
    StylizeOptions options;
    options.keep_gestures = keep_gestures;
    options.keep_standing = keep_standing;
    return StylizedWith(source, bank, options);
  }
};

TEST_F(Gestures, ARaisedHandSurvivesAWalkingStyle) {
  const float source = HighestHand(ReachOf(model, bye));
  for (const StyleBank* bank : {&active, &elderly}) {
    const float kept = HighestHand(ReachOf(model, Stylized(bye, *bank, true)));
    const float lost = HighestHand(ReachOf(model, Stylized(bye, *bank, false)));
    std::printf("highest hand (arm lengths above the shoulder): source %.2f, with the gesture term %.2f, without %.2f\n",
                source, kept, lost);
    EXPECT_NEAR(kept, source, 0.1f);
    EXPECT_LT(lost, source - 0.3f);  // the style's walking arms replace the wave without it
  }
}

TEST_F(Gestures, AWalkAgainstAWalkingStyleIsHardlyTouched) {
  for (const StyleBank* bank : {&active, &elderly}) {
    // The gesture term alone (the standing term touches the walk's standing start: standing_test).
    const Clip on = Stylized(walk, *bank, true, false), off = Stylized(walk, *bank, false, false);
    ASSERT_EQ(on.num_frames, off.num_frames);
    const std::vector<Vec3> a = WorldPositions(on), b = WorldPositions(off);
    double sum = 0, worst = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      sum += (a[i] - b[i]).norm();
      worst = std::max(worst, (a[i] - b[i]).norm());
    }
    std::printf("walk with and without the gesture term: mean %.4f cm, largest %.4f cm\n", sum / a.size(), worst);
    EXPECT_LT(sum / a.size(), 0.05);
  }
}

TEST_F(Gestures, AGestureStreamIsTheOfflineResult) {
  testing::ExpectStreamIsOffline(model, bye, {WeightedStyle(&active)});
}

TEST_F(Gestures, BadDistancesAreRefused) {
  StylizeOptions options;
  options.gesture_near = 0.8;
  options.gesture_far = 0.5;
  const auto out = Stylize(model, bye, {WeightedStyle(&active)}, options);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(out.status().message().find("gesture distances"), std::string::npos) << out.status();
}

TEST_F(Gestures, BanksCarryTheHandsAndOldBankFilesStillLoad) {
  ASSERT_EQ(active.arm_reach.rows(), 2 * active.clip_frames);
  TensorFile file = StyleBankToTensorFile(active);
  const StyleBank loaded = *StyleBankFromTensorFile(file, "bank");
  EXPECT_EQ(loaded.arm_reach, active.arm_reach);
  file.tensors.erase("arm_reach");  // as written before the gesture term
  const auto old = StyleBankFromTensorFile(file, "old bank");
  ASSERT_TRUE(old.ok()) << old.status();
  EXPECT_EQ(old->arm_reach.rows(), 0);
  // Without hands to compare with, the converter keeps no gesture against that style.
  StylizeOptions options;
  options.keep_standing = false;  // the gesture term alone
  const Clip with_old = Stylize(model, bye, {WeightedStyle(&*old)}, options)->clip;
  options.keep_gestures = false;
  const Clip without = Stylize(model, bye, {WeightedStyle(&active)}, options)->clip;
  EXPECT_EQ(with_old.rotations.size(), without.rotations.size());
  for (std::size_t i = 0; i < with_old.rotations.size(); ++i)
    ASSERT_LT(with_old.rotations[i].angularDistance(without.rotations[i]), 1e-9) << i;
}

}  // namespace
}  // namespace motionstyle
