// Rigs from other tools (../shared/data/rigs): every humanoid maps, the round trip through
// the model's skeleton keeps the motion, and a walk on one tool's rig stylised by a walk on
// another comes out on the first rig, with its bones, floor and the style's cadence. Each
// test prints the per-rig figures bench/RESULTS.md quotes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "motionstyle/gait.h"
#include "motionstyle/metrics.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/motion_codec.h"
#include "motionstyle/retarget.h"
#include "motionstyle/style_bank.h"
#include "motionstyle/stylizer.h"
#include "test_data.h"

namespace motionstyle {
namespace {

std::string Name(const std::string& path) { return std::filesystem::path(path).stem().string(); }

std::string RigFile(const std::string& name) { return testing::DataDir() + "/rigs/" + name + ".bvh"; }

// Mean distance of the mapped joints' world positions of two clips on one skeleton.
double MappedJointError(const Clip& a, const Clip& b, const Rig& rig) {
  const std::vector<Vec3> pa = WorldPositions(a), pb = WorldPositions(b);
  double sum = 0;
  int n = 0;
  for (int f = 0; f < a.num_frames; ++f)
    for (int j : rig.joints)
      if (j >= 0) sum += (pa[f * a.num_joints() + j] - pb[f * b.num_joints() + j]).norm(), ++n;
  return sum / n;
}

TEST(RigRealDataTest, EveryHumanoidRigMaps) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const std::vector<std::string> files = testing::RigBvhFiles();
  ASSERT_GE(files.size(), 12u) << "expected the twelve rigs in " << testing::DataDir() << "/rigs";
  for (const std::string& path : files) {
    const Clip clip = testing::ReadTestClip(path);
    auto rig = FindRig(clip);
    ASSERT_TRUE(rig.ok()) << path << ": " << rig.status();
    std::printf("%s (%d joints)\n%s\n", Name(path).c_str(), clip.num_joints(), DescribeRig(clip.skeleton, *rig).c_str());
    EXPECT_NE(rig->convention, "structural") << path << ": a known convention should name it";
  }
}

TEST(RigRealDataTest, RoundTripThroughTheModelSkeletonKeepsTheMotion) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model& model = testing::BundledModel();
  std::printf("round trip rig -> model -> rig: mean mapped-joint error / leg length\n");
  for (const std::string& path : testing::RigBvhFiles()) {
    const Clip clip = testing::ReadTestClip(path);
    auto binding = BindRig(model, clip);
    ASSERT_TRUE(binding.ok()) << path << ": " << binding.status();
    ASSERT_TRUE(binding->retargeted);
    const Clip on_model = ToModelRig(*binding, clip);
    ASSERT_EQ(on_model.num_joints(), model.layout.skeleton.num_joints());
    const Clip back = FromModelRig(*binding, on_model, clip, {});
    // Every rotation a unit quaternion, both ways (a bone of no length once made them not).
    for (const Clip* c : {&on_model, &back})
      for (const Quat& q : c->rotations) ASSERT_NEAR(q.norm(), 1, 1e-9) << path;
    ASSERT_EQ(back.num_frames, clip.num_frames);
    const Rig& rig = binding->user.rig;
    const double error = MappedJointError(clip, back, rig) / rig.leg_length;
    std::printf("  %-40s %.4f %%\n", Name(path).c_str(), 100 * error);
    EXPECT_LT(error, 0.02) << path;
    // Joints no role maps keep the source's own rotations exactly (no time warp here).
    for (int j = 0; j < clip.num_joints(); ++j) {
      if (std::find(rig.joints.begin(), rig.joints.end(), j) != rig.joints.end()) continue;
      // Retargeting sets two kinds of unmapped joint itself: those inside the trunk (from the
      // pelvis up to the neck or head, which share the trunk's turn) and those above the
      // pelvis (at rest, their motion folded into it). Every other one keeps the source's.
      const std::vector<int>& parents = clip.skeleton.parents;
      const int top = rig.joint(Role::kHead) >= 0 ? rig.joint(Role::kHead) : rig.joint(Role::kNeck);
      bool set_by_retargeting = false;
      for (int k = top; k >= 0; k = parents[k]) set_by_retargeting |= k == j;
      if (set_by_retargeting) continue;
      for (int f = 0; f < clip.num_frames; ++f)
        ASSERT_LT(back.rotation(f, j).angularDistance(clip.rotation(f, j)), 1e-9) << path << " " << clip.skeleton.names[j];
    }
  }
}

