// Clip <-> features on generated walks: the inverse rebuilds the clip, headings and
// trajectories mean what they say, and mismatches are reported by joint.
#include "motionstyle/features.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "motionstyle/synthetic_motion.h"

namespace motionstyle {
namespace {

FeatureLayout Layout() {
  auto layout = MakeFeatureLayout(SyntheticSkeleton(), 30);
  EXPECT_TRUE(layout.ok()) << layout.status();
  return *layout;
}

// Compares world positions of joints `first_joint` and after.
void ExpectSamePositions(const Clip& a, const Clip& b, double tolerance, int first_joint = 0) {
  const auto pa = WorldPositions(a), pb = WorldPositions(b);
  ASSERT_EQ(pa.size(), pb.size());
  const int joints = a.num_joints();
  double worst = 0;
  for (std::size_t i = 0; i < pa.size(); ++i)
    if (static_cast<int>(i % joints) >= first_joint) worst = std::max(worst, (pa[i] - pb[i]).norm());
  EXPECT_LT(worst, tolerance);
}

TEST(FeatureLayoutTest, FindsTrajectoryJointMirrorPairsAndLateralAxis) {
  const FeatureLayout layout = Layout();
  EXPECT_EQ(layout.skeleton.names[layout.trajectory_joint], "Hips");
  EXPECT_EQ(layout.pose_dim(), 3 * layout.skeleton.num_joints());
  const Skeleton& s = layout.skeleton;
  EXPECT_EQ(layout.mirror_partner[s.Find("Hand_L")], s.Find("Hand_R"));
  EXPECT_EQ(layout.mirror_partner[s.Find("Spine")], s.Find("Spine"));
  EXPECT_NEAR((layout.lateral_axis - Vec3::UnitX()).norm(), 0, 1e-12);  // left leg is at +X
}

TEST(FeatureLayoutTest, FoldsStaticRootAboveThePelvis) {
  Skeleton s = SyntheticSkeleton();
  // Put a "joint_Root" above the hips, as some exporters do.
  s.names.insert(s.names.begin(), "joint_Root");
  for (int& p : s.parents) p += 1;
  s.parents.insert(s.parents.begin(), -1);
  s.offsets.insert(s.offsets.begin(), Vec3(1, 2, 3));
  s.has_end_site.insert(s.has_end_site.begin(), false);
  s.end_sites.insert(s.end_sites.begin(), Vec3::Zero());
  auto layout = MakeFeatureLayout(s, 30);
  ASSERT_TRUE(layout.ok());
  EXPECT_EQ(layout->trajectory_joint, 1);
  EXPECT_EQ(layout->pose_dim(), 3 * (s.num_joints() - 1));

  Clip clip = RestClip(s, 3, 30);
  for (int f = 0; f < 3; ++f) {
    clip.rotation(f, 0) = QuatFromAxisAngle(Vec3::UnitY(), 0.3 * f);
    clip.translation(f, 0) = Vec3(10.0 * f, 0, 5);
  }
  const Clip folded = FoldTrajectoryAncestors(*layout, clip);
  ExpectSamePositions(clip, folded, 1e-9, /*first_joint=*/1);  // joint_Root itself now rests
  EXPECT_TRUE(folded.rotation(2, 0).isApprox(Quat::Identity()));
}

TEST(FeaturesTest, InverseRebuildsTheClip) {
  SyntheticWalk walk;
  walk.turn_rate = 0.4;
  walk.frames = 200;
  const Clip clip = MakeSyntheticWalk(walk);
  FeatureLayout layout = Layout();
  FitReference({&clip}, &layout);
  auto features = ToFeatures(layout, clip);
  ASSERT_TRUE(features.ok()) << features.status();
  EXPECT_EQ(features->pose.rows(), 200);
  EXPECT_EQ(features->pose.cols(), layout.pose_dim());
  ExpectSamePositions(clip, ToClip(layout, *features), 1e-3);  // float exp-maps: ~1e-5 cm
}

TEST(FeaturesTest, TrajectoryChannelsMeasureSpeedTurnAndHeight) {
  SyntheticWalk walk;
  walk.speed = 120;
  walk.turn_rate = 0.3;
  const Clip clip = MakeSyntheticWalk(walk);
  auto features = ToFeatures(Layout(), clip);
  ASSERT_TRUE(features.ok());
  EXPECT_NEAR(features->trajectory(10, kForwardVelocity), 120.0 / 30, 1e-6);
  EXPECT_NEAR(features->trajectory(10, kLeftVelocity), 0, 1e-6);
  EXPECT_NEAR(features->trajectory(10, kHeadingChange), 0.3 / 30, 1e-9);
  EXPECT_NEAR(features->trajectory(10, kHeight), clip.translation(10, 0).y(), 1e-9);
  EXPECT_NEAR(features->start_heading, 0, 1e-9);
}

TEST(FeaturesTest, HeadingIsIndependentOfThePelvisLocalAxes) {
  // A pelvis whose local frame is turned 90 degrees (bones along +X, as in the bandai data)
  // must still give the heading the character faces.
  Skeleton s = SyntheticSkeleton();
  auto layout = MakeFeatureLayout(s, 30);
  ASSERT_TRUE(layout.ok());
  for (double heading : {0.0, 1.0, -2.5, 3.1}) {
    const Quat q = QuatFromAxisAngle(Vec3::UnitY(), heading) * QuatFromAxisAngle(Vec3::UnitX(), 0.2);
    EXPECT_NEAR(std::remainder(HeadingOf(*layout, q) - heading, 2 * M_PI), 0, 1e-9);
  }
  layout->lateral_axis = Vec3(0, -1, 0);  // left is local -Y after a 90-degree roll about Z
  const Quat rolled = QuatFromAxisAngle(Vec3::UnitZ(), M_PI / 2);
  EXPECT_NEAR(HeadingOf(*layout, QuatFromAxisAngle(Vec3::UnitY(), 0.7) * rolled), 0.7, 1e-9);
}

TEST(FeaturesTest, ReferenceKeepsExpMapsAwayFromTheBranchCut) {
  // A joint resting at 176 degrees: measured from the mean, its exp-maps are small.
  SyntheticWalk walk;
  Clip clip = MakeSyntheticWalk(walk);
  const int leg = clip.skeleton.Find("UpperLeg_L");
  for (int f = 0; f < clip.num_frames; ++f)
    clip.rotation(f, leg) = QuatFromAxisAngle(Vec3::UnitZ(), 176 * M_PI / 180) * clip.rotation(f, leg);
  FeatureLayout layout = Layout();
  FitReference({&clip}, &layout);
  auto features = ToFeatures(layout, clip);
  ASSERT_TRUE(features.ok());
  const int column = 3 * leg;  // rotating joints are every joint here, in order
  const double largest = features->pose.middleCols(column, 3).rowwise().norm().maxCoeff();
  EXPECT_LT(largest, 1.0);
}

// A clip converted in pieces, each continuing from the last pose row of the one before, has
// the whole clip's features, branch choices included (a joint spinning through several turns).
TEST(FeaturesTest, PiecesContinuingFromThePreviousPoseAreTheWholeClip) {
  SyntheticWalk walk;
  walk.frames = 90;
  Clip clip = MakeSyntheticWalk(walk);
  const int arm = clip.skeleton.Find("Elbow_L");
  ASSERT_GE(arm, 0);
  for (int f = 0; f < clip.num_frames; ++f)
    clip.rotation(f, arm) = QuatFromAxisAngle(Vec3(1, 2, 0.5), 0.25 * f) * clip.rotation(f, arm);
  const FeatureLayout layout = Layout();
  const Features whole = *ToFeatures(layout, clip);
  ASSERT_GT(whole.pose.middleCols(3 * arm, 3).rowwise().norm().maxCoeff(), M_PI);  // past the principal branch
  RowMatrixXf pieces(0, layout.pose_dim());
  for (auto [from, to] : {std::pair{0, 1}, {1, 2}, {2, 17}, {17, 40}, {40, 90}}) {
    const Eigen::RowVectorXf previous = from == 0 ? Eigen::RowVectorXf() : pieces.bottomRows<1>().eval();
    auto piece = ToFeatures(layout, SubClip(clip, from, to), previous);
    ASSERT_TRUE(piece.ok()) << piece.status();
    RowMatrixXf grown(pieces.rows() + piece->pose.rows(), pieces.cols());
    grown << pieces, piece->pose;
    pieces = grown;
  }
  EXPECT_LT((pieces - whole.pose).cwiseAbs().maxCoeff(), 1e-5f);
  auto wrong = ToFeatures(layout, SubClip(clip, 0, 3), Eigen::RowVectorXf::Zero(5));
  ASSERT_FALSE(wrong.ok());
  EXPECT_THAT(wrong.status().message(), ::testing::HasSubstr("previous pose has 5 values, expected"));
}

TEST(FeaturesTest, RejectsAnotherSkeletonNamingTheJoint) {
  Clip clip = MakeSyntheticWalk({});
  clip.skeleton.names[2] = "Chest2";
  auto features = ToFeatures(Layout(), clip);
  ASSERT_FALSE(features.ok());
  EXPECT_THAT(std::string(features.status().message()), ::testing::HasSubstr("expected 'Chest'"));
  EXPECT_THAT(std::string(features.status().message()), ::testing::HasSubstr("got 'Chest2'"));
}

TEST(FeaturesTest, RejectsAnotherFrameRate) {
  SyntheticWalk walk;
  walk.frame_rate = 60;
  auto features = ToFeatures(Layout(), MakeSyntheticWalk(walk));
  ASSERT_FALSE(features.ok());
  EXPECT_THAT(std::string(features.status().message()), ::testing::HasSubstr("expected 30 frames/s, got 60"));
}

}  // namespace
}  // namespace motionstyle
