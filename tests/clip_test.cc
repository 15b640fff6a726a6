#include "motionstyle/clip.h"
#include "motionstyle/frame_format.h"

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace motionstyle {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

using C = Channel;

BvhJoint Joint(const std::string& name, int parent, const Vec3& offset,
               std::vector<Channel> channels) {
  BvhJoint joint;
  joint.name = name;
  joint.parent = parent;
  joint.offset = offset;
  joint.channels = std::move(channels);
  return joint;
}

BvhJoint WithEndSite(BvhJoint joint, const Vec3& end_site) {
  joint.has_end_site = true;
  joint.end_site_offset = end_site;
  return joint;
}

int TotalChannels(const Bvh& bvh) {
  int total = 0;
  for (const BvhJoint& joint : bvh.joints) total += static_cast<int>(joint.channels.size());
  return total;
}

// A skeleton with every kind of channel layout the conversion has to handle: a 6-channel ZXY
// root, 3-channel YXZ joints, a joint without channels, other orders, a joint with only a Y
// position channel, and End Sites. Motion is random, angles well beyond +-180 degrees.
Bvh MixedBvh(int frames, unsigned seed) {
  Bvh bvh;
  bvh.joints = {
      Joint("Hips", -1, Vec3(1, 2, 3),
            {C::kXposition, C::kYposition, C::kZposition, C::kZrotation, C::kXrotation,
             C::kYrotation}),
      Joint("Spine", 0, Vec3(0, 10, 0), {C::kYrotation, C::kXrotation, C::kZrotation}),
      Joint("Neck", 1, Vec3(0, 5, 0), {}),
      WithEndSite(Joint("Head", 2, Vec3(0, 3, 1), {C::kYrotation, C::kXrotation, C::kZrotation}),
                  Vec3(0, 2, 0)),
      Joint("LeftLeg", 0, Vec3(5, -2, 0), {C::kXrotation, C::kYrotation, C::kZrotation}),
      WithEndSite(Joint("LeftFoot", 4, Vec3(0, -40, 0),
                        {C::kZrotation, C::kYrotation, C::kXrotation}),
                  Vec3(0, 0, 10)),
      WithEndSite(Joint("RightLeg", 0, Vec3(-5, -2, 0.5),
                        {C::kYposition, C::kXrotation, C::kZrotation, C::kYrotation}),
                  Vec3(0, -42, 0)),
  };
  bvh.frame_time = 1.0 / 30;
  bvh.motion.resize(frames, TotalChannels(bvh));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-400, 400);
  std::uniform_real_distribution<double> position(-100, 100);
  int column = 0;
  for (const BvhJoint& joint : bvh.joints) {
    for (Channel channel : joint.channels) {
      const bool rotation =
          channel == C::kXrotation || channel == C::kYrotation || channel == C::kZrotation;
      for (int f = 0; f < frames; ++f) bvh.motion(f, column) = rotation ? angle(rng) : position(rng);
      ++column;
    }
  }
  return bvh;
}

Clip ClipOf(const Bvh& bvh) {
  absl::StatusOr<Clip> clip = ClipFromBvh(bvh);
  EXPECT_TRUE(clip.ok()) << clip.status();
  return clip.ok() ? *clip : Clip{};
}

// A smooth random clip on MixedBvh's skeleton whose rotations follow the layout's constraints.
Clip SmoothClip(int frames, double frame_rate) {
  Bvh bvh = MixedBvh(frames, 7);
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < bvh.num_channels(); ++c) {
      bvh.motion(f, c) = 50 * std::sin(0.1 * f + c) + 7 * c;
    }
  }
  bvh.frame_time = 1 / frame_rate;
  return ClipOf(bvh);
}

void ExpectSameClip(const Clip& a, const Clip& b, double tolerance) {
  ASSERT_EQ(a.num_frames, b.num_frames);
  ASSERT_EQ(a.num_joints(), b.num_joints());
  for (int f = 0; f < a.num_frames; ++f) {
    for (int j = 0; j < a.num_joints(); ++j) {
      ASSERT_LE(a.rotation(f, j).angularDistance(b.rotation(f, j)), tolerance)
          << "frame " << f << " joint " << a.skeleton.names[j];
      ASSERT_TRUE((a.translation(f, j) - b.translation(f, j)).norm() <= tolerance)
          << "frame " << f << " joint " << a.skeleton.names[j];
    }
  }
}

