// Rigs without the real data: naming conventions with namespaces, the structural fallback,
// non-humanoids refused with the missing roles named, rig maps, and the same motion in
// another up axis and unit coming out in its own axis and unit.
#include "motionstyle/rig.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "motionstyle/model_rig.h"
#include "motionstyle/retarget.h"
#include "motionstyle/rig_stream.h"
#include "motionstyle/synthetic_motion.h"
#include "test_data.h"

namespace motionstyle {
namespace {

Clip Walk(int frames = 90) {
  SyntheticWalk walk;
  walk.frames = frames;
  return MakeSyntheticWalk(walk);
}

Clip Renamed(Clip clip, const std::map<std::string, std::string>& names, const std::string& prefix = "") {
  for (std::string& name : clip.skeleton.names) {
    const auto it = names.find(name);
    name = prefix + (it != names.end() ? it->second : name);
  }
  return clip;
}

const std::map<std::string, std::string> kMixamo = {
    {"Hips", "Hips"}, {"Spine", "Spine"}, {"Chest", "Spine2"}, {"Neck", "Neck"}, {"Head", "Head"},
    {"Shoulder_L", "LeftArm"}, {"Elbow_L", "LeftForeArm"}, {"Hand_L", "LeftHand"},
    {"Shoulder_R", "RightArm"}, {"Elbow_R", "RightForeArm"}, {"Hand_R", "RightHand"},
    {"UpperLeg_L", "LeftUpLeg"}, {"LowerLeg_L", "LeftLeg"}, {"Foot_L", "LeftFoot"},
    {"UpperLeg_R", "RightUpLeg"}, {"LowerLeg_R", "RightLeg"}, {"Foot_R", "RightFoot"}};

TEST(RigTest, NamingConventionWithANamespace) {
  const Clip clip = Renamed(Walk(), kMixamo, "mixamorig7:");
  auto rig = FindRig(clip);
  ASSERT_TRUE(rig.ok()) << rig.status();
  std::printf("%s", DescribeRig(clip.skeleton, *rig).c_str());
  EXPECT_EQ(rig->convention, "cmu/mixamo/humanik");
  EXPECT_EQ(clip.skeleton.names[rig->joint(Role::kLeftThigh)], "mixamorig7:LeftUpLeg");
  EXPECT_EQ(clip.skeleton.names[rig->joint(Role::kRightForearm)], "mixamorig7:RightForeArm");
  EXPECT_EQ(clip.skeleton.names[rig->joint(Role::kChest)], "mixamorig7:Spine2");
  EXPECT_EQ(clip.skeleton.names[rig->joint(Role::kPelvis)], "mixamorig7:Hips");
  EXPECT_EQ(rig->joint(Role::kLeftToe), -1);
  EXPECT_EQ(rig->units, "cm");
  EXPECT_EQ(rig->up, "+y");
}

TEST(RigTest, OtherConventions) {
  const std::map<std::string, std::string> unreal = {
      {"Hips", "pelvis"}, {"Spine", "spine_01"}, {"Chest", "spine_03"}, {"Neck", "neck_01"}, {"Head", "head"},
      {"Shoulder_L", "upperarm_l"}, {"Elbow_L", "lowerarm_l"}, {"Hand_L", "hand_l"},
      {"Shoulder_R", "upperarm_r"}, {"Elbow_R", "lowerarm_r"}, {"Hand_R", "hand_r"},
      {"UpperLeg_L", "thigh_l"}, {"LowerLeg_L", "calf_l"}, {"Foot_L", "foot_l"},
      {"UpperLeg_R", "thigh_r"}, {"LowerLeg_R", "calf_r"}, {"Foot_R", "foot_r"}};
  auto rig = FindRig(Renamed(Walk(), unreal));
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_EQ(rig->convention, "unreal");
  const std::map<std::string, std::string> second_life = {
      {"Hips", "hip"}, {"Spine", "abdomen"}, {"Chest", "chest"}, {"Neck", "neck"}, {"Head", "head"},
      {"Shoulder_L", "lShldr"}, {"Elbow_L", "lForeArm"}, {"Hand_L", "lHand"},
      {"Shoulder_R", "rShldr"}, {"Elbow_R", "rForeArm"}, {"Hand_R", "rHand"},
      {"UpperLeg_L", "lThigh"}, {"LowerLeg_L", "lShin"}, {"Foot_L", "lFoot"},
      {"UpperLeg_R", "rThigh"}, {"LowerLeg_R", "rShin"}, {"Foot_R", "rFoot"}};
  rig = FindRig(Renamed(Walk(), second_life));
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_EQ(rig->convention, "secondlife/daz");
  const Clip sl = Renamed(Walk(), second_life);
  EXPECT_EQ(sl.skeleton.names[rig->joint(Role::kRightShin)], "rShin");
}

TEST(RigTest, StructuralFallbackFindsTheLimbsAndSides) {
  // The synthetic skeleton's arm is Shoulder/Elbow/Hand, which no convention names whole.
  const Clip clip = Walk();
  auto rig = FindRig(clip);
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_EQ(rig->convention, "structural");
  const Skeleton& s = clip.skeleton;
  EXPECT_EQ(s.names[rig->joint(Role::kLeftThigh)], "UpperLeg_L");
  EXPECT_EQ(s.names[rig->joint(Role::kRightFoot)], "Foot_R");
  EXPECT_EQ(s.names[rig->joint(Role::kLeftUpperArm)], "Shoulder_L");
  EXPECT_EQ(s.names[rig->joint(Role::kRightHand)], "Hand_R");
  EXPECT_EQ(s.names[rig->joint(Role::kChest)], "Chest");
  // Without names that say the side, the feet's direction does.
  std::map<std::string, std::string> anonymous;
  int i = 0;
  for (const std::string& name : s.names) anonymous[name] = "j" + std::to_string(i++);
  const Clip unnamed = Renamed(clip, anonymous);
  rig = FindRig(unnamed);
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_EQ(rig->convention, "structural");
  EXPECT_EQ(rig->joint(Role::kLeftThigh), s.Find("UpperLeg_L"));
  EXPECT_EQ(rig->joint(Role::kLeftUpperArm), s.Find("Shoulder_L"));
}

// A skeleton from (name, parent, offset) rows, standing still for a few frames.
Clip Still(const std::vector<std::tuple<std::string, int, Vec3>>& joints) {
  Skeleton s;
  for (const auto& [name, parent, offset] : joints) {
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.offsets.push_back(offset);
    s.has_end_site.push_back(false);
    s.end_sites.push_back(Vec3::Zero());
  }
  return RestClip(s, 10, 30);
}

TEST(RigTest, NonHumanoidsAreRefusedNamingTheMissingRoles) {
  // A snake: one chain.
  std::vector<std::tuple<std::string, int, Vec3>> snake;
  for (int i = 0; i < 12; ++i) snake.emplace_back("segment" + std::to_string(i), i - 1, Vec3(0, 0, i == 0 ? 0 : 10));
  auto rig = FindRig(Still(snake));
  ASSERT_FALSE(rig.ok());
  EXPECT_EQ(rig.status().code(), absl::StatusCode::kInvalidArgument);
  {
    const std::string m(rig.status().message());
    EXPECT_NE(m.find("not a humanoid skeleton: no joint for pelvis, spine, left_upper_arm"), std::string::npos) << m;
    EXPECT_NE(m.find("left_thigh"), std::string::npos) << m;
  }
  // A quadruped: four legs hanging from a horizontal spine, a tail and a neck.
  std::vector<std::tuple<std::string, int, Vec3>> dog = {
      {"body", -1, Vec3(0, 60, 0)}, {"back", 0, Vec3(0, 0, 20)}, {"front", 1, Vec3(0, 0, 25)},
      {"neck", 2, Vec3(0, 15, 10)}, {"skull", 3, Vec3(0, 5, 10)},
  };
  for (const char* side : {"a", "b"}) {
    const double x = side[0] == 'a' ? 8 : -8;
    const int base = static_cast<int>(dog.size());
    dog.push_back({std::string("hind_") + side, 0, Vec3(x, 0, 0)});
    dog.push_back({std::string("hind_knee_") + side, base, Vec3(0, -28, 0)});
    dog.push_back({std::string("hind_paw_") + side, base + 1, Vec3(0, -28, 0)});
    dog.push_back({std::string("hind_claw_") + side, base + 2, Vec3(0, -4, 4)});
    dog.push_back({std::string("fore_") + side, 2, Vec3(x, 0, 0)});
    dog.push_back({std::string("fore_knee_") + side, base + 4, Vec3(0, -28, 0)});
    dog.push_back({std::string("fore_paw_") + side, base + 5, Vec3(0, -28, 0)});
  }
  dog.push_back({"tail", 0, Vec3(0, 0, -10)});
  dog.push_back({"tail_tip", static_cast<int>(dog.size()) - 1, Vec3(0, 0, -20)});
  rig = FindRig(Still(dog));
  ASSERT_FALSE(rig.ok());
  const std::string m(rig.status().message());
  EXPECT_NE(m.find("not a humanoid skeleton"), std::string::npos) << m;
  EXPECT_NE(m.find("left_thigh"), std::string::npos) << m;
  EXPECT_NE(m.find("does not stand like a person"), std::string::npos) << m;
  // The same refusal through the edge every program uses.
  auto binding = BindRig(testing::BundledModel(), Still(dog));
  ASSERT_FALSE(binding.ok());
  EXPECT_NE(std::string(binding.status().message()).find("not a humanoid"), std::string::npos);
}

// Found by the request fuzzer: a pelvis with a spine, arms and a neck, but legs of one joint
// each, made the structural fallback read past the end of a leg. Refused, naming the legs.
TEST(RigTest, LegsOfOneJointAreRefusedNotReadPastTheirEnd) {
  const std::vector<std::tuple<std::string, int, Vec3>> stubs = {
      {"a", -1, Vec3(0, 90, 0)},  {"b", 0, Vec3(0, 15, 0)},   {"c", 1, Vec3(0, 20, 0)},
      {"d", 2, Vec3(0, 10, 0)},   {"e", 3, Vec3(0, 10, 0)},   {"f", 2, Vec3(15, 0, 0)},
      {"g", 5, Vec3(25, 0, 0)},   {"h", 6, Vec3(25, 0, 0)},   {"i", 2, Vec3(-15, 0, 0)},
      {"k", 8, Vec3(-25, 0, 0)},  {"l", 9, Vec3(-25, 0, 0)},  {"m", 0, Vec3(9, -5, 0)},
      {"n", 0, Vec3(-9, -5, 0)},
  };
  auto rig = FindRig(Still(stubs));
  ASSERT_FALSE(rig.ok());
  EXPECT_EQ(rig.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(rig.status().message()).find("left_thigh"), std::string::npos) << rig.status();
}

std::string WriteText(const std::string& name, const std::string& text) {
  const std::string path = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(path) << text;
  return path;
}

TEST(RigTest, RigMapNamesRolesExplicitly) {
  std::map<std::string, std::string> odd;
  int i = 0;
  const Clip walk = Walk();
  for (const std::string& name : walk.skeleton.names) odd[name] = "bone" + std::to_string(i++);
  const Clip clip = Renamed(walk, odd);
  const std::string path = WriteText("motionstyle_rig_map.json", R"({"left_thigh": "bone11", "right_thigh": "bone14",
      "left_shin": "bone12", "right_shin": "bone15", "left_foot": "bone13", "right_foot": "bone16",
      "left_upper_arm": "bone5", "right_upper_arm": "bone8", "left_forearm": "bone6", "right_forearm": "bone9",
      "left_hand": "bone7", "right_hand": "bone10", "head": "bone4", "neck": "bone3"})");
  auto map = ReadRigMap(path);
  ASSERT_TRUE(map.ok()) << map.status();
  RigOptions options;
  options.map = *map;
  auto rig = FindRig(clip, options);
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_EQ(rig->convention.rfind("map+", 0), 0u) << rig->convention;
  EXPECT_EQ(rig->joint(Role::kLeftThigh), walk.skeleton.Find("UpperLeg_L"));
  EXPECT_EQ(rig->joint(Role::kPelvis), walk.skeleton.Find("Hips"));  // from the limbs
  EXPECT_EQ(rig->joint(Role::kChest), walk.skeleton.Find("Chest"));

