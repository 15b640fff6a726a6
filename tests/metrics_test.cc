// Quality measures, gait reading and the pose strip, on motion the project makes itself.
#include "motionstyle/metrics.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "motionstyle/gait.h"
#include "motionstyle/pose_strip.h"
#include "motionstyle/synthetic_motion.h"

namespace motionstyle {
namespace {

FeatureLayout SyntheticLayout() {
  absl::StatusOr<FeatureLayout> layout = MakeFeatureLayout(SyntheticSkeleton(), 30);
  EXPECT_TRUE(layout.ok()) << layout.status();
  return *layout;
}

Clip Walk(double cadence, double frame_rate = 30, int frames = 300) {
  SyntheticWalk walk;
  walk.cadence = cadence;
  walk.frame_rate = frame_rate;
  walk.frames = frames;
  return MakeSyntheticWalk(walk);
}

// The rest pose with its root moving at `velocity` (units per frame): every joint moves
// the same, at constant velocity.
Clip SlidingRestClip(const Vec3& velocity, int frames = 60) {
  Clip clip = RestClip(SyntheticSkeleton(), frames, 30);
  for (int f = 0; f < frames; ++f) clip.translation(f, 0) += f * velocity;
  return clip;
}

int Count(const std::string& text, const std::string& what) {
  int count = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++count;
  return count;
}

TEST(GaitTest, CadenceOfSyntheticWalks) {
  const FeatureLayout layout = SyntheticLayout();
  for (double cadence : {1.4, 1.8, 2.4}) EXPECT_NEAR(Cadence(layout, Walk(cadence)), cadence, 0.05) << cadence;
}

TEST(GaitTest, CadenceOfStandingStillIsZero) {
  EXPECT_EQ(Cadence(SyntheticLayout(), RestClip(SyntheticSkeleton(), 300, 30)), 0);
}

TEST(GaitTest, FindFeetPicksTheSyntheticFeet) {
  const FeatureLayout layout = SyntheticLayout();
  const FootJoints feet = FindFeet(layout);
  ASSERT_TRUE(feet.ok());
  EXPECT_EQ(layout.skeleton.names[feet.left], "Foot_L");
  EXPECT_EQ(layout.skeleton.names[feet.right], "Foot_R");
}

TEST(MetricsTest, SyntheticWalkSkates) {
  // The synthetic walk swings its legs without matching them to the root's travel, so its
  // planted feet slide: measured 182-280 cm/s for cadences 1.4-2.4 at 110 cm/s. This pins
  // that down (a walk that really planted its feet would be near 0) rather than pretending.
  const FeatureLayout layout = SyntheticLayout();
  EXPECT_GT(FootSkating(layout, Walk(1.8)), 100);
}

TEST(MetricsTest, SkatingOfAFrozenSlideIsTheSlideSpeed) {
  // Frozen legs keep both feet at their floor height, so every frame is a contact frame.
  const Clip clip = SlidingRestClip(Vec3(3, 0, 4));  // 5 units per frame
  EXPECT_NEAR(FootSkating(SyntheticLayout(), clip), 5 * 30, 1e-9);
}

TEST(MetricsTest, SkatingIgnoresVerticalMotion) {
  EXPECT_NEAR(FootSkating(SyntheticLayout(), SlidingRestClip(Vec3(0, 0.01, 0))), 0, 1e-9);
}

TEST(MetricsTest, SkatingOfAStillClipIsZero) {
  EXPECT_EQ(FootSkating(SyntheticLayout(), RestClip(SyntheticSkeleton(), 1, 30)), 0);
}

TEST(MetricsTest, JerkIsZeroAtConstantVelocityAndPositiveForAWalk) {
  const FeatureLayout layout = SyntheticLayout();
  EXPECT_NEAR(MeanJointJerk(layout, SlidingRestClip(Vec3(3, 0, 4))), 0, 1e-6);
  EXPECT_GT(MeanJointJerk(layout, Walk(1.8)), 100);
  EXPECT_EQ(MeanJointJerk(layout, Walk(1.8, 30, 3)), 0);
}

TEST(MetricsTest, JerkOfACubicIsItsThirdDerivative) {
  // x(t) = t^3 has x''' = 6 everywhere, whatever the frame rate.
  Clip clip = RestClip(SyntheticSkeleton(), 20, 60);
  for (int f = 0; f < clip.num_frames; ++f) clip.translation(f, 0).x() += std::pow(f / 60.0, 3);
  EXPECT_NEAR(MeanJointJerk(SyntheticLayout(), clip), 6, 1e-6);
}

TEST(MetricsTest, BoneLengthErrorOfAClipAgainstItselfIsZero) {
  const Clip walk = Walk(1.8);
  EXPECT_NEAR(MaxBoneLengthError(walk, walk), 0, 1e-9);
}

TEST(MetricsTest, BoneLengthErrorIsTheStretch) {
  const Clip walk = Walk(1.8);
  Clip stretched = walk;
  const int shin = walk.skeleton.Find("LowerLeg_L");  // 42 long: stretched by 21
  for (int f = 0; f < walk.num_frames; ++f) stretched.translation(f, shin) *= 1.5;
  EXPECT_NEAR(MaxBoneLengthError(stretched, walk), 21, 1e-9);
  Clip longer_reference = walk;
  longer_reference.skeleton.offsets[shin] *= 1.5;
  EXPECT_NEAR(MaxBoneLengthError(walk, longer_reference), 21, 1e-9);
}

TEST(MetricsTest, BoneLengthErrorSkipsTheLinksAboveThePelvis) {
  // A static "joint_Root" above the hips, as the bandai files have: the hips' translation
  // is the walk, not a bone.
  Skeleton skeleton;
  skeleton.names = {"joint_Root", "Hips", "Leg_L", "Leg_R"};
  skeleton.parents = {-1, 0, 1, 1};
  skeleton.offsets = {Vec3::Zero(), Vec3(0, 90, 0), Vec3(10, -45, 0), Vec3(-10, -45, 0)};
  skeleton.has_end_site = {false, false, true, true};
  skeleton.end_sites = {Vec3::Zero(), Vec3::Zero(), Vec3(0, -40, 0), Vec3(0, -40, 0)};
  const Clip rest = RestClip(skeleton, 10, 30);
  Clip walking = rest;
  for (int f = 0; f < walking.num_frames; ++f) walking.translation(f, 1) += Vec3(0, 0, 10.0 * f);
  EXPECT_EQ(FindTrajectoryJoint(skeleton), 1);
  EXPECT_NEAR(MaxBoneLengthError(walking, rest), 0, 1e-9);
}

TEST(MetricsTest, AllFiniteFindsOneNaN) {
  const Clip walk = Walk(1.8);
  EXPECT_TRUE(AllFinite(walk));
  Clip bad_rotation = walk;
  bad_rotation.rotation(17, 5).y() = std::nan("");
  EXPECT_FALSE(AllFinite(bad_rotation));
  Clip bad_translation = walk;
  bad_translation.translation(3, 0).z() = INFINITY;
  EXPECT_FALSE(AllFinite(bad_translation));
}

TEST(MetricsTest, MeasureQualityFillsEveryField) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip walk = Walk(1.8);
  const QualityReport report = MeasureQuality(layout, walk, walk);
  EXPECT_DOUBLE_EQ(report.cadence, Cadence(layout, walk));
  EXPECT_DOUBLE_EQ(report.skating, FootSkating(layout, walk));
  EXPECT_DOUBLE_EQ(report.jerk, MeanJointJerk(layout, walk));
  EXPECT_DOUBLE_EQ(report.bone_length_error, MaxBoneLengthError(walk, walk));
  EXPECT_TRUE(report.finite);
}

TEST(PoseStripTest, DrawsEveryBoneOfEverySampledPose) {
  PoseStripOptions options;
  options.every = 10;
  options.max_frames = 100;  // frames 0, 10, ..., 90: 10 poses
  const std::vector<PoseStripRow> rows = {{"slow", Walk(1.4)}, {"fast & <odd>", Walk(2.4)}};
  const std::string svg = RenderPoseStripSvg(rows, options);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
  EXPECT_NE(svg.find("viewBox="), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_EQ(Count(svg, "<text class=\"label\""), 2);
  EXPECT_NE(svg.find("fast &amp; &lt;odd&gt;"), std::string::npos);
  const int bones = SyntheticSkeleton().num_joints() - 1;  // every joint below the root hips
  EXPECT_EQ(Count(svg, "<line "), 2 * 10 * bones);
  EXPECT_EQ(Count(svg, "<text class=\"time\""), 2 * 10);
  EXPECT_EQ(svg.find("nan"), std::string::npos);
}

TEST(PoseStripTest, SamplesOtherFrameRatesByTime) {
  PoseStripOptions options;
  options.every = 10;
  options.max_frames = 30;  // 0, 1/3 s, 2/3 s
  const std::string svg = RenderPoseStripSvg({{"30 fps", Walk(1.8)}, {"60 fps", Walk(1.8, 60, 600)}}, options);
  EXPECT_NE(svg.find(">f10 0.33s<"), std::string::npos);
  EXPECT_NE(svg.find(">f20 0.33s<"), std::string::npos);
  EXPECT_NE(svg.find(">f40 0.67s<"), std::string::npos);
}

TEST(PoseStripTest, AShortClipDrawsFewerPoses) {
  PoseStripOptions options;
  options.every = 10;
  options.max_frames = 100;
  const std::string svg = RenderPoseStripSvg({{"long", Walk(1.8)}, {"short", Walk(1.8, 30, 25)}}, options);
  const int bones = SyntheticSkeleton().num_joints() - 1;
  EXPECT_EQ(Count(svg, "<line "), (10 + 3) * bones);  // the short clip has frames 0, 10, 20
}

}  // namespace
}  // namespace motionstyle