// A real walk moved onto each rig and back is what the model reconstructs as well as the
// walk itself: the mapping keeps what the model reads. (The rigs' own motion, other actors
// and capture systems, is printed beside it: how well the bundled model knows it.)
TEST(RigRealDataTest, AWalkThroughEveryRigReconstructsAsWell) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model& model = testing::BundledModel();
  std::string walk_path;
  for (const std::string& f : testing::RealBvhFiles("dataset-2"))
    if (Name(f).rfind("dataset-2_walk_normal_", 0) == 0) { walk_path = f; break; }
  const Clip walk = testing::ReadTestClip(walk_path);
  const RigPose model_pose = *ModelRigPose(model);
  const double direct = MeanJointPositionError(model.layout, walk, *ReconstructClip(model, walk));
  std::printf("reconstruction error (cm): the walk on the bundled rig %.3f\n", direct);
  std::printf("  %-34s %14s %14s\n", "rig", "walk via rig", "rig's own");
  for (const std::string& path : testing::RigBvhFiles()) {
    const Clip rig_clip = testing::ReadTestClip(path);
    auto binding = BindRig(model, rig_clip);
    ASSERT_TRUE(binding.ok()) << binding.status();
    const Clip on_rig = Retarget(walk, model_pose, 0, binding->user, binding->user_floor);
    const Clip back = ToModelRig(*binding, on_rig);
    const double via = MeanJointPositionError(model.layout, back, *ReconstructClip(model, back));
    const Clip own = Resample(ToModelRig(*binding, rig_clip), model.layout.frame_rate);
    const double own_error =
        own.num_frames >= 16 ? MeanJointPositionError(model.layout, own, *ReconstructClip(model, own)) : NAN;
    // A rig without toes cannot carry the toes' motion: the model's rest in their reference pose.
    const bool toes = binding->user.rig.joint(Role::kLeftToe) >= 0 && binding->user.rig.joint(Role::kRightToe) >= 0;
    std::printf("  %-34s %14.3f %14.2f%s\n", Name(path).c_str(), via, own_error, toes ? "" : "  (no toes)");
    EXPECT_LT(via, (toes ? 1.2 : 2.0) * direct) << path;
  }
}

TEST(RigRealDataTest, TheBundledRigPassesThroughUntouched) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const std::string path = testing::RealBvhFiles("dataset-2").front();
  const Clip clip = testing::ReadTestClip(path);
  auto binding = BindRig(testing::BundledModel(), clip);
  ASSERT_TRUE(binding.ok()) << binding.status();
  EXPECT_FALSE(binding->retargeted);
  const Clip on_model = ToModelRig(*binding, clip);
  EXPECT_EQ(on_model.rotations, clip.rotations);
  EXPECT_EQ(on_model.translations, clip.translations);
}