  auto bad = ReadRigMap(WriteText("motionstyle_bad_map.json", R"({"left_tigh": "bone11"})"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("unknown role 'left_tigh'"), std::string::npos) << bad.status();
  bad = ReadRigMap(WriteText("motionstyle_bad_map2.json", R"({"pelvis": 3})"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("role 'pelvis': expected a joint name"), std::string::npos);
  options.map = {{"pelvis", "nope"}};
  rig = FindRig(clip, options);
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(std::string(rig.status().message()).find("names joint 'nope', which the skeleton does not have"),
            std::string::npos);
  EXPECT_FALSE(ReadRigMap("/nonexistent/map.json").ok());
}

// `clip` as a Z-up file in metres would hold it: every offset, translation and rotation
// turned by the Y-up -> Z-up rotation, lengths divided by 100.
Clip ZUpMetres(const Clip& clip) {
  const Quat r = Quat::FromTwoVectors(Vec3::UnitY(), Vec3::UnitZ());
  Clip out = clip;
  for (auto& o : out.skeleton.offsets) o = 0.01 * (r * o);
  for (auto& e : out.skeleton.end_sites) e = 0.01 * (r * e);
  for (auto& t : out.translations) t = 0.01 * (r * t);
  for (auto& q : out.rotations) q = r * q * r.conjugate();
  return out;
}

TEST(RigTest, ZUpMetresComeOutInTheirOwnAxisAndUnits) {
  const Model& model = testing::BundledModel();
  const Clip yup = Renamed(Walk(120), kMixamo, "Beta:");
  const Clip zup = ZUpMetres(yup);
  auto a = BindRig(model, yup), b = BindRig(model, zup);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->user.rig.up, "+z");
  EXPECT_EQ(b->user.rig.units, "m");
  // Onto the model: the same motion, whichever way the file was written.
  const Clip on_model_a = ToModelRig(*a, yup), on_model_b = ToModelRig(*b, zup);
  const std::vector<Vec3> pa = WorldPositions(on_model_a), pb = WorldPositions(on_model_b);
  double worst = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) worst = std::max(worst, (pa[i] - pb[i]).norm());
  EXPECT_LT(worst, 1e-6) << "cm on the model's skeleton";
  // And back: the Z-up metre result is the Y-up centimetre result converted by hand.
  const Clip back_a = FromModelRig(*a, on_model_a, yup, {}), back_b = FromModelRig(*b, on_model_b, zup, {});
  const Clip expected = ZUpMetres(back_a);
  const std::vector<Vec3> pe = WorldPositions(expected), pz = WorldPositions(back_b);
  worst = 0;
  for (std::size_t i = 0; i < pe.size(); ++i) worst = std::max(worst, (pe[i] - pz[i]).norm());
  EXPECT_LT(worst, 1e-8) << "metres on the Z-up rig";
  EXPECT_EQ(back_b.skeleton.offsets, zup.skeleton.offsets);
}

// The model's own joint names and parents in other units or another up axis (a bundled clip
// exported from a Z-up tool in metres) are converted exactly, not taken as centimetres +Y up.
TEST(RigTest, TheModelsSkeletonInMetresZUpIsConverted) {
  const Model& model = testing::BundledModel();
  const Clip clip = SubClip(testing::ExampleClip("dataset-2_walk_normal_001.bvh"), 0, 60);
  ASSERT_GT(clip.num_frames, 0);
  const Clip zup = ZUpMetres(clip);
  auto as_is = BindRig(model, clip), converted = BindRig(model, zup);
  ASSERT_TRUE(as_is.ok()) << as_is.status();
  ASSERT_TRUE(converted.ok()) << converted.status();
  EXPECT_FALSE(as_is->retargeted);
  ASSERT_TRUE(converted->retargeted);
  EXPECT_TRUE(converted->units_only);
  EXPECT_EQ(converted->user.rig.units, "m");
  EXPECT_EQ(converted->user.rig.up, "+z");
  // On the model: the clip in centimetres, Y up; and back: the metres, Z up, as given.
  const Clip on_model = ToModelRig(*converted, zup);
  const auto worst = [](const Clip& x, const Clip& y) {
    const std::vector<Vec3> px = WorldPositions(x), py = WorldPositions(y);
    double w = px.size() == py.size() ? 0 : 1e300;
    for (std::size_t i = 0; i < px.size() && i < py.size(); ++i) w = std::max(w, (px[i] - py[i]).norm());
    return w;
  };
  EXPECT_LT(worst(clip, on_model), 1e-9) << "cm";
  const Clip back = FromModelRig(*converted, on_model, zup, {});
  EXPECT_LT(worst(zup, back), 1e-11) << "m";
  EXPECT_EQ(back.skeleton.names, zup.skeleton.names);
  // A unit or axis given explicitly counts too.
  RigOptions metres;
  metres.units = "m";
  auto forced = BindRig(model, clip, metres);
  ASSERT_TRUE(forced.ok()) << forced.status();
  EXPECT_TRUE(forced->retargeted);
}

// A result that stands lower on the model than its input (the model's legs through another
// rig) comes back standing on the input's floor: only heights move, every joint's horizontal
// path is Retarget's, and a constant offset is gone from the first frame on.
TEST(RigTest, AResultComesBackOnTheInputsFloor) {
  const Model& model = testing::BundledModel();
  const Clip clip = Renamed(Walk(120), kMixamo, "Beta:");
  auto binding = BindRig(model, clip);
  ASSERT_TRUE(binding.ok()) << binding.status();
  Clip sunk = ToModelRig(*binding, clip);
  const int pelvis = model.layout.trajectory_joint;
  for (int f = 0; f < sunk.num_frames; ++f) sunk.translation(f, pelvis).y() -= 5;  // cm
  const Clip back = FromModelRig(*binding, sunk, clip, {});
  const Clip unraised = Retarget(sunk, binding->model, binding->model_floor, binding->user, binding->user_floor, {&clip, {}});
  FootHeights heights(binding->user);
  double worst_floor = 0, worst_horizontal = 0, raise = 0;
  const std::vector<Vec3> pb = WorldPositions(back), pu = WorldPositions(unraised);
  for (int f = 0; f < back.num_frames; ++f) {
    worst_floor = std::max(worst_floor, std::abs(heights.Lowest(back, f) - heights.Lowest(clip, f)));
    raise = std::max(raise, heights.Lowest(back, f) - heights.Lowest(unraised, f));
    for (int j = 0; j < back.num_joints(); ++j) {
      const Vec3 d = pb[f * back.num_joints() + j] - pu[f * back.num_joints() + j];
      worst_horizontal = std::max(worst_horizontal, std::hypot(d.x(), d.z()));
    }
  }
  EXPECT_GT(raise, 4.0) << "cm: the result was raised";
  EXPECT_LT(worst_floor, 1e-6) << "cm: the lowest foot against the input's, every frame";
  EXPECT_LT(worst_horizontal, 1e-9) << "cm";
  // A stream's messages give the same as the whole clip.
  FloorFollow follow;
  for (int first = 0; first < sunk.num_frames; first += 7) {
    const int last = std::min(first + 7, sunk.num_frames);
    std::vector<double> times;
    for (int f = first; f < last; ++f) times.push_back(f / clip.frame_rate);
    const Clip part = FromModelRig(*binding, SubClip(sunk, first, last), clip, times, &follow);
    for (int f = first; f < last; ++f)
      ASSERT_EQ(part.translation(f - first, binding->user.rig.joint(Role::kPelvis)),
                back.translation(f, binding->user.rig.joint(Role::kPelvis)))
          << "frame " << f;
  }
}

// Rig to rig (`motionstyle retarget --to-rig`): a walk onto a rig of other proportions, in
// metres and Z up, stands on that rig's floor as it stood on its own, with Retarget's
// horizontal paths.
TEST(RigTest, RigToRigStandsOnTheTargetsFloor) {
  const Model& model = testing::BundledModel();
  const Clip source = Renamed(Walk(120), kMixamo, "Beta:");
  // Long thighs, hips set low: where the feet land through the model moves.
  Clip tall = Walk(30);
  for (int j = 0; j < tall.num_joints(); ++j) {
    const std::string& name = tall.skeleton.names[j];
    if (name.rfind("LowerLeg", 0) == 0) tall.skeleton.offsets[j] *= 1.6;
    if (name.rfind("UpperLeg", 0) == 0) tall.skeleton.offsets[j].y() *= 3;
  }
  tall = Renamed(tall, kMixamo, "mixamorig:");
  const Clip target = ZUpMetres(tall);
  auto from = BindRig(model, source), to = BindRig(model, target);
  ASSERT_TRUE(from.ok()) << from.status();
  ASSERT_TRUE(to.ok()) << to.status();
  const Clip out = RigToRig(*from, *to, source);
  EXPECT_EQ(out.skeleton.offsets, target.skeleton.offsets);
  EXPECT_EQ(out.num_frames, source.num_frames);
  const Clip plain = Retarget(ToModelRig(*from, source), to->model, to->model_floor, to->user, to->user_floor);
  const double cm = to->user.rig.cm_per_unit;
  std::printf("lowest foot against the target's floor: %.3f cm plain, %.3g cm now\n",
              (FloorHeight(plain, to->user) - to->user_floor) * cm, (FloorHeight(out, to->user) - to->user_floor) * cm);
  EXPECT_GT(std::abs(FloorHeight(plain, to->user) - to->user_floor) * cm, 5.0) << "a rig the mapping alone leaves off";
  EXPECT_NEAR(FloorHeight(out, to->user), to->user_floor, 1e-9);
  // Only heights moved, every frame by the same: horizontal paths are Retarget's.
  const std::vector<Vec3> po = WorldPositions(InCommonFrame(out, to->user.rig)),
                          pp = WorldPositions(InCommonFrame(plain, to->user.rig));
  double horizontal = 0, spread = 0;
  const double lift = po[0].y() - pp[0].y();
  for (std::size_t i = 0; i < po.size(); ++i) {
    horizontal = std::max(horizontal, std::hypot(po[i].x() - pp[i].x(), po[i].z() - pp[i].z()));
    spread = std::max(spread, std::abs(po[i].y() - pp[i].y() - lift));
  }
  EXPECT_LT(horizontal, 1e-9) << "cm";
  EXPECT_LT(spread, 1e-9) << "cm";
  // Onto the model's own rig: ToModelRig's result.
  auto own = BindRig(model, ToModelRig(*from, source));
  ASSERT_TRUE(own.ok()) << own.status();
  ASSERT_FALSE(own->retargeted);
  EXPECT_EQ(RigToRig(*from, *own, source).translations, ToModelRig(*from, source).translations);
}

// A stream on another rig gives what the whole-clip edge gives, message by message.
TEST(RigStreamTest, MessagesGiveTheWholeClipsRetargeting) {
  const Model& model = testing::BundledModel();
  const Clip source = Renamed(Walk(120), kMixamo, "mixamorig:");
  ASSERT_TRUE(RigStream::CheckRig(source.skeleton, 30, {}).ok());
  RigStream stream(model, {}, 40);
  auto binding = BindRig(model, SubClip(source, 0, 8));  // the stream binds on its first message
  ASSERT_TRUE(binding.ok()) << binding.status();
  const Clip whole_in = ToModelRig(*binding, source);
  const Clip whole_out = FromModelRig(*binding, whole_in, source, {});
  for (int first = 0; first < source.num_frames; first += 8) {
    const Clip message = SubClip(source, first, std::min(first + 8, source.num_frames));
    auto on_model = stream.In(message);
    ASSERT_TRUE(on_model.ok()) << on_model.status();
    const Clip* in = *on_model;
    std::vector<StreamFrame> frames;
    for (int f = 0; f < in->num_frames; ++f) {
      ASSERT_LT(in->rotation(f, 5).angularDistance(whole_in.rotation(first + f, 5)), 1e-12);
      StreamFrame frame;
      frame.rotations.assign(in->rotations.begin() + f * in->num_joints(), in->rotations.begin() + (f + 1) * in->num_joints());
      frame.translations.assign(in->translations.begin() + f * in->num_joints(),
                                in->translations.begin() + (f + 1) * in->num_joints());
      frame.source_time = (first + f) / 30.0;
      frames.push_back(std::move(frame));
    }
    stream.Out(&frames);
    for (std::size_t f = 0; f < frames.size(); ++f)
      for (int j = 0; j < source.num_joints(); ++j) {
        ASSERT_LT(frames[f].rotations[j].angularDistance(whole_out.rotation(first + f, j)), 1e-9) << first + f << " " << j;
        ASSERT_LT((frames[f].translations[j] - whole_out.translation(first + f, j)).norm(), 1e-9);
      }
  }
  // A skeleton that is no humanoid is refused before any frame.
  Skeleton snake;
  for (int i = 0; i < 4; ++i) {
    snake.names.push_back("s" + std::to_string(i));
    snake.parents.push_back(i - 1);
    snake.offsets.push_back(Vec3(0, 0, i ? 10 : 0));
    snake.has_end_site.push_back(false);
    snake.end_sites.push_back(Vec3::Zero());
  }
  EXPECT_FALSE(RigStream::CheckRig(snake, 30, {}).ok());
}

}  // namespace
}  // namespace motionstyle
