// Body-part masks (body_mask.h) and what the converter does with them: a style masked out
// entirely gives the source's reconstruction back, a lower-body style leaves the hands where
// the source has them, layered styles meet without a crack at the seam, and a masked stream
// is the offline result. On the bundled model and demo clips: these run in every checkout.
#include "motionstyle/body_mask.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "motionstyle/motion_codec.h"
#include "motionstyle/rig.h"
#include "motionstyle/stream_stylizer.h"
#include "motionstyle/stylizer.h"
#include "streamed.h"
#include "test_data.h"

namespace motionstyle {
namespace {

int JointOf(const Model& model, Role role) {
  RigOptions options;
  options.up = "y";
  options.units = "cm";
  return FindRig(RestClip(model.layout.skeleton, 1, model.layout.frame_rate), options)->joint(role);
}

TEST(BodyMask, PartsTileTheBodyWithASoftSeam) {
  const Model& model = testing::BundledModel();
  const BodyMask lower = *MakeBodyMask(model, "lower-body"), upper = *MakeBodyMask(model, "upper-body");
  const int pelvis = JointOf(model, Role::kPelvis), spine = JointOf(model, Role::kSpine);
  EXPECT_EQ(lower.at(pelvis), 0.5f);  // the seam: half on each side of it
  EXPECT_EQ(upper.at(pelvis), 0.0f);
  EXPECT_EQ(lower.at(spine), 0.0f);
  EXPECT_EQ(upper.at(spine), 0.5f);
  for (Role r : {Role::kLeftFoot, Role::kRightShin}) EXPECT_EQ(lower.at(JointOf(model, r)), 1.0f);
  for (Role r : {Role::kLeftHand, Role::kHead}) EXPECT_EQ(upper.at(JointOf(model, r)), 1.0f);
  for (int j = 0; j < model.layout.skeleton.num_joints(); ++j)
    if (j != pelvis && j != spine) {
      EXPECT_EQ(lower.at(j) + upper.at(j), 1.0f) << model.layout.skeleton.names[j];
    }
  EXPECT_FLOAT_EQ(lower.legs, 1.0f);
  EXPECT_FLOAT_EQ(upper.legs, 0.0f);
  EXPECT_TRUE(MakeBodyMask(model, "")->whole_body());
  EXPECT_TRUE(MakeBodyMask(model, "whole-body")->whole_body());
  // A union of a part and a joint name.
  const BodyMask arm = *MakeBodyMask(model, "left-arm, " + model.layout.skeleton.names[spine]);
  EXPECT_GT(arm.at(spine), 0.0f);
  EXPECT_EQ(arm.at(JointOf(model, Role::kLeftHand)), 1.0f);
  EXPECT_EQ(arm.at(JointOf(model, Role::kRightHand)), 0.0f);
  const auto unknown = MakeBodyMask(model, "legs,torso");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.status().message().find("unknown body part 'torso'"), std::string::npos) << unknown.status();
  EXPECT_NE(unknown.status().message().find("lower-body"), std::string::npos);
}

struct MaskedStylize : ::testing::Test {
  const Model& model = testing::BundledModel();
  const Clip source = testing::ExampleClip("dataset-2_walk_normal_001.bvh");
  const StyleBank elderly = *BuildStyleBank(model, testing::ExampleClip("dataset-2_walk_elderly_009.bvh"));
  const StyleBank active = *BuildStyleBank(model, testing::ExampleClip("dataset-2_walk_active_001.bvh"));
  StylizeOptions NoFeet() const {
    StylizeOptions o;
    o.clean_up_feet = false;  // the feet would be pulled to the floor: these tests read the joints
    return o;
  }
};

// A position relative to the pelvis, in the pelvis's frame.
Vec3 FromPelvis(const Clip& clip, const std::vector<Vec3>& world, int frame, int joint, int pelvis) {
  const int J = clip.num_joints();
  Quat pelvis_rotation = Quat::Identity();
  for (int j = pelvis; j >= 0; j = clip.skeleton.parents[j]) pelvis_rotation = clip.rotation(frame, j) * pelvis_rotation;
  return pelvis_rotation.conjugate() * (world[frame * J + joint] - world[frame * J + pelvis]);
}

TEST_F(MaskedStylize, AStyleMaskedOutEverywhereGivesTheSourcesReconstruction) {
  BodyMask none;
  none.spec = "nothing";
  none.joint_weight.assign(model.layout.skeleton.num_joints(), 0.0f);
  none.legs = 0;
  const StylizedClip out = *Stylize(model, source, {{&elderly, Curve::Constant(1), none}}, NoFeet());
  const Clip reconstruction = *ReconstructClip(model, source);
  ASSERT_EQ(out.clip.num_frames, reconstruction.num_frames);  // the source's own timing
  double rotation = 0, root = 0;
  const int tj = model.layout.trajectory_joint;
  for (int f = 0; f < out.clip.num_frames; ++f) {
    EXPECT_NEAR(out.source_time[f], f / source.frame_rate, 1e-9);
    root = std::max(root, (out.clip.translation(f, tj) - reconstruction.translation(f, tj)).norm());
    for (int j = 0; j < out.clip.num_joints(); ++j)
      rotation = std::max(rotation, out.clip.rotation(f, j).angularDistance(reconstruction.rotation(f, j)));
  }
  std::printf("masked out: largest difference to the reconstruction %.2g rad, root %.2g cm\n", rotation, root);
  EXPECT_LE(rotation, 1e-3);
  EXPECT_LE(root, 0.01);
}

TEST_F(MaskedStylize, ALowerBodyStyleLeavesTheHandsWhereTheSourceHasThem) {
  const StylizedClip out =
      *Stylize(model, source, {{&elderly, Curve::Constant(1), *MakeBodyMask(model, "lower-body")}}, NoFeet());
  const Clip reconstruction = *ReconstructClip(model, source);
  const int pelvis = JointOf(model, Role::kPelvis);
  const std::vector<Vec3> out_world = WorldPositions(out.clip), rec_world = WorldPositions(reconstruction);
  double hands = 0, feet = 0;
  for (int f = 0; f < out.clip.num_frames; ++f) {
    // The reconstruction at the source time this output frame shows.
    const double s = std::min(out.source_time[f] * source.frame_rate, reconstruction.num_frames - 1.0);
    const int a = static_cast<int>(s), b = std::min(a + 1, reconstruction.num_frames - 1);
    const double w = s - a;
    for (Role r : {Role::kLeftHand, Role::kRightHand, Role::kLeftFoot, Role::kRightFoot}) {
      const int j = JointOf(model, r);
      const Vec3 want = (1 - w) * FromPelvis(reconstruction, rec_world, a, j, pelvis) +
                        w * FromPelvis(reconstruction, rec_world, b, j, pelvis);
      const double d = (FromPelvis(out.clip, out_world, f, j, pelvis) - want).norm();
      (r == Role::kLeftHand || r == Role::kRightHand ? hands : feet) = std::max(r == Role::kLeftHand || r == Role::kRightHand ? hands : feet, d);
    }
  }
  std::printf("lower-body elderly: hands within %.2f cm of the source's, feet up to %.1f cm away; stretch %.2f\n",
              hands, feet, out.mean_stretch);
  EXPECT_LE(hands, 1.0);
  EXPECT_GT(feet, 5.0);                              // the legs took the style
  EXPECT_GT(std::abs(out.mean_stretch - 1.0), 0.05);  // and its timing
}

// Largest frame-to-frame rotation change of one joint.
double LargestTurn(const Clip& clip, int joint) {
  double m = 0;
  for (int f = 1; f < clip.num_frames; ++f) m = std::max(m, clip.rotation(f, joint).angularDistance(clip.rotation(f - 1, joint)));
  return m;
}

TEST_F(MaskedStylize, LayeredStylesMeetWithoutAJumpAtTheSeam) {
  const StylizedClip layered = *Stylize(model, source,
                                        {{&elderly, Curve::Constant(1), *MakeBodyMask(model, "lower-body")},
                                         {&active, Curve::Constant(1), *MakeBodyMask(model, "upper-body")}},
                                        NoFeet());
  const StylizedClip a = *Stylize(model, source, {{&elderly}}, NoFeet());
  const StylizedClip b = *Stylize(model, source, {{&active}}, NoFeet());
  for (Role r : {Role::kPelvis, Role::kSpine, Role::kChest}) {
    const int j = JointOf(model, r);
    const double seam = LargestTurn(layered.clip, j), alone = std::max(LargestTurn(a.clip, j), LargestTurn(b.clip, j));
    std::printf("%s: largest change a frame %.3f rad layered, %.3f in either style alone\n",
                model.layout.skeleton.names[j].c_str(), seam, alone);
    EXPECT_LE(seam, 1.5 * alone) << model.layout.skeleton.names[j];
  }
  // The timing is the legs' style's (elderly), not the blend of both.
  EXPECT_NEAR(layered.mean_stretch, a.mean_stretch, 0.02);
}

// The masked core is one too: a stream given the source's statistics is the offline result.
TEST_F(MaskedStylize, AMaskedStreamIsTheOfflineResult) {
  testing::ExpectStreamIsOffline(model, source,
                                 {{&elderly, Curve::Constant(1), *MakeBodyMask(model, "legs")},
                                  {&active, Curve::Constant(1), *MakeBodyMask(model, "arms")}});
}

// Live: a stream starts with the style on the upper body only and ramps to the whole body
// over 2 s; the legs follow without a jump, and before the ramp they are the source's.
TEST_F(MaskedStylize, AMaskRampsLiveFromTheUpperBodyToTheWholeBody) {
  StreamOptions options;
  options.clean_up_feet = false;
  auto plain = *StreamStylizer::Create(model, {&elderly}, {1.0}, options);
  EXPECT_EQ(plain->SetMasks({*MakeBodyMask(model, "upper-body")}, 1).code(), absl::StatusCode::kFailedPrecondition);
  auto stream = *StreamStylizer::Create(model, {{&elderly, Curve::Constant(1), *MakeBodyMask(model, "upper-body")}},
                                        Curve::Constant(1), options);
  EXPECT_EQ(stream->SetMasks({}, 1).code(), absl::StatusCode::kInvalidArgument);
  std::vector<StreamFrame> frames;
  const int ramp_at = 90;
  for (int f = 0; f < source.num_frames; ++f) {
    if (f == ramp_at) {
      ASSERT_TRUE(stream->SetMasks({*MakeBodyMask(model, "whole-body")}, 2.0).ok());
    }
    ASSERT_TRUE(stream->Push(SubClip(source, f, f + 1), &frames).ok());
  }
  stream->Finish(&frames);
  const int knee = JointOf(model, Role::kLeftShin);
  const Clip reconstruction = *ReconstructClip(model, source);
  double before = 0, largest = 0, source_largest = 0;
  for (std::size_t t = 0; t < frames.size(); ++t) {
    const double s = frames[t].source_time * source.frame_rate;
    if (s < ramp_at - 1) {
      const int a = static_cast<int>(std::lround(s));
      if (std::abs(s - a) < 1e-6) before = std::max(before, frames[t].rotations[knee].angularDistance(reconstruction.rotation(a, knee)));
    }
    if (t > 0) largest = std::max(largest, frames[t].rotations[knee].angularDistance(frames[t - 1].rotations[knee]));
  }
  for (int f = 1; f < source.num_frames; ++f)
    source_largest = std::max(source_largest, source.rotation(f, knee).angularDistance(source.rotation(f - 1, knee)));
  std::printf("knee before the ramp: %.2g rad from the source's reconstruction; largest change a frame %.3f rad "
              "(source %.3f)\n", before, largest, source_largest);
  EXPECT_LE(before, 1e-3);
  EXPECT_LE(largest, 1.5 * source_largest);
}

// A masked stream that runs on (the demo walk looped 15 times, 4,000 frames), with a style
// added and the parts changed on the way, holds bounded memory.
TEST_F(MaskedStylize, AnEndlessMaskedStreamKeepsItsMemoryBounded) {
  auto stream = *StreamStylizer::Create(model,
                                        {{&elderly, Curve::Constant(1), *MakeBodyMask(model, "lower-body")},
                                         {&active, Curve::Constant(1), *MakeBodyMask(model, "upper-body")}},
                                        Curve::Constant(1), StreamOptions());
  std::vector<StreamFrame> frames;
  std::size_t memory_early = 0, memory_peak = 0;
  for (int loop = 0; loop < 15; ++loop) {
    if (loop == 5) {
      const int added = stream->AddStyle(&elderly);
      ASSERT_TRUE(stream->SetWeights({1, 1, 1}, 1).ok());
      ASSERT_EQ(added, 2);
    }
    if (loop == 8) {
      ASSERT_TRUE(stream->SetMasks({*MakeBodyMask(model, "legs"), *MakeBodyMask(model, "arms"), BodyMask()}, 2).ok());
    }
    for (int f = 0; f < source.num_frames; f += 8) {
      frames.clear();
      ASSERT_TRUE(stream->Push(SubClip(source, f, std::min(source.num_frames, f + 8)), &frames).ok());
      for (const StreamFrame& frame : frames)
        for (const Quat& q : frame.rotations) ASSERT_TRUE(q.coeffs().allFinite());
    }
    if (loop == 6) memory_early = stream->MemoryBytes();
    if (loop > 6) memory_peak = std::max(memory_peak, stream->MemoryBytes());
  }
  std::printf("masked stream, 4,095 frames: memory %zu bytes after 1,900, at most %zu later\n", memory_early,
              memory_peak);
  EXPECT_LE(memory_peak, memory_early * 1.2 + 4096);
}

}  // namespace
}  // namespace motionstyle