// A CMU walk stylised by an active Bandai walk moved onto the Mixamo rig: the output is on
// the CMU rig, and its cadence moves toward the style's.
TEST(RigRealDataTest, StylisedOutputLandsOnTheUsersRig) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model& model = testing::BundledModel();
  // The style: a real active walk on the bundled rig, moved onto the Mixamo rig first, so
  // that neither clip is on the model's skeleton.
  std::string style_path;
  for (const std::string& f : testing::RealBvhFiles("dataset-2"))
    if (Name(f).rfind("dataset-2_walk_active_", 0) == 0) { style_path = f; break; }
  ASSERT_FALSE(style_path.empty());
  const Clip bandai_style = testing::ReadTestClip(style_path);
  const Clip mixamo = testing::ReadTestClip(RigFile("bvh-python__test_freebvh"));
  auto mixamo_binding = BindRig(model, mixamo);
  ASSERT_TRUE(mixamo_binding.ok()) << mixamo_binding.status();
  const Clip style = Retarget(bandai_style, *ModelRigPose(model), 0, mixamo_binding->user, mixamo_binding->user_floor);

  auto style_binding = BindRig(model, style);
  ASSERT_TRUE(style_binding.ok()) << style_binding.status();
  ASSERT_TRUE(style_binding->retargeted);
  auto bank = BuildStyleBank(model, ToModelRig(*style_binding, style));
  ASSERT_TRUE(bank.ok()) << bank.status();
  const double style_cadence = Cadence(model.layout, Resample(bandai_style, 30));

  std::printf("stylised on the user's rig (style: %s on the Mixamo rig, cadence %.2f steps/s)\n", Name(style_path).c_str(),
              style_cadence);
  std::printf("  %-34s %8s %8s %8s %10s %10s %8s\n", "source", "cadence", "output", "bone err", "skating", "output",
              "floor cm");
  for (const char* name : {"pybvh-cmu__cmu_12_01_walk", "video2bvh__cxk", "mass__walk", "pybvh-zup__bvh_example",
                           "bvh-python__test_mocapbank"}) {
    const Clip source = testing::ReadTestClip(RigFile(name));
    auto binding = BindRig(model, source);
    ASSERT_TRUE(binding.ok()) << name << ": " << binding.status();
    const Clip on_model = ToModelRig(*binding, source);
    auto result = Stylize(model, on_model, {{&*bank, Curve::Constant(1)}}, StylizeOptions{});
    ASSERT_TRUE(result.ok()) << name << ": " << result.status();
    const Clip out = FromModelRig(*binding, result->clip, source, result->source_time);
    // Same hierarchy and offsets: bone lengths exact.
    ASSERT_EQ(out.skeleton.names, source.skeleton.names);
    ASSERT_EQ(out.skeleton.parents, source.skeleton.parents);
    const double bone_error = MaxBoneLengthError(out, source);
    EXPECT_LT(bone_error, 1e-9 * binding->user.rig.leg_length) << name;
    EXPECT_TRUE(AllFinite(out)) << name;
    // Feet on the input's floor (in cm through the rig's units). Skating and cadence are
    // read on the model's skeleton, through the roles (cm, +Y up, whatever the rig's units).
    const RigPose& pose = binding->user;
    const double floor_gap = std::abs(FloorHeight(out, pose) - binding->user_floor) * pose.rig.cm_per_unit;
    const Clip out_on_model = ToModelRig(*binding, out);
    const double source_cadence = Cadence(model.layout, Resample(on_model, 30));
    const double out_cadence = Cadence(model.layout, Resample(out_on_model, 30));
    std::printf("  %-34s %8.2f %8.2f %8.1e %10.1f %10.1f %8.2f\n", name, source_cadence, out_cadence, bone_error,
                FootSkating(model.layout, on_model), FootSkating(model.layout, out_on_model), floor_gap);
    const bool walk = std::string(name).find("walk") != std::string::npos;
    if (walk) {
      EXPECT_LT(floor_gap, 5.0) << name << ": the output's floor is off the input's by " << floor_gap << " cm";
    }
    if (std::string(name) == "pybvh-cmu__cmu_12_01_walk") {
      ASSERT_GT(source_cadence, 0);
      EXPECT_GT(out_cadence, source_cadence + 0.5 * (style_cadence - source_cadence) - 1e-9)
          << "the cadence should move at least half way toward the style's";
    }
  }
}

// The height a clip's feet stand at: the median over frames of its lowest mapped foot or toe
// joint, in the common frame. Unlike FloorHeight (the lowest of the whole clip) one frame's
// dip does not move it.
double StanceHeight(const Clip& clip, const RigPose& pose) {
  FootHeights heights(pose);
  std::vector<double> lowest;
  for (int f = 0; f < clip.num_frames; ++f) lowest.push_back(heights.Lowest(clip, f));
  std::nth_element(lowest.begin(), lowest.begin() + lowest.size() / 2, lowest.end());
  return lowest[lowest.size() / 2];
}