::testing::AssertionResult IsInvalidArgumentMentioning(const absl::Status& status,
                                                       const std::string& text) {
  if (status.code() != absl::StatusCode::kInvalidArgument) {
    return ::testing::AssertionFailure() << "expected INVALID_ARGUMENT, got " << status;
  }
  if (std::string(status.message()).find(text) == std::string::npos) {
    return ::testing::AssertionFailure() << "'" << status.message() << "' does not mention '"
                                         << text << "'";
  }
  return ::testing::AssertionSuccess();
}

TEST(ClipTest, RestClipHoldsOffsetsAndIdentity) {
  const Bvh bvh = MixedBvh(1, 1);
  const Clip clip = RestClip(ClipOf(bvh).skeleton, 4, 24);
  EXPECT_EQ(clip.num_frames, 4);
  EXPECT_EQ(clip.frame_rate, 24);
  ASSERT_EQ(clip.rotations.size(), 4u * 7);
  ASSERT_EQ(clip.translations.size(), 4u * 7);
  for (int f = 0; f < 4; ++f) {
    for (int j = 0; j < 7; ++j) {
      EXPECT_EQ(clip.rotation(f, j).coeffs(), Quat::Identity().coeffs());
      EXPECT_EQ(clip.translation(f, j), bvh.joints[j].offset);
    }
  }
}

TEST(ClipTest, ClipFromBvhBuildsTheSkeleton) {
  const Bvh bvh = MixedBvh(3, 1);
  const Clip clip = ClipOf(bvh);
  EXPECT_DOUBLE_EQ(clip.frame_rate, 30);
  EXPECT_EQ(clip.num_frames, 3);
  const Skeleton& s = clip.skeleton;
  EXPECT_EQ(s.names, (std::vector<std::string>{"Hips", "Spine", "Neck", "Head", "LeftLeg",
                                               "LeftFoot", "RightLeg"}));
  EXPECT_EQ(s.parents, (std::vector<int>{-1, 0, 1, 2, 0, 4, 0}));
  EXPECT_EQ(s.offsets[5], Vec3(0, -40, 0));
  EXPECT_EQ(s.has_end_site, (std::vector<bool>{false, false, false, true, false, true, true}));
  EXPECT_EQ(s.end_sites[3], Vec3(0, 2, 0));
  EXPECT_EQ(s.end_sites[6], Vec3(0, -42, 0));
  EXPECT_EQ(s.end_sites[0], Vec3::Zero());
}

TEST(ClipTest, ClipFromBvhReadsChannelsInFileOrder) {
  const Bvh bvh = MixedBvh(2, 1);
  const Clip clip = ClipOf(bvh);
  const int f = 1;
  const auto value = [&](int column) { return bvh.motion(f, column); };
  // Root: positions then Z, X, Y rotations.
  EXPECT_EQ(clip.translation(f, 0), Vec3(value(0), value(1), value(2)));
  const Quat root = QuatFromEuler(Vec3(value(3), value(4), value(5)) * kDeg, {2, 0, 1});
  EXPECT_LE(clip.rotation(f, 0).angularDistance(root), 1e-12);
  // Spine: Y, X, Z; no position channels, so its offset.
  const Quat spine = QuatFromEuler(Vec3(value(6), value(7), value(8)) * kDeg, {1, 0, 2});
  EXPECT_LE(clip.rotation(f, 1).angularDistance(spine), 1e-12);
  EXPECT_EQ(clip.translation(f, 1), Vec3(0, 10, 0));
  // Neck has no channels at all.
  EXPECT_EQ(clip.rotation(f, 2).coeffs(), Quat::Identity().coeffs());
  EXPECT_EQ(clip.translation(f, 2), Vec3(0, 5, 0));
  // RightLeg (columns 18..21): Yposition only, so X and Z come from the offset.
  EXPECT_EQ(clip.translation(f, 6), Vec3(-5, value(18), 0.5));
  const Quat leg = QuatFromEuler(Vec3(value(19), value(20), value(21)) * kDeg, {0, 2, 1});
  EXPECT_LE(clip.rotation(f, 6).angularDistance(leg), 1e-12);
  for (const Quat& q : clip.rotations) EXPECT_NEAR(q.norm(), 1, 1e-15);
}

TEST(ClipTest, ClipFromBvhAcceptsAnyRotationChannels) {
  // Reading has no Euler decomposition to do, so two (even repeated) axes are just a product.
  Bvh bvh;
  bvh.joints = {Joint("Root", -1, Vec3::Zero(), {C::kZrotation, C::kXrotation, C::kZrotation})};
  bvh.frame_time = 0.1;
  bvh.motion.resize(1, 3);
  bvh.motion << 30, 40, 50;
  const Clip clip = ClipOf(bvh);
  const Quat expected = QuatFromEuler(Vec3(30, 40, 50) * kDeg, {2, 0, 2});
  EXPECT_LE(clip.rotation(0, 0).angularDistance(expected), 1e-12);
  EXPECT_DOUBLE_EQ(clip.frame_rate, 10);
}

