// Features and mirroring on the real motion capture (skipped without MOTIONSTYLE_DATA).
#include <gtest/gtest.h>

#include "motionstyle/bvh.h"
#include "motionstyle/features.h"
#include "motionstyle/mirror.h"
#include "test_data.h"

namespace motionstyle {
namespace {

std::vector<Clip> SomeRealClips(int every) {
  std::vector<Clip> clips;
  std::vector<std::string> files = testing::RealBvhFiles("dataset-1");
  const auto more = testing::RealBvhFiles("dataset-2");
  files.insert(files.end(), more.begin(), more.end());
  for (std::size_t i = 0; i < files.size(); i += every) {
    auto bvh = ReadBvhFile(files[i]);
    EXPECT_TRUE(bvh.ok()) << bvh.status();
    auto clip = ClipFromBvh(*bvh);
    EXPECT_TRUE(clip.ok()) << clip.status();
    clips.push_back(*std::move(clip));
  }
  return clips;
}

double WorstPositionDifference(const Clip& a, const Clip& b) {
  const auto pa = WorldPositions(a), pb = WorldPositions(b);
  double worst = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, (pa[i] - pb[i]).norm());
  return worst;
}

TEST(FeaturesRealDataTest, FeaturesRebuildRealClipsAndPickOneBranch) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const std::vector<Clip> clips = SomeRealClips(20);
  auto layout = MakeFeatureLayout(clips[0].skeleton, clips[0].frame_rate);
  ASSERT_TRUE(layout.ok()) << layout.status();
  EXPECT_EQ(layout->skeleton.names[layout->trajectory_joint], "Hips");
  EXPECT_EQ(layout->pose_dim(), 63);  // the hips and the 20 joints below them
  std::vector<const Clip*> pointers;
  for (const Clip& c : clips) pointers.push_back(&c);
  FitReference(pointers, &*layout);
  for (const Clip& clip : clips) {
    auto features = ToFeatures(*layout, clip);
    ASSERT_TRUE(features.ok()) << features.status();
    EXPECT_LT(WorstPositionDifference(clip, ToClip(*layout, *features)), 1e-3);  // cm
    // Measured from the mean pose no joint comes near the branch cut at pi.
    for (int i = 0; i < features->pose.cols() / 3; ++i)
      EXPECT_LT(features->pose.middleCols(3 * i, 3).rowwise().norm().maxCoeff(), 2.6)
          << layout->skeleton.names[layout->rotating_joints[i]];
  }
}

TEST(FeaturesRealDataTest, WalkHeadingPointsAlongTheDirectionOfTravel) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  for (const std::string& file : testing::RealBvhFiles("dataset-2")) {
    if (file.find("_walk_normal_") == std::string::npos) continue;
    auto clip = ClipFromBvh(*ReadBvhFile(file));
    ASSERT_TRUE(clip.ok());
    auto layout = MakeFeatureLayout(clip->skeleton, clip->frame_rate);
    auto features = ToFeatures(*layout, *clip);
    ASSERT_TRUE(features.ok());
    // Forward velocity dominates sideways velocity over the clip.
    const double forward = features->trajectory.col(kForwardVelocity).sum();
    const double left = features->trajectory.col(kLeftVelocity).sum();
    EXPECT_GT(forward, 5 * std::abs(left)) << file;
    return;  // one clip is enough to pin the convention
  }
  FAIL() << "no dataset-2 normal walk found";
}

TEST(FeaturesRealDataTest, MirroringRealClipsIsAnInvolutionThatSwapsSides) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const std::vector<Clip> clips = SomeRealClips(50);
  auto layout = MakeFeatureLayout(clips[0].skeleton, clips[0].frame_rate);
  ASSERT_TRUE(layout.ok());
  std::vector<const Clip*> pointers;
  for (const Clip& c : clips) pointers.push_back(&c);
  FitReference(pointers, &*layout);
  const Mirror mirror = MakeMirror(*layout);
  const Skeleton& s = layout->skeleton;
  EXPECT_EQ(mirror.partner[s.Find("UpperLeg_L")], s.Find("UpperLeg_R"));
  for (const Clip& clip : clips) {
    const Clip once = MirrorClip(mirror, *layout, clip);
    EXPECT_LT(WorstPositionDifference(MirrorClip(mirror, *layout, once), FoldTrajectoryAncestors(*layout, clip)), 1e-6);
    // Partner joints land on the reflected positions (the skeleton is symmetric to ~0.05 cm).
    const auto p = WorldPositions(clip), q = WorldPositions(once);
    const int joints = clip.num_joints();
    double worst = 0;
    for (int f = 0; f < clip.num_frames; ++f)
      for (int j = 1; j < joints; ++j) {
        const Vec3 a = p[f * joints + j], b = q[f * joints + mirror.partner[j]];
        worst = std::max(worst, (Vec3(-a.x(), a.y(), a.z()) - b).norm());
      }
    EXPECT_LT(worst, 0.5);
  }
}

}  // namespace
}  // namespace motionstyle