// The common case: a walk on the user's rig stylised by a style clip of the bundled library
// (on the model's own skeleton, not retargeted). Where the output's feet stand against the
// input's, in cm: within a centimetre, on the bundled rig and through a rig (model_rig.h
// FromModelRig follows the input's floor; before it the CMU walk stood 3.2 cm low), 2.5 cm
// for the clips of about a second or less (the HumanIK walk, 1.1 s; MakeHuman's, 0.6 s),
// which end before the following settles.
TEST(RigRealDataTest, FeetStayNearTheInputsFloorWithABundledStyle) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model& model = testing::BundledModel();
  std::string style_path, walk_path;
  for (const std::string& f : testing::RealBvhFiles("dataset-2")) {
    if (style_path.empty() && Name(f).rfind("dataset-2_walk_active_", 0) == 0) style_path = f;
    if (walk_path.empty() && Name(f).rfind("dataset-2_walk_normal_", 0) == 0) walk_path = f;
  }
  ASSERT_FALSE(style_path.empty() || walk_path.empty());
  auto bank = BuildStyleBank(model, testing::ReadTestClip(style_path));
  ASSERT_TRUE(bank.ok()) << bank.status();
  std::printf("feet against the input's floor, style %s on the bundled rig (cm; output minus input)\n",
              Name(style_path).c_str());
  std::printf("  %-34s %16s %16s\n", "source", "lowest frame", "median stance");
  for (const std::string& path : {walk_path, RigFile("pybvh-cmu__cmu_12_01_walk"), RigFile("mass__walk"),
                                  RigFile("makehuman__walk1")}) {
    const Clip source = testing::ReadTestClip(path);
    auto binding = BindRig(model, source);
    ASSERT_TRUE(binding.ok()) << path << ": " << binding.status();
    auto result = Stylize(model, Resample(ToModelRig(*binding, source), model.layout.frame_rate),
                          {{&*bank, Curve::Constant(1)}}, StylizeOptions{});
    ASSERT_TRUE(result.ok()) << path << ": " << result.status();
    const Clip out = FromModelRig(*binding, result->clip, source, result->source_time);
    const RigPose pose = binding->retargeted ? binding->user : *ModelRigPose(model);
    const double cm = pose.rig.cm_per_unit;
    const double lowest = (FloorHeight(out, pose) - FloorHeight(source, pose)) * cm;
    const double stance = (StanceHeight(out, pose) - StanceHeight(source, pose)) * cm;
    std::printf("  %-34s %16.2f %16.2f\n", Name(path).c_str(), lowest, stance);
    EXPECT_GT(lowest, -4.0) << path << ": a frame's foot goes this far under the input's floor";
    EXPECT_LT(std::abs(stance), source.num_frames >= 2 * source.frame_rate ? 1.0 : 2.5)
        << path << ": the output stands off the input's floor";
  }
}

// Rig to rig (`motionstyle retarget --to-rig`): walks of three tools onto one another's
// rigs and three more. Where the result's feet stand (the median of its lowest foot) above
// the target's floor, against where the input's stood above its own, in cm: within 2.5.
// Before RigToRig moved the lowest foot onto the target's floor, up to 14 cm above it or 3 cm
// under (printed as "plain").
TEST(RigRealDataTest, RigToRigStandsOnTheTargetsFloor) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model& model = testing::BundledModel();
  const char* const walks[] = {"pybvh-cmu__cmu_12_01_walk", "mass__walk", "makehuman__walk1"};
  const char* const targets[] = {"pybvh-cmu__cmu_12_01_walk", "mass__walk", "makehuman__walk1",
                                 "pybvh-zup__bvh_example", "video2bvh__cxk", "bvhio__example"};
  std::printf("rig to rig: stance above the target's floor less the input's above its own (cm)\n");
  std::printf("  %-28s %-28s %8s %8s\n", "input", "target", "plain", "now");
  for (const char* walk : walks) {
    const Clip in = testing::ReadTestClip(RigFile(walk));
    auto from = BindRig(model, in);
    ASSERT_TRUE(from.ok()) << walk << ": " << from.status();
    const double input_stance = (StanceHeight(in, from->user) - from->user_floor) * from->user.rig.cm_per_unit;
    for (const char* name : targets) {
      if (std::string(name) == walk) continue;
      auto to = BindRig(model, testing::ReadTestClip(RigFile(name)));
      ASSERT_TRUE(to.ok()) << name << ": " << to.status();
      const Clip out = RigToRig(*from, *to, in);
      const Clip plain = Retarget(ToModelRig(*from, in), to->model, to->model_floor, to->user, to->user_floor);
      const double cm = to->user.rig.cm_per_unit;
      const double now = (StanceHeight(out, to->user) - to->user_floor) * cm - input_stance;
      std::printf("  %-28s %-28s %8.2f %8.2f\n", walk, name,
                  (StanceHeight(plain, to->user) - to->user_floor) * cm - input_stance, now);
      EXPECT_NEAR(FloorHeight(out, to->user), to->user_floor, 1e-9 / cm) << walk << " onto " << name;
      EXPECT_LT(std::abs(now), 2.5) << walk << " onto " << name << ": the result stands off the target's floor";
    }
  }
}

}  // namespace
}  // namespace motionstyle