TEST(ClipTest, ChannelPlanDecodesAnyNumberOfJointsAndRotationChannels) {
  // The sines and cosines go in batches of joints: a layout built in code may have more
  // joints than a batch and a joint with more rotation channels than a file allows.
  Bvh bvh;
  std::vector<C> many = {C::kXrotation, C::kYrotation, C::kZrotation, C::kXrotation, C::kZrotation,
                         C::kYrotation, C::kXrotation};
  bvh.joints.push_back(Joint("Root", -1, Vec3::Zero(), many));
  for (int j = 1; j < 20; ++j)
    bvh.joints.push_back(Joint("J" + std::to_string(j), j - 1, Vec3(0, 1, 0),
                               j == 17 ? many : std::vector<C>{C::kYrotation, C::kXposition, C::kZrotation, C::kXrotation}));
  const ChannelPlan plan(bvh);
  std::vector<double> values(plan.num_channels());
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = 7.0 * static_cast<double>(i) - 50.0;
  std::vector<Vec3> offsets(bvh.joints.size(), Vec3(1, 2, 3)), translations(bvh.joints.size());
  std::vector<Quat> rotations(bvh.joints.size());
  plan.DecodeFrame(values.data(), offsets.data(), rotations.data(), translations.data());
  for (int j = 0; j < plan.num_joints(); ++j) {
    Quat expected = Quat::Identity();
    Vec3 position(1, 2, 3);
    for (std::size_t c = 0; c < bvh.joints[j].channels.size(); ++c) {
      const double value = values[plan.first_channel(j) + static_cast<int>(c)];
      switch (bvh.joints[j].channels[c]) {
        case C::kXrotation: expected *= QuatFromAxisAngle(Vec3::UnitX(), value * kDeg); break;
        case C::kYrotation: expected *= QuatFromAxisAngle(Vec3::UnitY(), value * kDeg); break;
        case C::kZrotation: expected *= QuatFromAxisAngle(Vec3::UnitZ(), value * kDeg); break;
        default: position.x() = value;
      }
    }
    EXPECT_LE(rotations[j].angularDistance(expected), 1e-13) << "joint " << j;
    EXPECT_EQ(translations[j], position) << "joint " << j;
  }
}

TEST(ClipTest, BvhRoundTripKeepsRotationsAndWorldPositions) {
  const Bvh original = MixedBvh(200, 2);
  const Clip clip = ClipOf(original);
  const absl::StatusOr<Bvh> written = BvhFromClip(clip, original);
  ASSERT_TRUE(written.ok()) << written.status();
  ASSERT_EQ(written->joints.size(), original.joints.size());
  for (std::size_t j = 0; j < original.joints.size(); ++j) {
    const BvhJoint& a = original.joints[j];
    const BvhJoint& b = written->joints[j];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.parent, b.parent);
    EXPECT_EQ(a.offset, b.offset);
    EXPECT_EQ(a.channels, b.channels);
    EXPECT_EQ(a.has_end_site, b.has_end_site);
    EXPECT_EQ(a.end_site_offset, b.end_site_offset);
  }
  EXPECT_DOUBLE_EQ(written->frame_time, original.frame_time);
  ASSERT_EQ(written->num_frames(), original.num_frames());
  ASSERT_EQ(written->num_channels(), original.num_channels());

  const Clip again = ClipOf(*written);
  ExpectSameClip(clip, again, 1e-9);
  const std::vector<Vec3> before = WorldPositions(clip);
  const std::vector<Vec3> after = WorldPositions(again);
  ASSERT_EQ(before.size(), after.size());
  for (std::size_t i = 0; i < before.size(); ++i) {
    ASSERT_LE((before[i] - after[i]).norm(), 1e-9) << "position " << i;
  }
}

