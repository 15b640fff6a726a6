// Mirroring: an involution that reflects world positions onto the partner joints.
#include "motionstyle/mirror.h"

#include <gtest/gtest.h>

#include "motionstyle/synthetic_motion.h"

namespace motionstyle {
namespace {

struct Fixture {
  FeatureLayout layout;
  Mirror mirror;
  Clip clip;
};

Fixture Make(const Quat& pelvis_frame) {
  SyntheticWalk walk;
  walk.turn_rate = 0.5;
  walk.frames = 90;
  Fixture f;
  f.clip = MakeSyntheticWalk(walk);
  // Raise the left arm only, so the pose is clearly asymmetric.
  const int shoulder = f.clip.skeleton.Find("Shoulder_L");
  for (int i = 0; i < f.clip.num_frames; ++i)
    f.clip.rotation(i, shoulder) = QuatFromAxisAngle(Vec3::UnitZ(), 1.2) * f.clip.rotation(i, shoulder);
  // Optionally express the pelvis in a rotated local frame (as real skeletons do).
  if (!pelvis_frame.isApprox(Quat::Identity())) {
    Skeleton& s = f.clip.skeleton;
    for (int c : s.Children(0)) s.offsets[c] = pelvis_frame.conjugate() * s.offsets[c];
    for (int i = 0; i < f.clip.num_frames; ++i) {
      f.clip.rotation(i, 0) = f.clip.rotation(i, 0) * pelvis_frame;
      for (int c : s.Children(0)) {
        f.clip.rotation(i, c) = pelvis_frame.conjugate() * f.clip.rotation(i, c);
        f.clip.translation(i, c) = s.offsets[c];
      }
    }
  }
  auto layout = MakeFeatureLayout(f.clip.skeleton, 30);
  EXPECT_TRUE(layout.ok());
  f.layout = *layout;
  Clip rest = RestClip(f.clip.skeleton, 1, 30);
  rest.rotation(0, 0) = pelvis_frame;
  for (int c : f.clip.skeleton.Children(0)) rest.rotation(0, c) = pelvis_frame.conjugate();
  FitReference({&rest}, &f.layout);
  f.mirror = MakeMirror(f.layout);
  return f;
}

void ExpectReflected(const Fixture& f) {
  const Clip mirrored = MirrorClip(f.mirror, f.layout, f.clip);
  const auto p = WorldPositions(f.clip), q = WorldPositions(mirrored);
  const int joints = f.clip.num_joints();
  double worst = 0;
  for (int i = 0; i < f.clip.num_frames; ++i)
    for (int j = 0; j < joints; ++j) {
      const Vec3 a = p[i * joints + j];
      const Vec3 b = q[i * joints + f.mirror.partner[j]];
      worst = std::max(worst, (Vec3(-a.x(), a.y(), a.z()) - b).norm());
    }
  EXPECT_LT(worst, 1e-9);
}

TEST(MirrorTest, ReflectsWorldPositionsOntoPartners) { ExpectReflected(Make(Quat::Identity())); }

TEST(MirrorTest, ReflectsWhateverWayThePelvisAxesPoint) {
  ExpectReflected(Make(QuatFromAxisAngle(Vec3::UnitZ(), M_PI / 2)));
}

TEST(MirrorTest, MirrorTwiceIsIdentity) {
  const Fixture f = Make(QuatFromAxisAngle(Vec3::UnitZ(), M_PI / 2));
  const Clip twice = MirrorClip(f.mirror, f.layout, MirrorClip(f.mirror, f.layout, f.clip));
  for (int i = 0; i < f.clip.num_frames; ++i)
    for (int j = 0; j < f.clip.num_joints(); ++j) {
      EXPECT_NEAR(std::abs(twice.rotation(i, j).dot(f.clip.rotation(i, j))), 1, 1e-12);
      EXPECT_NEAR((twice.translation(i, j) - f.clip.translation(i, j)).norm(), 0, 1e-9);
    }
}

TEST(MirrorTest, ReflectionsAreSignedPermutationsWithPartnersTransposed) {
  const Fixture f = Make(QuatFromAxisAngle(Vec3::UnitZ(), M_PI / 2));
  for (std::size_t j = 0; j < f.mirror.partner.size(); ++j) {
    const Eigen::Matrix3d& a = f.mirror.reflection[j];
    EXPECT_NEAR(a.determinant(), -1, 1e-12);
    EXPECT_NEAR(a.cwiseAbs().sum(), 3, 1e-12);
    EXPECT_TRUE(a.transpose().isApprox(f.mirror.reflection[f.mirror.partner[j]]));
  }
}

}  // namespace
}  // namespace motionstyle
