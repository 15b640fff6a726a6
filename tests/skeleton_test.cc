#include "motionstyle/skeleton.h"

#include <vector>

#include <gtest/gtest.h>

namespace motionstyle {
namespace {

constexpr double kPi = 3.14159265358979323846;

// root -> shoulder -> elbow -> hand, and root -> hip: an arm along +X and a leg along -Y.
Skeleton Arm() {
  Skeleton s;
  s.names = {"root", "shoulder", "elbow", "hand", "hip"};
  s.parents = {-1, 0, 1, 2, 0};
  s.offsets = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(1.5, 0, 0), Vec3(0, -1, 0)};
  s.has_end_site = {false, false, false, true, false};
  s.end_sites = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3(0.2, 0, 0), Vec3::Zero()};
  return s;
}

struct Pose {
  std::vector<Quat> rotations;
  std::vector<Vec3> translations;
  std::vector<Quat> world_rotations;
  std::vector<Vec3> world_positions;
};

Pose RestPose(const Skeleton& s) {
  Pose pose;
  pose.rotations.assign(s.num_joints(), Quat::Identity());
  pose.translations = s.offsets;
  pose.world_rotations.resize(s.num_joints());
  pose.world_positions.resize(s.num_joints());
  return pose;
}

void Solve(const Skeleton& s, Pose* pose) {
  ForwardKinematics(s, pose->rotations.data(), pose->translations.data(),
                    pose->world_rotations.data(), pose->world_positions.data());
}

TEST(SkeletonTest, FindReturnsIndexOrMinusOne) {
  const Skeleton s = Arm();
  EXPECT_EQ(s.num_joints(), 5);
  EXPECT_EQ(s.Find("root"), 0);
  EXPECT_EQ(s.Find("elbow"), 2);
  EXPECT_EQ(s.Find("hip"), 4);
  EXPECT_EQ(s.Find("Elbow"), -1);
  EXPECT_EQ(s.Find(""), -1);
}

TEST(SkeletonTest, ChildrenInIndexOrder) {
  const Skeleton s = Arm();
  EXPECT_EQ(s.Children(0), (std::vector<int>{1, 4}));
  EXPECT_EQ(s.Children(1), (std::vector<int>{2}));
  EXPECT_EQ(s.Children(3), (std::vector<int>{}));
  EXPECT_EQ(s.Children(4), (std::vector<int>{}));
}

TEST(SkeletonTest, RestPoseAccumulatesOffsets) {
  const Skeleton s = Arm();
  Pose pose = RestPose(s);
  Solve(s, &pose);
  EXPECT_TRUE(pose.world_positions[3].isApprox(Vec3(4.5, 0, 0)));
  EXPECT_TRUE(pose.world_positions[4].isApprox(Vec3(0, -1, 0)));
  for (const Quat& q : pose.world_rotations) EXPECT_EQ(q.coeffs(), Quat::Identity().coeffs());
}

TEST(SkeletonTest, NinetyDegreeElbow) {
  const Skeleton s = Arm();
  Pose pose = RestPose(s);
  // The shoulder points the upper arm along +Y; the elbow bends the forearm a further quarter
  // turn, to -X.
  pose.rotations[1] = QuatFromAxisAngle(Vec3::UnitZ(), kPi / 2);
  pose.rotations[2] = QuatFromAxisAngle(Vec3::UnitZ(), kPi / 2);
  Solve(s, &pose);
  EXPECT_TRUE(pose.world_positions[1].isApprox(Vec3(1, 0, 0), 1e-15));
  EXPECT_TRUE(pose.world_positions[2].isApprox(Vec3(1, 2, 0), 1e-15))
      << pose.world_positions[2].transpose();
  EXPECT_TRUE(pose.world_positions[3].isApprox(Vec3(-0.5, 2, 0), 1e-15))
      << pose.world_positions[3].transpose();
  EXPECT_TRUE(pose.world_rotations[3].isApprox(QuatFromAxisAngle(Vec3::UnitZ(), kPi), 1e-15));
  EXPECT_TRUE(pose.world_positions[4].isApprox(Vec3(0, -1, 0)));  // the other branch is untouched
}

TEST(SkeletonTest, RootTransformMovesEverything) {
  const Skeleton s = Arm();
  Pose pose = RestPose(s);
  pose.translations[0] = Vec3(10, 0, 5);
  pose.rotations[0] = QuatFromAxisAngle(Vec3::UnitY(), kPi / 2);  // +X -> -Z
  pose.rotations[2] = QuatFromAxisAngle(Vec3::UnitZ(), kPi / 2);  // elbow
  Solve(s, &pose);
  EXPECT_TRUE(pose.world_positions[0].isApprox(Vec3(10, 0, 5)));
  EXPECT_TRUE(pose.world_positions[2].isApprox(Vec3(10, 0, 2), 1e-14))
      << pose.world_positions[2].transpose();
  // The forearm turns to local +Y, which the root's rotation leaves as world +Y.
  EXPECT_TRUE(pose.world_positions[3].isApprox(Vec3(10, 1.5, 2), 1e-14))
      << pose.world_positions[3].transpose();
  EXPECT_TRUE(pose.world_positions[4].isApprox(Vec3(10, -1, 5), 1e-14));
}

TEST(SkeletonTest, LocalTranslationsOverrideOffsets) {
  // FK reads the per-pose translations, not the skeleton's offsets.
  const Skeleton s = Arm();
  Pose pose = RestPose(s);
  pose.translations[1] = Vec3(3, 0, 0);
  Solve(s, &pose);
  EXPECT_TRUE(pose.world_positions[3].isApprox(Vec3(6.5, 0, 0)));
}

}  // namespace
}  // namespace motionstyle