TEST(ClipTest, BvhFromClipWritesContinuousEulerCurves) {
  // Slow rotations that cross +-180 degrees and take the middle angle past 90: the written
  // curves must move as slowly as the rotation does, never jumping by a turn or a flip.
  Bvh bvh;
  bvh.joints = {Joint("Root", -1, Vec3::Zero(),
                      {C::kXposition, C::kYposition, C::kZposition, C::kZrotation,
                       C::kXrotation, C::kYrotation}),
                Joint("Arm", 0, Vec3(1, 0, 0), {C::kYrotation, C::kXrotation, C::kZrotation})};
  bvh.frame_time = 1.0 / 30;
  const int frames = 400;
  bvh.motion.setZero(frames, 9);
  for (int f = 0; f < frames; ++f) {
    bvh.motion(f, 3) = 150 + f;        // Z past 180
    bvh.motion(f, 4) = 60 + 0.2 * f;   // X past 90
    bvh.motion(f, 5) = -170 - 0.5 * f; // Y past -180
    bvh.motion(f, 6) = 3 * f;          // whole turns
    bvh.motion(f, 7) = 10 * std::sin(0.05 * f);
    bvh.motion(f, 8) = -2 * f;
  }
  const Clip clip = ClipOf(bvh);
  const absl::StatusOr<Bvh> written = BvhFromClip(clip, bvh);
  ASSERT_TRUE(written.ok()) << written.status();
  for (int f = 1; f < frames; ++f) {
    for (int c = 3; c < 9; ++c) {
      const double step = written->motion(f, c) - written->motion(f - 1, c);
      ASSERT_LT(std::abs(step), 4) << "channel " << c << " jumps " << step << " at frame " << f;
    }
  }
  ExpectSameClip(clip, ClipOf(*written), 1e-9);
}

TEST(ClipTest, BvhFromClipTakesOffsetsAndEndSitesFromTheClip) {
  const Bvh bvh = MixedBvh(2, 3);
  Clip clip = ClipOf(bvh);
  clip.skeleton.offsets[2] = Vec3(0, 6, 0);
  for (int f = 0; f < clip.num_frames; ++f) clip.translation(f, 2) = Vec3(0, 6, 0);
  clip.skeleton.end_sites[3] = Vec3(0, 2.5, 0);
  const absl::StatusOr<Bvh> written = BvhFromClip(clip, bvh);
  ASSERT_TRUE(written.ok()) << written.status();
  EXPECT_EQ(written->joints[2].offset, Vec3(0, 6, 0));
  EXPECT_EQ(written->joints[3].end_site_offset, Vec3(0, 2.5, 0));
  EXPECT_DOUBLE_EQ(written->frame_time, 1.0 / 30);
}

TEST(ClipTest, BvhFromClipRejectsALayoutWithOtherJoints) {
  const Bvh bvh = MixedBvh(2, 4);
  const Clip clip = ClipOf(bvh);

  Bvh renamed = bvh;
  renamed.joints[3].name = "Skull";
  EXPECT_TRUE(IsInvalidArgumentMentioning(BvhFromClip(clip, renamed).status(), "'Head'"));
  EXPECT_TRUE(IsInvalidArgumentMentioning(BvhFromClip(clip, renamed).status(), "'Skull'"));

  Bvh shorter = bvh;
  shorter.joints.pop_back();
  EXPECT_TRUE(IsInvalidArgumentMentioning(BvhFromClip(clip, shorter).status(), "'RightLeg'"));

  Bvh longer = bvh;
  longer.joints.push_back(Joint("Tail", 0, Vec3(0, 0, -3), {}));
  EXPECT_TRUE(IsInvalidArgumentMentioning(BvhFromClip(clip, longer).status(), "'Tail'"));

  Bvh reparented = bvh;
  reparented.joints[6].parent = 4;
  EXPECT_TRUE(IsInvalidArgumentMentioning(BvhFromClip(clip, reparented).status(), "'RightLeg'"));
}

TEST(ClipTest, BvhFromClipNeedsNoneOrThreeDistinctRotationAxes) {
  const Bvh bvh = MixedBvh(2, 5);
  const Clip clip = ClipOf(bvh);

  Bvh two = bvh;
  two.joints[1].channels = {C::kYrotation, C::kXrotation};
  const absl::Status status = BvhFromClip(clip, two).status();
  EXPECT_TRUE(IsInvalidArgumentMentioning(status, "'Spine'"));
  EXPECT_TRUE(IsInvalidArgumentMentioning(status, "three distinct axes"));

  Bvh repeated = bvh;
  repeated.joints[1].channels = {C::kYrotation, C::kXrotation, C::kYrotation};
  EXPECT_TRUE(IsInvalidArgumentMentioning(BvhFromClip(clip, repeated).status(), "'Spine'"));

  Bvh four = bvh;
  four.joints[4].channels.push_back(C::kXrotation);
  EXPECT_TRUE(IsInvalidArgumentMentioning(BvhFromClip(clip, four).status(), "'LeftLeg'"));
}

