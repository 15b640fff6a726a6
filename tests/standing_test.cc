// The standing term (ConverterOptions::keep_standing) on the bundled clips: a standing wave
// against a walking style keeps its feet planted instead of walking on the spot, with the
// upper body the style's as without the term; a walk is touched only where it stands. And a
// style given as a walk and a standing take (WeightedStyle::stance), each where it belongs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "example_styles.h"
#include "motionstyle/features.h"
#include "motionstyle/metrics.h"
#include "motionstyle/tensor_file.h"
#include "streamed.h"

namespace motionstyle {
namespace {

struct Standing : testing::ExampleStyles {
  Clip Stylized(const Clip& source, const StyleBank& bank, bool keep_standing, bool clean_up_feet = true) const {
    StylizeOptions options;
    options.keep_standing = keep_standing;
    options.clean_up_feet = clean_up_feet;
    return StylizedWith(source, bank, options);
  }
  int Joint(const std::string& name) const {
    const auto& names = model.layout.skeleton.names;
    return static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
  }
  // Largest angle between the two clips' local rotations of `joint` over their common frames.
  static double LargestChange(const Clip& a, const Clip& b, int joint, int from = 0, int to = -1) {
    double worst = 0;
    const int end = to < 0 ? std::min(a.num_frames, b.num_frames) : to;
    for (int f = from; f < end; ++f) worst = std::max(worst, a.rotation(f, joint).angularDistance(b.rotation(f, joint)));
    return worst;
  }
};

TEST_F(Standing, AStandingSourceKeepsItsFeetPlantedUnderAWalkingStyle) {
  const double source = FootSkating(model.layout, bye);
  for (const StyleBank* bank : {&active, &elderly}) {
    const Clip kept = Stylized(bye, *bank, true), stepping = Stylized(bye, *bank, false);
    ASSERT_EQ(kept.num_frames, stepping.num_frames);  // the term leaves the timing alone
    const double with = FootSkating(model.layout, kept), without = FootSkating(model.layout, stepping);
    std::printf("standing wave: foot skating source %.1f, with the standing term %.1f, without %.1f cm/s\n", source,
                with, without);
    EXPECT_LT(with, 5.0);          // real walks skate ~20 cm/s by this measure (bench/RESULTS.md)
    EXPECT_GT(without, 10 * with);  // without it the style's walking legs step on the spot
    // The legs changed, and the spine made up for the pelvis: the chest and everything above
    // it has the same local rotations as without the term.
    EXPECT_GT(LargestChange(kept, stepping, Joint("UpperLeg_L")), 0.1);
    for (const char* joint : {"Chest", "Neck", "Head", "UpperArm_L", "LowerArm_R", "Hand_R"})
      EXPECT_LT(LargestChange(kept, stepping, Joint(joint)), 1e-6) << joint;
  }
}

// Without the foot clean-up, whose contacts carry what earlier frames planted (with it the
// walk's later left steps move by up to 0.1 rad: style_quality judges the whole).
TEST_F(Standing, AWalkIsTouchedOnlyWhereItStands) {
  const Clip kept = Stylized(walk, active, true, false), stepping = Stylized(walk, active, false, false);
  ASSERT_EQ(kept.num_frames, stepping.num_frames);
  // The clip starts from standing; after its first 2 s it walks.
  const int first = static_cast<int>(model.layout.frame_rate * 2);
  for (const char* joint : {"Hips", "UpperLeg_L", "LowerLeg_R", "Foot_L", "Spine"}) {
    const double change = LargestChange(kept, stepping, Joint(joint), first);
    std::printf("walk: %s changes by %.2g rad while walking, %.2g in its first 2 s\n", joint, change,
                LargestChange(kept, stepping, Joint(joint), 0, first));
    EXPECT_GT(LargestChange(kept, stepping, Joint(joint), 0, first), 0.05) << joint;  // it stood there
    EXPECT_LT(change, 1e-6) << joint;
  }
}

// Where the source stands fully, its legs take exactly the style's stance: the source's own
// exp-maps plus the style's mean posture less the model's (StyleBank::mean_pose). Without the
// foot clean-up, which moves the legs after the term.
TEST_F(Standing, AStandingSourceTakesTheStylesMeanPosture) {
  const Features source = *ToFeatures(model.layout, bye);
  const auto& rotating = model.layout.rotating_joints;
  std::vector<int> columns;
  for (const char* joint : {"UpperLeg_L", "LowerLeg_L", "Foot_L", "UpperLeg_R", "LowerLeg_R", "Foot_R"}) {
    const int row = static_cast<int>(std::find(rotating.begin(), rotating.end(), Joint(joint)) - rotating.begin());
    ASSERT_LT(row, static_cast<int>(rotating.size())) << joint;
    for (int c = 0; c < 3; ++c) columns.push_back(3 * row + c);
  }
  auto stance = [&](const StyleBank& bank) { return (bank.mean_pose - model.normalisation.mean.transpose()).eval(); };
  // The two styles stand differently, so taking the wrong one (or none) fails below.
  double apart = 0;
  for (int c : columns) apart = std::max(apart, static_cast<double>(std::abs(stance(active)(c) - stance(elderly)(c))));
  EXPECT_GT(apart, 0.05);
  for (const StyleBank* bank : {&active, &elderly}) {
    const Features out = *ToFeatures(model.layout, Stylized(bye, *bank, true, false));
    ASSERT_EQ(out.num_frames(), source.num_frames());
    const Eigen::RowVectorXf expected = stance(*bank);
    int exact = 0;
    for (int f = 0; f < out.num_frames(); ++f) {
      double worst = 0;
      for (int c : columns)
        worst = std::max(worst, static_cast<double>(std::abs(out.pose(f, c) - source.pose(f, c) - expected(c))));
      exact += worst < 1e-3;
    }
    std::printf("standing wave: the legs are the source's plus the stance in %d of %d frames\n", exact, out.num_frames());
    EXPECT_GT(exact, out.num_frames() / 2);
  }
}

// Banks carry the mean posture through their file; a bank file written before it loads
// without one, and the standing term then keeps the source's own legs against that style.
TEST_F(Standing, BanksCarryTheMeanPostureAndOldBankFilesStillLoad) {
  ASSERT_EQ(active.mean_pose.size(), model.layout.pose_dim());
  TensorFile file = StyleBankToTensorFile(active);
  EXPECT_EQ(StyleBankFromTensorFile(file, "bank")->mean_pose, active.mean_pose);
  file.tensors.erase("mean_pose");
  const auto old = StyleBankFromTensorFile(file, "old bank");
  ASSERT_TRUE(old.ok()) << old.status();
  EXPECT_EQ(old->mean_pose.size(), 0);
  const Features source = *ToFeatures(model.layout, bye);
  const Features out = *ToFeatures(model.layout, Stylized(bye, *old, true, false));
  const int thigh = static_cast<int>(std::find(model.layout.rotating_joints.begin(), model.layout.rotating_joints.end(),
                                               Joint("UpperLeg_L")) - model.layout.rotating_joints.begin());
  int own = 0;
  for (int f = 0; f < out.num_frames(); ++f)
    own += (out.pose.row(f).segment<3>(3 * thigh) - source.pose.row(f).segment<3>(3 * thigh)).norm() < 1e-3;
  EXPECT_GT(own, out.num_frames() / 2);
}

// The term acts only where the style frames used step: against a style clip that stands (the
// bundled wave as its own style), whose legs already stand in the style, it changes nothing.
// Banks say per frame how much their clip stands: the wave stands, a walk steps.
TEST_F(Standing, AStyleClipThatStandsKeepsItsOwnLegs) {
  const StyleBank standing = *BuildStyleBank(model, bye);
  ASSERT_EQ(standing.standing.size(), 2u * standing.clip_frames);
  EXPECT_GT(*std::min_element(standing.standing.begin(), standing.standing.end()), 0.99f);
  double walking = 0;
  for (float v : active.standing) walking += v / active.standing.size();
  std::printf("frames standing: the wave %.2f at least, the active walk %.2f on average\n",
              *std::min_element(standing.standing.begin(), standing.standing.end()), walking);
  EXPECT_LT(walking, 0.3);
  const Clip kept = Stylized(bye, standing, true), off = Stylized(bye, standing, false);
  ASSERT_EQ(kept.num_frames, off.num_frames);
  for (int j = 0; j < model.layout.skeleton.num_joints(); ++j) EXPECT_LT(LargestChange(kept, off, j), 1e-9) << j;
  // Older bank files have no standing frames: read as stepping, so the term acts as before.
  TensorFile file = StyleBankToTensorFile(standing);
  ASSERT_EQ(file.tensors.erase("standing"), 1u);
  const StyleBank old = *StyleBankFromTensorFile(file, "old bank");
  EXPECT_TRUE(old.standing.empty());
  EXPECT_GT(LargestChange(Stylized(bye, old, true), off, Joint("UpperLeg_L")), 0.01);
}

TEST_F(Standing, AStandingStreamIsTheOfflineResult) {
  testing::ExpectStreamIsOffline(model, bye, {WeightedStyle(&elderly)});
}

// A style given as two clips (WeightedStyle::stance): its walk where the source steps, a
// standing take where it stands. The bundled wave stands in for a standing take of the style.
struct StancePair : Standing {
  const StyleBank standing_take = *BuildStyleBank(model, bye);
  std::vector<WeightedStyle> Pair(const StyleBank& walking) const {
    return {WeightedStyle(&walking, Curve::Constant(1), {}, Stance::kStepping),
            WeightedStyle(&standing_take, Curve::Constant(1), {}, Stance::kStanding)};
  }
  // Offline Stylize of `source` with `styles`, default options.
  Clip WithStyles(const Clip& source, const std::vector<WeightedStyle>& styles) const {
    return Stylize(model, source, styles, StylizeOptions())->clip;
  }
  static double LargestChangeOfAnyJoint(const Clip& a, const Clip& b) {
    double worst = 0;
    for (int j = 0; j < a.num_joints(); ++j) worst = std::max(worst, LargestChange(a, b, j));
    return worst;
  }
};

// A source that stands throughout: the standing term keeps its legs' motion with the take's
// posture (its mean less the source's standing mean so far), so its feet stay planted where
// the take's own patches would slide them; the chest and everything above it are the take's
// as without the term (the spine makes up for the pelvis).
TEST_F(StancePair, AStandingSourceKeepsItsFeetWithTheStandingTakesUpperBody) {
  const Clip pair = WithStyles(bye, Pair(active)), take = WithStyles(bye, {WeightedStyle(&standing_take)});
  const Clip walk_only = WithStyles(bye, {WeightedStyle(&active)});
  ASSERT_EQ(pair.num_frames, take.num_frames);
  const double skating = FootSkating(model.layout, pair), take_skating = FootSkating(model.layout, take);
  std::printf("standing wave: foot skating with the pair %.1f, the standing take alone %.1f cm/s; legs %.2g rad from "
              "the take alone's, %.2g from the walk alone's\n", skating, take_skating,
              LargestChange(pair, take, Joint("UpperLeg_L")), LargestChangeOfAnyJoint(pair, walk_only));
  EXPECT_LT(skating, 5.0);
  EXPECT_LT(skating, 0.5 * take_skating);
  EXPECT_GT(LargestChange(pair, take, Joint("UpperLeg_L")), 0.01);
  for (const char* joint : {"Chest", "Neck", "Head", "UpperArm_L", "LowerArm_R", "Hand_R"})
    EXPECT_LT(LargestChange(pair, take, Joint(joint)), 1e-5) << joint;
  EXPECT_GT(LargestChangeOfAnyJoint(pair, walk_only), 0.1);
}

// A walk: the standing take takes its first standing seconds, the walk the rest. The time base
// moves where the two clips' timings differ, so frames are compared at the same source time.
TEST_F(StancePair, AWalkTakesTheStandingTakeOnlyWhereItStands) {
  StylizeOptions options;
  options.clean_up_feet = false;
  const StylizedClip pair = *Stylize(model, walk, Pair(active), options);
  const StylizedClip alone = *Stylize(model, walk, {WeightedStyle(&active)}, options);
  // Largest angle of the legs between the two outputs' frames nearest each source time in [from, to).
  auto legs_apart = [&](double from, double to) {
    double worst = 0;
    for (int f = 0; f < pair.clip.num_frames; ++f) {
      if (pair.source_time[f] < from || pair.source_time[f] >= to) continue;
      const auto near = std::min_element(alone.source_time.begin(), alone.source_time.end(), [&](double a, double b) {
        return std::abs(a - pair.source_time[f]) < std::abs(b - pair.source_time[f]);
      });
      if (std::abs(*near - pair.source_time[f]) > 0.2 / model.layout.frame_rate) continue;
      const int g = static_cast<int>(near - alone.source_time.begin());
      for (const char* joint : {"UpperLeg_L", "LowerLeg_R", "Foot_L"})
        worst = std::max(worst, pair.clip.rotation(f, Joint(joint)).angularDistance(alone.clip.rotation(g, Joint(joint))));
    }
    return worst;
  };
  // The walk alone's largest move of those joints in one frame after 3 s: frames up to a fifth
  // of a frame apart in source time differ by a fifth of it.
  double step = 0;
  for (int f = 0; f + 1 < alone.clip.num_frames; ++f)
    if (alone.source_time[f] >= 3)
      for (const char* joint : {"UpperLeg_L", "LowerLeg_R", "Foot_L"})
        step = std::max(step, alone.clip.rotation(f, Joint(joint)).angularDistance(alone.clip.rotation(f + 1, Joint(joint))));
  const double standing = legs_apart(0, 1.5), walking = legs_apart(3, 1e9);
  std::printf("walk: legs apart from the walk alone by %.2g rad in its first 1.5 s, %.2g after 3 s (a frame's move %.2g)\n",
              standing, walking, step);
  EXPECT_GT(standing, 0.05);
  EXPECT_LT(walking, 0.25 * step);
}

// Where every gated weight is 0 (a standing source given only stepping styles), the ungated
// weights decide: not an even split of the styles.
TEST_F(StancePair, WithNoStyleForTheFrameTheUngatedWeightsDecide) {
  const Clip stepping = WithStyles(bye, {WeightedStyle(&active, Curve::Constant(1), {}, Stance::kStepping),
                                           WeightedStyle(&elderly, Curve::Constant(0), {}, Stance::kStepping)});
  EXPECT_LT(LargestChangeOfAnyJoint(stepping, WithStyles(bye, {WeightedStyle(&active)})), 1e-5);
}

TEST_F(StancePair, AStreamIsTheOfflineResult) {
  testing::ExpectStreamIsOffline(model, walk, Pair(elderly));
}

TEST(Stance, NamesParseAndAnUnknownOneIsRefused) {
  for (Stance s : {Stance::kAny, Stance::kStepping, Stance::kStanding}) EXPECT_EQ(*ParseStance(StanceName(s)), s);
  const auto bad = ParseStance("sitting");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().message(), "stance must be any, stepping or standing, got \"sitting\"");
}

}  // namespace
}  // namespace motionstyle