namespace motionstyle {
namespace {

// Parts mean the same on another tool's rig (what render --parts draws): on every humanoid of
// the shared rigs folder, lower-body takes the thighs and not the hands, arms the reverse.
TEST(BodyMask, PartsFollowTheRolesOfAnyRig) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  int rigs = 0;
  for (const std::string& path : testing::RigBvhFiles()) {
    const Clip clip = testing::ReadTestClip(path);
    auto rig = FindRig(clip);
    if (!rig.ok() || rig->joint(Role::kLeftHand) < 0) continue;  // no humanoid, or no hands to read
    ++rigs;
    const BodyMask lower = *MakeBodyMask(clip.skeleton, *rig, "lower-body");
    const BodyMask arms = *MakeBodyMask(clip.skeleton, *rig, "arms");
    for (Role r : {Role::kLeftThigh, Role::kRightShin}) {
      EXPECT_EQ(lower.at(rig->joint(r)), 1.0f) << path;
      EXPECT_EQ(arms.at(rig->joint(r)), 0.0f) << path;
    }
    for (Role r : {Role::kLeftHand, Role::kRightForearm}) {
      EXPECT_EQ(lower.at(rig->joint(r)), 0.0f) << path;
      EXPECT_EQ(arms.at(rig->joint(r)), 1.0f) << path;
    }
  }
  EXPECT_GE(rigs, 5);
}

}  // namespace
}  // namespace motionstyle