TEST(ClipTest, BvhFromClipRefusesToDropMotion) {
  const Bvh bvh = MixedBvh(3, 6);

  Clip rotated = ClipOf(bvh);
  rotated.rotation(2, 2) = QuatFromAxisAngle(Vec3::UnitX(), 0.1);  // Neck has no channels
  EXPECT_TRUE(IsInvalidArgumentMentioning(BvhFromClip(rotated, bvh).status(), "'Neck'"));

  Clip moved = ClipOf(bvh);
  moved.translation(1, 6).x() += 1;  // RightLeg has only a Y position channel
  EXPECT_TRUE(IsInvalidArgumentMentioning(BvhFromClip(moved, bvh).status(), "'RightLeg'"));

  Clip rounding = ClipOf(bvh);  // numerical noise is not motion
  rounding.rotation(2, 2) = QuatFromAxisAngle(Vec3::UnitX(), 1e-9);
  rounding.translation(1, 6).x() += 1e-9;
  EXPECT_TRUE(BvhFromClip(rounding, bvh).ok());

  Clip moved_y = ClipOf(bvh);
  moved_y.translation(1, 6).y() += 1;  // which it can write
  EXPECT_TRUE(BvhFromClip(moved_y, bvh).ok());
}

TEST(ClipTest, BvhFromClipRejectsInconsistentClips) {
  const Bvh bvh = MixedBvh(3, 6);
  Clip short_clip = ClipOf(bvh);
  short_clip.rotations.pop_back();
  EXPECT_EQ(BvhFromClip(short_clip, bvh).status().code(), absl::StatusCode::kInvalidArgument);

  Clip no_rate = ClipOf(bvh);
  no_rate.frame_rate = 0;
  EXPECT_EQ(BvhFromClip(no_rate, bvh).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ClipTest, ClipFromBvhRejectsWhatAClipCannotHold) {
  const Bvh good = MixedBvh(2, 8);

  Bvh duplicate = good;
  duplicate.joints[5].name = "LeftLeg";
  EXPECT_TRUE(IsInvalidArgumentMentioning(ClipFromBvh(duplicate).status(), "'LeftLeg'"));

  Bvh bad_parent = good;
  bad_parent.joints[4].parent = 5;
  EXPECT_TRUE(IsInvalidArgumentMentioning(ClipFromBvh(bad_parent).status(), "'LeftLeg'"));

  Bvh two_roots = good;
  two_roots.joints[4].parent = -1;
  EXPECT_TRUE(IsInvalidArgumentMentioning(ClipFromBvh(two_roots).status(), "'LeftLeg'"));

  Bvh twice_x = good;
  twice_x.joints[0].channels[1] = C::kXposition;
  EXPECT_TRUE(IsInvalidArgumentMentioning(ClipFromBvh(twice_x).status(), "'Hips'"));

  Bvh nan = good;
  nan.motion(1, 20) = std::nan("");
  EXPECT_TRUE(IsInvalidArgumentMentioning(ClipFromBvh(nan).status(), "'RightLeg'"));

  Bvh wrong_columns = good;
  wrong_columns.motion.conservativeResize(2, good.num_channels() - 1);
  EXPECT_EQ(ClipFromBvh(wrong_columns).status().code(), absl::StatusCode::kInvalidArgument);

  Bvh no_time = good;
  no_time.frame_time = 0;
  EXPECT_EQ(ClipFromBvh(no_time).status().code(), absl::StatusCode::kInvalidArgument);

  EXPECT_EQ(ClipFromBvh(Bvh{}).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ClipTest, ClipFromBvhOfNoFrames) {
  const Bvh bvh = MixedBvh(0, 1);
  const Clip clip = ClipOf(bvh);
  EXPECT_EQ(clip.num_frames, 0);
  EXPECT_EQ(clip.num_joints(), 7);
  const absl::StatusOr<Bvh> written = BvhFromClip(clip, bvh);
  ASSERT_TRUE(written.ok()) << written.status();
  EXPECT_EQ(written->num_frames(), 0);
  EXPECT_EQ(written->num_channels(), bvh.num_channels());
}

TEST(ClipTest, WorldPositionsOfRestClipAccumulateOffsets) {
  const Skeleton skeleton = ClipOf(MixedBvh(1, 1)).skeleton;
  const Clip rest = RestClip(skeleton, 100, 30);  // enough frames to run in parallel
  const std::vector<Vec3> positions = WorldPositions(rest);
  ASSERT_EQ(positions.size(), 100u * 7);
  for (int f = 0; f < 100; ++f) {
    for (int j = 0; j < 7; ++j) {
      Vec3 expected = Vec3::Zero();
      for (int k = j; k >= 0; k = skeleton.parents[k]) expected += skeleton.offsets[k];
      ASSERT_TRUE(positions[f * 7 + j].isApprox(expected, 1e-15)) << f << " " << j;
    }
  }
  EXPECT_TRUE(positions[5].isApprox(Vec3(6, -40, 3)));  // LeftFoot = Hips + LeftLeg + LeftFoot
}

TEST(ClipTest, WorldPositionsMatchForwardKinematicsPerFrame) {
  const Clip clip = ClipOf(MixedBvh(300, 9));
  const std::vector<Vec3> positions = WorldPositions(clip);
  std::vector<Quat> world_rotations(7);
  std::vector<Vec3> world_positions(7);
  for (int f = 0; f < clip.num_frames; ++f) {
    ForwardKinematics(clip.skeleton, &clip.rotations[f * 7], &clip.translations[f * 7],
                      world_rotations.data(), world_positions.data());
    for (int j = 0; j < 7; ++j) ASSERT_LE((positions[f * 7 + j] - world_positions[j]).norm(), 1e-12);
  }
}

TEST(ClipTest, ResampleAtTheSameRateIsACopy) {
  const Clip clip = SmoothClip(20, 30);
  const Clip same = Resample(clip, 30);
  ASSERT_EQ(same.num_frames, clip.num_frames);
  for (std::size_t i = 0; i < clip.rotations.size(); ++i) {
    EXPECT_EQ(same.rotations[i].coeffs(), clip.rotations[i].coeffs());
    EXPECT_EQ(same.translations[i], clip.translations[i]);
  }
}

TEST(ClipTest, ResampleUpAndDownReturnsTheOriginal) {
  const Clip clip = SmoothClip(31, 30);  // one second
  const Clip up = Resample(clip, 60);
  EXPECT_EQ(up.frame_rate, 60);
  EXPECT_EQ(up.num_frames, 61);
  EXPECT_EQ(up.skeleton.names, clip.skeleton.names);
  const Clip down = Resample(up, 30);
  EXPECT_EQ(down.frame_rate, 30);
  ExpectSameClip(clip, down, 1e-9);
  // The in-between frames are halfway, as rotations and as translations.
  for (int j = 0; j < clip.num_joints(); ++j) {
    const Quat& a = clip.rotation(4, j);
    const Quat& b = clip.rotation(5, j);
    const Quat& mid = up.rotation(9, j);
    EXPECT_NEAR(a.angularDistance(mid), b.angularDistance(mid), 1e-12);
    EXPECT_NEAR(a.angularDistance(mid) * 2, a.angularDistance(b), 1e-12);
    EXPECT_TRUE(up.translation(9, j).isApprox(
        (clip.translation(4, j) + clip.translation(5, j)) / 2, 1e-12));
  }
}

TEST(ClipTest, ResampleDownKeepsTheDuration) {
  const Clip at60 = SmoothClip(61, 60);  // 1 s
  const Clip at30 = Resample(at60, 30);
  EXPECT_EQ(at30.num_frames, 31);
  EXPECT_DOUBLE_EQ((at30.num_frames - 1) / at30.frame_rate, 1.0);
  for (int f = 0; f < at30.num_frames; ++f) {
    for (int j = 0; j < at30.num_joints(); ++j) {
      ASSERT_EQ(at30.translation(f, j), at60.translation(2 * f, j));
    }
  }
  // An odd frame count: the last 60 fps frame falls between 30 fps frames and is not reached.
  const Clip odd = Resample(SmoothClip(20, 60), 30);  // 19/60 s
  EXPECT_EQ(odd.num_frames, 10);                       // 0 .. 9/30 s
}

TEST(ClipTest, ResampleToAnUnrelatedRate) {
  const Clip clip = SmoothClip(31, 30);  // 1 s
  const Clip at24 = Resample(clip, 24);
  EXPECT_EQ(at24.num_frames, 25);
  // Frame 1 at 24 fps is at 1/24 s = source frame 1.25.
  for (int j = 0; j < clip.num_joints(); ++j) {
    EXPECT_TRUE(at24.translation(1, j).isApprox(
        0.75 * clip.translation(1, j) + 0.25 * clip.translation(2, j), 1e-12));
    EXPECT_NEAR(clip.rotation(1, j).angularDistance(at24.rotation(1, j)),
                0.25 * clip.rotation(1, j).angularDistance(clip.rotation(2, j)), 1e-12);
  }
  ExpectSameClip(Resample(at24, 30), clip, 0.3);  // only approximately: 24 fps loses detail
}

TEST(ClipTest, ResampleTakesTheShortWayRound) {
  Skeleton skeleton;
  skeleton.names = {"Root"};
  skeleton.parents = {-1};
  skeleton.offsets = {Vec3::Zero()};
  skeleton.has_end_site = {false};
  skeleton.end_sites = {Vec3::Zero()};
  Clip clip = RestClip(skeleton, 2, 10);
  // 170 and 190 degrees about Z, the second stored with the opposite sign.
  clip.rotation(0, 0) = QuatFromAxisAngle(Vec3::UnitZ(), 170 * kDeg);
  clip.rotation(1, 0) = Quat(-QuatFromAxisAngle(Vec3::UnitZ(), 190 * kDeg).coeffs());
  const Clip up = Resample(clip, 20);
  ASSERT_EQ(up.num_frames, 3);
  EXPECT_LE(up.rotation(1, 0).angularDistance(QuatFromAxisAngle(Vec3::UnitZ(), kPi)), 1e-12);
  EXPECT_NEAR(up.rotation(1, 0).norm(), 1, 1e-15);
}

TEST(ClipTest, ResampleOfOneOrNoFrames) {
  const Clip one = SmoothClip(1, 30);
  const Clip up = Resample(one, 120);
  EXPECT_EQ(up.num_frames, 1);
  ExpectSameClip(one, up, 1e-15);
  const Clip none = Resample(SmoothClip(0, 30), 60);
  EXPECT_EQ(none.num_frames, 0);
  EXPECT_TRUE(none.rotations.empty());
  EXPECT_EQ(none.frame_rate, 60);
}

// FrameCodec (frame_format.h): a clip's frames as the wire's values, both formats.

// Every frame of `clip` through `codec`'s Encode, frame-major.
std::vector<double> Encoded(FrameCodec& codec, const Clip& clip) {
  std::vector<double> values(static_cast<std::size_t>(clip.num_frames) * codec.values_per_frame());
  for (int f = 0; f < clip.num_frames; ++f) {
    const absl::Status status = codec.Encode(&clip.rotation(f, 0), &clip.translation(f, 0), clip.skeleton.offsets.data(),
                                             f, &values[static_cast<std::size_t>(f) * codec.values_per_frame()]);
    EXPECT_TRUE(status.ok()) << status;
  }
  return values;
}

TEST(FrameCodecTest, QuaternionsCarryAClipExactly) {
  const Bvh layout = MixedBvh(1, 1);
  const Clip clip = SmoothClip(40, 30);
  FrameCodec codec(layout, FrameFormat::kQuaternions);
  // Hips and RightLeg (a Y position channel) 3 + 4, Spine, Head, LeftLeg, LeftFoot 4, Neck none.
  EXPECT_EQ(codec.values_per_frame(), 2 * 7 + 4 * 4);
  const std::vector<double> values = Encoded(codec, clip);
  Clip back = RestClip(clip.skeleton, clip.num_frames, clip.frame_rate);
  for (int f = 0; f < clip.num_frames; ++f) {
    const double* frame = &values[static_cast<std::size_t>(f) * codec.values_per_frame()];
    ASSERT_TRUE(codec.CheckFrame(frame, f, 0).ok());
    codec.Decode(frame, clip.skeleton.offsets.data(), &back.rotation(f, 0), &back.translation(f, 0));
  }
  ExpectSameClip(back, clip, 1e-12);
  EXPECT_EQ(codec.ValueName(2), "translation z");
  EXPECT_EQ(codec.ValueName(6), "rotation w");
  EXPECT_EQ(codec.ValueName(7), "rotation x");  // Spine's first
  EXPECT_EQ(codec.JointOfValue(7), 1);
  EXPECT_EQ(codec.JointOfValue(11), 3);  // Head's first: Neck has no values
}

TEST(FrameCodecTest, ChannelsAreTheBvhRows) {
  const Bvh bvh = MixedBvh(30, 3);
  FrameCodec codec(bvh, FrameFormat::kChannels);
  ASSERT_EQ(codec.values_per_frame(), bvh.num_channels());
  const Clip clip = ClipOf(bvh);
  const std::vector<double> values = Encoded(codec, clip);
  const absl::StatusOr<Bvh> written = BvhFromClip(clip, bvh);
  ASSERT_TRUE(written.ok()) << written.status();
  for (int f = 0; f < bvh.num_frames(); ++f)
    for (int c = 0; c < bvh.num_channels(); ++c)
      ASSERT_EQ(values[static_cast<std::size_t>(f) * bvh.num_channels() + c], written->motion(f, c)) << f << " " << c;
  EXPECT_EQ(codec.ValueName(3), "Zrotation");
}

TEST(FrameCodecTest, QuaternionsKeepTheirSignFromFrameToFrame) {
  // The spine turns three times round (its quaternion passes through w = 0, where a
  // hemisphere rule, w >= 0, would flip it), given with the sign changed every third frame (q
  // and -q are one rotation: the converter's frames may come either way).
  Clip clip = SmoothClip(200, 30);
  for (int f = 0; f < clip.num_frames; ++f) {
    const Quat q = QuatFromAxisAngle(Vec3::UnitY(), 6 * kPi * f / 199.0);
    clip.rotation(f, 1) = f % 3 == 0 ? Quat(-q.coeffs()) : q;
  }
  FrameCodec codec(MixedBvh(1, 1), FrameFormat::kQuaternions);
  const std::vector<double> values = Encoded(codec, clip);
  const int n = codec.values_per_frame();
  for (int f = 1; f < clip.num_frames; ++f) {
    double dot = 0;
    for (int k = 7; k < 11; ++k) dot += values[f * n + k] * values[(f - 1) * n + k];
    ASSERT_GT(dot, 0.99) << "frame " << f;
  }
}

TEST(FrameCodecTest, CheckFrameNamesTheValueItRefuses) {
  FrameCodec codec(MixedBvh(1, 1), FrameFormat::kQuaternions);
  const Clip clip = SmoothClip(1, 30);
  std::vector<double> values = Encoded(codec, clip);
  ASSERT_TRUE(codec.CheckFrame(values.data(), 0, 0).ok());
  std::vector<double> bad = values;
  bad[1] = std::nan("");
  EXPECT_TRUE(IsInvalidArgumentMentioning(codec.CheckFrame(bad.data(), 3, 90),
                                          "value 91 (frame 3, joint 'Hips' translation y) is nan: values must be finite"));
  bad = values;
  for (int k = 11; k < 15; ++k) bad[k] = 0;  // Head's quaternion
  EXPECT_TRUE(IsInvalidArgumentMentioning(codec.CheckFrame(bad.data(), 0, 0),
                                          "value 11 (frame 0, joint 'Head' rotation x) begins a quaternion of norm 0"));
  bad = values;
  for (int k = 11; k < 15; ++k) bad[k] *= 1.05;
  EXPECT_TRUE(IsInvalidArgumentMentioning(codec.CheckFrame(bad.data(), 0, 0), "expected a unit quaternion"));
  // Within 1 %: normalised.
  for (int k = 11; k < 15; ++k) bad[k] = values[k] * 1.005;
  ASSERT_TRUE(codec.CheckFrame(bad.data(), 0, 0).ok());
  std::vector<Quat> rotations(7);
  std::vector<Vec3> translations(7);
  codec.Decode(bad.data(), clip.skeleton.offsets.data(), rotations.data(), translations.data());
  EXPECT_NEAR(rotations[3].norm(), 1, 1e-15);
  EXPECT_LE(rotations[3].angularDistance(clip.rotation(0, 3)), 1e-12);
}

TEST(FrameCodecTest, EncodeRefusesMotionTheLayoutCannotCarry) {
  Clip clip = SmoothClip(2, 30);
  clip.rotation(1, 2) = QuatFromAxisAngle(Vec3::UnitX(), 0.1);  // Neck has no channels
  FrameCodec codec(MixedBvh(1, 1), FrameFormat::kQuaternions);
  std::vector<double> values(codec.values_per_frame());
  ASSERT_TRUE(codec.Encode(&clip.rotation(0, 0), &clip.translation(0, 0), clip.skeleton.offsets.data(), 0,
                           values.data()).ok());
  EXPECT_TRUE(IsInvalidArgumentMentioning(
      codec.Encode(&clip.rotation(1, 0), &clip.translation(1, 0), clip.skeleton.offsets.data(), 1, values.data()),
      "joint 'Neck' has no rotation channels in the layout but rotates by 5.7"));
  clip.rotation(1, 2) = Quat::Identity();
  clip.translation(1, 2) += Vec3(0, 0, 2);
  EXPECT_TRUE(IsInvalidArgumentMentioning(
      codec.Encode(&clip.rotation(1, 0), &clip.translation(1, 0), clip.skeleton.offsets.data(), 1, values.data()),
      "joint 'Neck' has no position channel in the layout but moves 2 from its offset in frame 1"));
}

}  // namespace
}  // namespace motionstyle
