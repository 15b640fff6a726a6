// The style distance on closed forms and the project's own synthetic walks: the Fréchet
// distance of Gaussians against its formulas, pose-window features that ignore where the
// character is and which way it faces, and the normalisation's two anchors.
#include "motionstyle/style_distance.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "motionstyle/synthetic_motion.h"

namespace motionstyle {
namespace {

Eigen::MatrixXd RandomSamples(int rows, int cols, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = normal(rng) * (1 + j);  // unequal spreads
  return m;
}

FeatureLayout SyntheticLayout() { return *MakeFeatureLayout(SyntheticSkeleton(), 30); }

TEST(FrechetDistance, IdenticalSetsGiveZero) {
  const Gaussian g = FitGaussian(RandomSamples(200, 5, 1));
  EXPECT_NEAR(FrechetDistance(g, g), 0, 1e-6);
}

TEST(FrechetDistance, ShiftedSetGivesTheShift) {
  const Eigen::MatrixXd x = RandomSamples(300, 4, 2);
  const Eigen::RowVector4d shift(3, -1, 0.5, 2);
  const Eigen::MatrixXd shifted = x.rowwise() + shift;
  EXPECT_NEAR(FrechetDistance(FitGaussian(x), FitGaussian(shifted)), shift.norm(), 1e-6);
  EXPECT_NEAR(FrechetDistance(FitGaussian(shifted), FitGaussian(x)), shift.norm(), 1e-6);
}

TEST(FrechetDistance, MatchesTheClosedFormForCommutingCovariances) {
  // Same eigenvectors (a rotation R), variances a_i and b_i: sqrt(|dm|^2 + sum (sqrt a_i - sqrt b_i)^2).
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d a(4, 1, 0.25), b(1, 9, 0.25);
  const Eigen::Matrix3d covariance_a = r * Eigen::Matrix3d(a.asDiagonal()) * r.transpose();
  const Eigen::Matrix3d covariance_b = r * Eigen::Matrix3d(b.asDiagonal()) * r.transpose();
  const Gaussian ga{Eigen::Vector3d(1, 0, 0), covariance_a}, gb{Eigen::Vector3d(0, 2, 0), covariance_b};
  const double expected = std::sqrt(5 + (a.cwiseSqrt() - b.cwiseSqrt()).squaredNorm());
  EXPECT_NEAR(FrechetDistance(ga, gb), expected, 1e-9);
  EXPECT_NEAR(FrechetDistance(gb, ga), expected, 1e-9);
}

TEST(FrechetDistance, HandlesSingularCovariances) {
  // One sample: a zero covariance. The distance to a spread set is sqrt(|dm|^2 + tr B).
  const Eigen::MatrixXd x = RandomSamples(100, 3, 3);
  const Gaussian point = FitGaussian(x.topRows(1)), spread = FitGaussian(x);
  EXPECT_NEAR(FrechetDistance(point, spread),
              std::sqrt((point.mean - spread.mean).squaredNorm() + spread.covariance.trace()), 1e-7);
}

TEST(FitGaussian, IsTheMaximumLikelihoodFit) {
  Eigen::MatrixXd x(2, 2);
  x << 1, 0, 3, 2;
  const Gaussian g = FitGaussian(x);
  EXPECT_TRUE(g.mean.isApprox(Eigen::Vector2d(2, 1)));
  Eigen::Matrix2d expected;
  expected << 1, 1, 1, 1;  // divided by n, not n - 1
  EXPECT_TRUE(g.covariance.isApprox(expected));
}

TEST(PoseWindowFeatures, HasOneWindowPerStepAndTheStatedWidth) {
  const FeatureLayout layout = SyntheticLayout();
  SyntheticWalk walk;
  walk.frames = 90;
  const Eigen::MatrixXd f = *PoseWindowFeatures(layout, MakeSyntheticWalk(walk));
  // 1 s windows every 3 frames over 90 frames: (90 - 30) / 3 + 1; 6 samples of a position
  // and a velocity of every joint below the pelvis.
  EXPECT_EQ(f.rows(), 21);
  EXPECT_EQ(f.cols(), 6 * 6 * (static_cast<int>(layout.rotating_joints.size()) - 1));
  EXPECT_TRUE(f.allFinite());
}

TEST(PoseWindowFeatures, ABodyPartReadsOnlyItsJoints) {
  const FeatureLayout layout = SyntheticLayout();
  SyntheticWalk walk;
  walk.frames = 90;
  const Clip clip = MakeSyntheticWalk(walk);
  const Eigen::MatrixXd all = *PoseWindowFeatures(layout, clip);
  StyleDistanceOptions part;
  // The first two joints below the pelvis, the pelvis itself (never measured) and a joint
  // that is not one.
  std::vector<int> below;
  for (int j : layout.rotating_joints)
    if (j != layout.trajectory_joint) below.push_back(j);
  part.joints = {below[0], below[1], layout.trajectory_joint, 999};
  const Eigen::MatrixXd two = *PoseWindowFeatures(layout, clip, part);
  EXPECT_EQ(two.rows(), all.rows());
  EXPECT_EQ(two.cols(), 6 * 6 * 2);
  // The same numbers as those joints' columns of the whole body: the first sample's positions.
  EXPECT_LE((two.block(0, 0, two.rows(), 6) - all.block(0, 0, all.rows(), 6)).cwiseAbs().maxCoeff(), 1e-12);
  part.joints = {layout.trajectory_joint};
  const auto none = PoseWindowFeatures(layout, clip, part);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(none.status().message().find("options.joints"), std::string::npos) << none.status();
}

TEST(PoseWindowFeatures, IgnoreWhereTheCharacterIsAndWhichWayItFaces) {
  const FeatureLayout layout = SyntheticLayout();
  SyntheticWalk walk;
  walk.frames = 120;
  walk.turn_rate = 0.3;
  const Clip clip = MakeSyntheticWalk(walk);
  Clip moved = clip;
  const Quat turn = QuatFromAxisAngle(kUp, 2.0);
  for (int f = 0; f < moved.num_frames; ++f) {
    moved.rotation(f, 0) = turn * moved.rotation(f, 0);
    moved.translation(f, 0) = turn * moved.translation(f, 0) + Vec3(500, 3, -200);
  }
  const Eigen::MatrixXd a = *PoseWindowFeatures(layout, clip), b = *PoseWindowFeatures(layout, moved);
  EXPECT_LE((a - b).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(PoseWindowFeatures, RefusesShortClipsAndOtherSkeletons) {
  const FeatureLayout layout = SyntheticLayout();
  EXPECT_EQ(MinimumStyleFrames(30), 60);
  EXPECT_EQ(MinimumStyleFrames(60), 120);  // seconds, not frames
  SyntheticWalk walk;
  walk.frames = 59;
  const auto short_clip = PoseWindowFeatures(layout, MakeSyntheticWalk(walk));
  ASSERT_FALSE(short_clip.ok());
  EXPECT_NE(short_clip.status().message().find("at least 60"), std::string::npos) << short_clip.status();
  walk.frames = 60;
  EXPECT_TRUE(PoseWindowFeatures(layout, MakeSyntheticWalk(walk)).ok());
  Clip other = MakeSyntheticWalk(walk);
  other.skeleton.names[3] = "Collar";
  EXPECT_FALSE(PoseWindowFeatures(layout, other).ok());
  StyleDistanceOptions bad;
  bad.components = 0;
  EXPECT_FALSE(PoseWindowFeatures(layout, MakeSyntheticWalk(walk), bad).ok());
}

// "Styles" of the synthetic walker: a big arm swing at a quick cadence, and a neutral one.
Clip Styled(double phase, int frames = 240) {
  SyntheticWalk w;
  w.frames = frames, w.cadence = 2.3, w.arm_swing = 1.0, w.phase = phase;
  return MakeSyntheticWalk(w);
}
Clip Neutral(double phase) {
  SyntheticWalk w;
  w.frames = 240, w.cadence = 1.6, w.arm_swing = 0.3, w.phase = phase;
  return MakeSyntheticWalk(w);
}

TEST(StyleReference, PlacesZeroAtTheStyleAndOneAtTheNeutralClips) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip a = Styled(0), b = Neutral(0);
  // Two identical reference clips: each is at distance 0 of the other, so 0 is exactly there.
  const StyleReference same = *BuildStyleReference(layout, {&a, &a}, {&b});
  EXPECT_NEAR(same.real, 0, 1e-6);
  EXPECT_NEAR(*StyleFrechetDistance(layout, same, a), 0, 1e-6);
  EXPECT_NEAR(*NormalisedStyleDistance(same, *StyleFrechetDistance(layout, same, a)), 0, 1e-6);
  EXPECT_NEAR(*NormalisedStyleDistance(same, *StyleFrechetDistance(layout, same, b)), 1, 1e-9);
  EXPECT_GT(same.neutral, 0);

  // The affine map itself: halfway between real and neutral is 0.5, beyond the neutral above 1.
  StyleReference r;
  r.real = 2, r.neutral = 10;
  EXPECT_DOUBLE_EQ(*NormalisedStyleDistance(r, 6), 0.5);
  EXPECT_DOUBLE_EQ(*NormalisedStyleDistance(r, 12), 1.25);
  EXPECT_DOUBLE_EQ(*NormalisedStyleDistance(r, 0), -0.25);
  r.neutral = 2;  // the neutral clips are no farther than the style's own: no scale
  EXPECT_FALSE(NormalisedStyleDistance(r, 1).has_value());
}

TEST(StyleReference, TellsAStyleFromTheNeutralWalk) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip s1 = Styled(0), s2 = Styled(1.3), s3 = Styled(2.9), n1 = Neutral(0), n2 = Neutral(2);
  const StyleReference reference = *BuildStyleReference(layout, {&s1, &s2, &s3}, {&n1, &n2});
  EXPECT_EQ(reference.real_distances.size(), 3u);
  EXPECT_EQ(reference.neutral_distances.size(), 2u);
  EXPECT_LE(reference.basis.cols(), 12);
  EXPECT_TRUE((reference.basis.transpose() * reference.basis).isIdentity(1e-9));
  // A new take of the style (another phase) is near 0; a new neutral take near 1; a walk in
  // between is in between.
  const double style = *NormalisedStyleDistance(reference, *StyleFrechetDistance(layout, reference, Styled(4.1)));
  const double neutral = *NormalisedStyleDistance(reference, *StyleFrechetDistance(layout, reference, Neutral(4.1)));
  SyntheticWalk half;
  half.frames = 240, half.cadence = 1.95, half.arm_swing = 0.65, half.phase = 4.1;
  const double between = *NormalisedStyleDistance(reference, *StyleFrechetDistance(layout, reference, MakeSyntheticWalk(half)));
  std::printf("new style take %.3f, halfway walk %.3f, new neutral take %.3f\n", style, between, neutral);
  EXPECT_LT(std::abs(style), 0.2);
  EXPECT_NEAR(neutral, 1, 0.2);
  EXPECT_GT(between, style + 0.2);
  EXPECT_LT(between, neutral - 0.2);
}

TEST(StyleReference, RefusesBadSets) {
  const FeatureLayout layout = SyntheticLayout();
  const Clip a = Styled(0), b = Neutral(0), tiny = Styled(0, 40);
  auto one = BuildStyleReference(layout, {&a}, {&b});
  ASSERT_FALSE(one.ok());
  EXPECT_NE(one.status().message().find("at least 2"), std::string::npos) << one.status();
  auto none = BuildStyleReference(layout, {&a, &a}, {});
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("neutral"), std::string::npos) << none.status();
  auto short_clip = BuildStyleReference(layout, {&a, &tiny}, {&b});
  ASSERT_FALSE(short_clip.ok());
  EXPECT_NE(short_clip.status().message().find("style reference clip 1: 40 frames"), std::string::npos)
      << short_clip.status();
  const StyleReference reference = *BuildStyleReference(layout, {&a, &a}, {&b});
  EXPECT_FALSE(StyleFrechetDistance(layout, reference, tiny).ok());
}

}  // namespace
}  // namespace motionstyle
