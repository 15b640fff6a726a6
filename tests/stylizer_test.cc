// The style converter on motion the project makes itself (synthetic walks and the small
// synthetic model): strength 0 is the reconstruction, blends and transitions are continuous,
// elastic timing moves the cadence toward the style's and rigid timing does not, the output's
// time map is consistent, requests are checked, and style banks survive a file. Each test
// that judges a figure prints it.
#include "motionstyle/stylizer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

#include <unistd.h>

#include "motionstyle/elastic_patch_matcher.h"
#include "motionstyle/gait.h"
#include "motionstyle/metrics.h"
#include "motionstyle/motion_codec.h"
#include "motionstyle/synthetic_motion.h"
#include "synthetic_model.h"

namespace motionstyle {
namespace {

using ::testing::HasSubstr;

const Model& TestModel() { return testing::SyntheticModel(); }

Clip Walk(double cadence, double arm_swing = 0.5, double phase = 0, int frames = 240, double speed = 110) {
  SyntheticWalk walk;
  walk.frames = frames;
  walk.cadence = cadence;
  walk.arm_swing = arm_swing;
  walk.phase = phase;
  walk.speed = speed;
  return MakeSyntheticWalk(walk);
}

StyleBank Bank(const Clip& clip) {
  auto bank = BuildStyleBank(TestModel(), clip);
  EXPECT_TRUE(bank.ok()) << bank.status();
  return *std::move(bank);
}

StylizedClip Stylise(const Clip& source, const std::vector<WeightedStyle>& styles, const StylizeOptions& options) {
  auto out = Stylize(TestModel(), source, styles, options);
  EXPECT_TRUE(out.ok()) << out.status();
  return *std::move(out);
}

StylizedClip Stylise(const Clip& source, const StyleBank& bank, const StylizeOptions& options = {}) {
  return Stylise(source, {{&bank, Curve::Constant(1)}}, options);
}

// Largest distance between the same joint's world positions in two clips (frames both have).
double MaxPositionDifference(const Clip& a, const Clip& b) {
  const std::vector<Vec3> pa = WorldPositions(a), pb = WorldPositions(b);
  const std::size_t n = std::min(pa.size(), pb.size());
  double worst = 0;
  for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, (pa[i] - pb[i]).norm());
  return worst;
}

// Largest frame-to-frame move of any joint, in world space, over the frames f (moves f -> f + 1)
// for which keep(f) holds.
template <typename Keep>
double MaxFrameJump(const Clip& clip, Keep keep) {
  const std::vector<Vec3> p = WorldPositions(clip);
  const int J = clip.num_joints();
  double worst = 0;
  for (int f = 0; f + 1 < clip.num_frames; ++f) {
    if (!keep(f)) continue;
    for (int j = 0; j < J; ++j)
      worst = std::max(worst, (p[static_cast<std::size_t>(f + 1) * J + j] - p[static_cast<std::size_t>(f) * J + j]).norm());
  }
  return worst;
}
double MaxFrameJump(const Clip& clip) {
  return MaxFrameJump(clip, [](int) { return true; });
}
// Over the output frames that show source times in [from, to] seconds.
double MaxFrameJump(const StylizedClip& out, double from, double to) {
  return MaxFrameJump(out.clip, [&](int f) { return out.source_time[f] >= from && out.source_time[f] <= to; });
}

std::string TempPath(const std::string& what) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return (std::filesystem::temp_directory_path() /
          (std::string("motionstyle_") + info->test_suite_name() + "_" + info->name() + "_" + what + "_" +
           std::to_string(getpid()) + ".bank"))
      .string();
}

// ---------------------------------------------------------------------------------------------
// Strength, blends, transitions

TEST(Stylizer, StrengthZeroIsTheSourceReconstruction) {
  const Clip source = Walk(1.6);
  const StyleBank bank = Bank(Walk(2.2, 0.9, 1.0));
  auto reconstruction = ReconstructClip(TestModel(), source);
  ASSERT_TRUE(reconstruction.ok()) << reconstruction.status();
  for (const bool feet : {true, false}) {
    StylizeOptions options;
    options.strength = Curve::Constant(0);
    options.clean_up_feet = feet;
    const StylizedClip out = Stylise(source, bank, options);
    ASSERT_EQ(out.clip.num_frames, source.num_frames);
    ASSERT_EQ(out.clip.num_frames, reconstruction->num_frames);
    EXPECT_DOUBLE_EQ(out.clip.frame_rate, source.frame_rate);
    EXPECT_NEAR(out.mean_stretch, 1.0, 1e-9);
    const double worst = MaxPositionDifference(out.clip, *reconstruction);
    std::printf("strength 0 (foot clean-up %s): largest joint distance to the reconstruction %.2g cm\n",
                feet ? "on" : "off", worst);
    EXPECT_LE(worst, 1e-3) << "clean_up_feet " << feet;
  }
}

// The shortest sources: a frame for every source frame or more, finite, whatever the length.
TEST(Stylizer, SourcesOfOneToAFewFramesGiveFrames) {
  const StyleBank bank = Bank(Walk(2.2, 0.9, 1.0));
  const Clip walk = Walk(1.6);
  for (int frames : {1, 2, 3, 17}) {
    const StylizedClip out = Stylise(SubClip(walk, 0, frames), bank, StylizeOptions());
    EXPECT_GE(out.clip.num_frames, 1) << frames << " source frames";
    EXPECT_EQ(out.source_time.size(), static_cast<std::size_t>(out.clip.num_frames));
    for (const Quat& q : out.clip.rotations) ASSERT_TRUE(q.coeffs().allFinite()) << frames << " source frames";
  }
}

TEST(Stylizer, BlendWithWeightsOneAndZeroIsTheSingleStyle) {
  const Clip source = Walk(1.6);
  const StyleBank a = Bank(Walk(2.2, 0.9, 1.0)), b = Bank(Walk(1.2, 0.2, 2.0));
  const StylizedClip single = Stylise(source, a);
  const StylizedClip blend = Stylise(source, {{&a, Curve::Constant(1)}, {&b, Curve::Constant(0)}}, {});
  ASSERT_EQ(blend.clip.num_frames, single.clip.num_frames);
  EXPECT_DOUBLE_EQ(blend.mean_stretch, single.mean_stretch);
  const double worst = MaxPositionDifference(blend.clip, single.clip);
  std::printf("blend (1, 0) vs the single style: largest joint distance %.2g cm\n", worst);
  // Only float rounding of the zero-weight term separates them.
  EXPECT_LE(worst, 1e-3);
}

// Transitions, judged on the frames whose source time is within 0.5 s of the 1.5 s ramp (from
// 3 s to 4.5 s of source time), with the foot clean-up off: it flips near-straight knees (see
// foot_contact_cleanup_test.cc, DISABLED_StraightLegsDoNotFlipTheKnee) and would dominate
// every figure. The bound is the issue's, the source's own largest frame-to-frame move, except
// where an end of the transition is itself above it: the small synthetic model's
// reconstruction moves the feet up to ~10 cm a frame where the source moves 8.5, and a style
// that walks faster than the source moves faster. So each transition is held to the largest of
// the source's and its two ends' own moves (factor 1.0): the transition adds no jump.
TEST(Stylizer, TransitionsHaveNoJumpLargerThanTheSources) {
  const Clip source = Walk(1.6, 0.5, 0, 300);
  const StyleBank fast = Bank(Walk(2.2, 0.9, 1.0)), slow = Bank(Walk(1.2, 0.2, 2.0)),
                  slowish = Bank(Walk(1.3, 0.3, 1.0));
  StylizeOptions options;
  options.clean_up_feet = false;
  const double from = 2.5, to = 5.0;  // source seconds around the ramp
  const double source_jump = MaxFrameJump(source);
  auto plain = [&](const StyleBank& bank) { return MaxFrameJump(Stylise(source, bank, options), from, to); };
  StylizeOptions none = options;
  none.strength = Curve::Constant(0);
  const double reconstruction_jump = MaxFrameJump(Stylise(source, fast, none), from, to);
  std::printf("largest frame-to-frame joint move, %.1f-%.1f s of source time (cm): source (whole clip) %.2f, "
              "reconstruction %.2f, fast %.2f, slow %.2f, slowish %.2f\n",
              from, to, source_jump, reconstruction_jump, plain(fast), plain(slow), plain(slowish));

  // Style A to style B.
  for (const auto& [a, b, name] : {std::tuple{&fast, &slow, "fast->slow"}, std::tuple{&slow, &fast, "slow->fast"},
                                   std::tuple{&slowish, &slow, "slowish->slow"},
                                   std::tuple{&slow, &slowish, "slow->slowish"}}) {
    const StylizedClip out = Stylise(source, {{a, Curve::Ramp(1, 0, 3, 1.5)}, {b, Curve::Ramp(0, 1, 3, 1.5)}}, options);
    ASSERT_TRUE(AllFinite(out.clip));
    const double jump = MaxFrameJump(out, from, to), bound = std::max({source_jump, plain(*a), plain(*b)});
    std::printf("  %-14s %.2f (bound %.2f)\n", name, jump, bound);
    EXPECT_LE(jump, bound) << name;
    // Between two styles that move no faster than the source, the bound as stated.
    if (bound == source_jump) {
      EXPECT_LE(jump, source_jump) << name;
    }
  }
  // The source turning into a style: strength 0 -> 1.
  StylizeOptions ramp = options;
  ramp.strength = Curve::Ramp(0, 1, 3, 1.5);
  for (const auto& [bank, name] : {std::pair{&fast, "source->fast"}, std::pair{&slow, "source->slow"}}) {
    const StylizedClip out = Stylise(source, *bank, ramp);
    ASSERT_TRUE(AllFinite(out.clip));
    const double jump = MaxFrameJump(out, from, to);
    const double bound = std::max({source_jump, reconstruction_jump, plain(*bank)});
    std::printf("  %-14s %.2f (bound %.2f)\n", name, jump, bound);
    EXPECT_LE(jump, bound) << name;
  }
}

// ---------------------------------------------------------------------------------------------
// Timing

TEST(Stylizer, ElasticMovesCadenceTowardTheStyleAndRigidDoesNot) {
  const FeatureLayout& layout = TestModel().layout;
  StylizeOptions elastic, rigid;
  rigid.elastic = false;
  double src_gap = 0, elastic_gap = 0, rigid_gap = 0;
  int pairs = 0;
  for (int k = 0; k < 2; ++k) {
    const Clip source = Walk(1.6, 0.5, 0.7 * k, 300, 100 + 10 * k);
    for (const auto& [cadence, swing] : {std::pair{2.2, 0.9}, std::pair{1.2, 0.2}}) {
      const Clip style = Walk(cadence, swing, 1.0 + 1.3 * k, 240, 90 + 15 * k);
      const StyleBank bank = Bank(style);
      const double cs = Cadence(layout, source), ct = Cadence(layout, style);
      const double ce = Cadence(layout, Stylise(source, bank, elastic).clip);
      const double cr = Cadence(layout, Stylise(source, bank, rigid).clip);
      std::printf("  source %.2f style %.2f (bank %.2f) | elastic %.2f rigid %.2f\n", cs, ct, bank.cadence, ce, cr);
      ASSERT_GT(cs, 0);
      ASSERT_GT(ct, 0);
      EXPECT_LE(std::abs(ce - ct), 0.5 * std::abs(cs - ct)) << "one pair, elastic";
      src_gap += std::abs(cs - ct);
      elastic_gap += std::abs(ce - ct);
      rigid_gap += std::abs(cr - ct);
      ++pairs;
    }
  }
  std::printf("%d pairs: remaining cadence gap / source gap: elastic %.2f, rigid %.2f\n", pairs, elastic_gap / src_gap,
              rigid_gap / src_gap);
  EXPECT_LE(elastic_gap / src_gap, 0.35);
  EXPECT_GE(rigid_gap / src_gap, 0.8);
}

TEST(Stylizer, OutputTimeMapIsConsistent) {
  const Clip source = Walk(1.6, 0.5, 0, 300);
  const StyleBank fast = Bank(Walk(2.2, 0.9, 1.0)), slow = Bank(Walk(1.2, 0.2, 2.0));
  const double source_end = (source.num_frames - 1) / source.frame_rate;
  struct Case {
    const char* name;
    std::vector<WeightedStyle> styles;
    StylizeOptions options;
  };
  std::vector<Case> cases(4);
  cases[0] = {"fast", {{&fast, Curve::Constant(1)}}, {}};
  cases[1] = {"slow", {{&slow, Curve::Constant(1)}}, {}};
  cases[2] = {"fast->slow", {{&fast, Curve::Ramp(1, 0, 3, 1.5)}, {&slow, Curve::Ramp(0, 1, 3, 1.5)}}, {}};
  cases[3] = {"rigid slow", {{&slow, Curve::Constant(1)}}, {}};
  cases[3].options.elastic = false;
  for (const Case& c : cases) {
    const StylizedClip out = Stylise(source, c.styles, c.options);
    SCOPED_TRACE(c.name);
    ASSERT_EQ(out.source_time.size(), static_cast<std::size_t>(out.clip.num_frames));
    ASSERT_GE(out.clip.num_frames, 2);
    EXPECT_EQ(out.source_time.front(), 0.0);
    for (std::size_t i = 1; i < out.source_time.size(); ++i)
      ASSERT_GE(out.source_time[i], out.source_time[i - 1]) << "frame " << i;
    EXPECT_LE(out.source_time.back(), source_end + 1e-9);
    EXPECT_GE(out.source_time.back(), source_end - 1 / source.frame_rate);
    const double by_frames = (out.clip.num_frames - 1.0) / (source.num_frames - 1.0);
    std::printf("  %-10s output %d frames for %d: mean_stretch %.4f, by frame counts %.4f\n", c.name,
                out.clip.num_frames, source.num_frames, out.mean_stretch, by_frames);
    // Both durations are whole frames; the output's last frame is within a frame of the end.
    EXPECT_NEAR(out.mean_stretch, by_frames, 1.0 / (source.num_frames - 1));
  }
}

TEST(Stylizer, SixtyFramesPerSecondSourceComesBackAtSixty) {
  const Clip source30 = Walk(1.6, 0.5, 0, 240);
  const Clip source60 = Resample(source30, 60);
  ASSERT_DOUBLE_EQ(source60.frame_rate, 60);
  const StyleBank bank = Bank(Walk(1.2, 0.2, 2.0));
  const StylizedClip out30 = Stylise(source30, bank), out60 = Stylise(source60, bank);
  EXPECT_DOUBLE_EQ(out60.clip.frame_rate, 60);
  ASSERT_TRUE(AllFinite(out60.clip));
  const double d30 = (out30.clip.num_frames - 1) / 30.0, d60 = (out60.clip.num_frames - 1) / 60.0;
  const double source_duration = (source60.num_frames - 1) / 60.0;
  std::printf("60 fps source: %.3f s in, %.3f s out (mean_stretch %.3f); the 30 fps source gives %.3f s\n",
              source_duration, d60, out60.mean_stretch, d30);
  EXPECT_NEAR(d60, d30, 1.0 / 30);
  EXPECT_NEAR(d60, source_duration * out60.mean_stretch, 1.0 / 30);
  EXPECT_NEAR(out60.source_time.back(), source_duration, 1.0 / 30);
}

// ---------------------------------------------------------------------------------------------
// Errors

TEST(StylizerErrors, PatchShorterThanTheMinimum) {
  const int minimum = MinimumPatchFrames(TestModel());
  auto bank = BuildStyleBank(TestModel(), Walk(1.6), minimum - 1);
  ASSERT_FALSE(bank.ok());
  EXPECT_EQ(bank.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bank.status().message(), HasSubstr("too short"));
  EXPECT_THAT(bank.status().message(), HasSubstr(std::to_string(minimum)));
  EXPECT_TRUE(BuildStyleBank(TestModel(), Walk(1.6), minimum).ok());
}

TEST(StylizerErrors, StyleClipShorterThanOnePatch) {
  auto bank = BuildStyleBank(TestModel(), Walk(1.6, 0.5, 0, DefaultPatchFrames(30) - 1));
  ASSERT_FALSE(bank.ok());
  EXPECT_EQ(bank.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bank.status().message(), HasSubstr("shorter than one patch"));
}

TEST(StylizerErrors, StretchRangeOutsideZeroToOne) {
  const Clip source = Walk(1.6);
  const StyleBank bank = Bank(Walk(2.2));
  for (const double range : {0.0, 1.2}) {
    StylizeOptions options;
    options.stretch_range = range;
    auto out = Stylize(TestModel(), source, {{&bank, Curve::Constant(1)}}, options);
    ASSERT_FALSE(out.ok()) << range;
    EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(out.status().message(), HasSubstr("stretch range"));
  }
  StylizeOptions rigid;  // the range does not matter without stretching
  rigid.elastic = false;
  rigid.stretch_range = 0;
  EXPECT_TRUE(Stylize(TestModel(), source, {{&bank, Curve::Constant(1)}}, rigid).ok());
}

TEST(StylizerErrors, NegativeBlendWeight) {
  const StyleBank a = Bank(Walk(2.2)), b = Bank(Walk(1.2));
  auto out = Stylize(TestModel(), Walk(1.6), {{&a, Curve::Constant(1)}, {&b, Curve::Ramp(0, -0.5, 1, 1)}}, {});
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(out.status().message(), HasSubstr("negative weight"));
  EXPECT_THAT(out.status().message(), HasSubstr("style 1"));
}

TEST(StylizerErrors, StrengthAboveOne) {
  const StyleBank bank = Bank(Walk(2.2));
  StylizeOptions options;
  options.strength = Curve::Ramp(0, 1.2, 1, 1);
  auto out = Stylize(TestModel(), Walk(1.6), {{&bank, Curve::Constant(1)}}, options);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(out.status().message(), HasSubstr("strength"));
  EXPECT_THAT(out.status().message(), HasSubstr("[0, 1]"));
}

TEST(StylizerErrors, BankFromAnotherModel) {
  StyleBank bank = Bank(Walk(2.2));
  bank.model_id = "some-other-model";
  auto out = Stylize(TestModel(), Walk(1.6), {{&bank, Curve::Constant(1)}}, {});
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(out.status().message(), HasSubstr("some-other-model"));
  EXPECT_THAT(out.status().message(), HasSubstr("not this model"));
}

TEST(StylizerErrors, SourceWithAnotherSkeletonNamesTheJoint) {
  const StyleBank bank = Bank(Walk(2.2));
  Clip source = Walk(1.6);
  const int elbow = source.skeleton.Find("Elbow_L");
  ASSERT_GE(elbow, 0);
  source.skeleton.names[elbow] = "LeftForeArm";
  auto out = Stylize(TestModel(), source, {{&bank, Curve::Constant(1)}}, {});
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  std::printf("renamed joint: %s\n", std::string(out.status().message()).c_str());
  EXPECT_THAT(out.status().message(), HasSubstr("skeleton"));
  EXPECT_THAT(out.status().message(), HasSubstr("LeftForeArm"));
  EXPECT_THAT(out.status().message(), HasSubstr("Elbow_L"));
  // The same for a style clip.
  auto style = BuildStyleBank(TestModel(), source);
  ASSERT_FALSE(style.ok());
  EXPECT_EQ(style.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(style.status().message(), ::testing::AnyOf(HasSubstr("LeftForeArm"), HasSubstr("Elbow_L")));
}

TEST(StylizerErrors, NoStyles) {
  auto out = Stylize(TestModel(), Walk(1.6), {}, {});
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(out.status().message(), HasSubstr("no style"));
}

// ---------------------------------------------------------------------------------------------
// Style banks on file

TEST(StyleBankFile, SurvivesSaveAndLoadWithIdenticalOutput) {
  const StyleBank bank = Bank(Walk(2.2, 0.9, 1.0));
  const std::string path = TempPath("bank");
  ASSERT_TRUE(SaveStyleBank(bank, path).ok());
  auto loaded = LoadStyleBank(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->model_id, bank.model_id);
  EXPECT_EQ(loaded->patch_frames, bank.patch_frames);
  EXPECT_EQ(loaded->clip_frames, bank.clip_frames);
  EXPECT_DOUBLE_EQ(loaded->frame_rate, bank.frame_rate);
  EXPECT_DOUBLE_EQ(loaded->cadence, bank.cadence);
  EXPECT_EQ(loaded->num_patches(), bank.num_patches());
  EXPECT_EQ(loaded->patch_start, bank.patch_start);
  EXPECT_TRUE(loaded->whitened == bank.whitened);
  EXPECT_EQ(loaded->patch_norm, bank.patch_norm);
  EXPECT_EQ(loaded->MemoryBytes(), bank.MemoryBytes());

  const Clip source = Walk(1.6);
  const StylizedClip a = Stylise(source, bank), b = Stylise(source, *loaded);
  ASSERT_EQ(a.clip.num_frames, b.clip.num_frames);
  EXPECT_EQ(a.source_time, b.source_time);
  int different = 0;
  for (std::size_t i = 0; i < a.clip.rotations.size(); ++i) {
    different += a.clip.rotations[i].coeffs() != b.clip.rotations[i].coeffs();
    different += a.clip.translations[i] != b.clip.translations[i];
  }
  EXPECT_EQ(different, 0);
}

// A bank missing a table its model can fill (as banks saved by earlier versions are) is not
// current; one missing only what its model cannot fill is: a model whose skeleton has no
// mirrored feet builds banks without standing frames, and a server must not rebuild those at
// every registration.
TEST(StyleBank, IsCurrentUnlessATableItsModelFillsIsMissing) {
  const StyleBank bank = Bank(Walk(2.2));
  EXPECT_TRUE(StyleBankIsCurrent(TestModel(), bank));
  StyleBank old = bank;
  old.standing.clear();
  EXPECT_FALSE(StyleBankIsCurrent(TestModel(), old));
  old = bank;
  old.arm_reach.resize(0, old.arm_reach.cols());
  EXPECT_FALSE(StyleBankIsCurrent(TestModel(), old));
  old = bank;
  old.mean_pose.resize(0);
  EXPECT_FALSE(StyleBankIsCurrent(TestModel(), old));

  Model no_feet = TestModel();  // no joint has a mirror partner: FindFeet finds none
  for (int j = 0; j < no_feet.layout.skeleton.num_joints(); ++j) no_feet.layout.mirror_partner[j] = j;
  ASSERT_FALSE(FindFeet(no_feet.layout).ok());
  auto without = BuildStyleBank(no_feet, Walk(2.2));
  ASSERT_TRUE(without.ok()) << without.status();
  EXPECT_TRUE(without->standing.empty());
  EXPECT_TRUE(StyleBankIsCurrent(no_feet, *without));
}

TEST(StyleBankFile, CorruptedFileIsRefused) {
  const StyleBank bank = Bank(Walk(2.2));
  const std::string path = TempPath("corrupt");
  ASSERT_TRUE(SaveStyleBank(bank, path).ok());
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(0, std::ios::end);
    const std::streamoff size = f.tellg();
    ASSERT_GT(size, 100);
    f.seekg(size / 2);
    char c = 0;
    f.read(&c, 1);
    c ^= 0x5a;
    f.seekp(size / 2);
    f.write(&c, 1);
  }
  auto loaded = LoadStyleBank(path);
  std::filesystem::remove(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), absl::StatusCode::kInvalidArgument);
  std::printf("corrupted bank: %s\n", std::string(loaded.status().message()).c_str());
  EXPECT_THAT(loaded.status().message(), HasSubstr(path));
}

TEST(StyleBankFile, MissingFileIsAnError) {
  auto loaded = LoadStyleBank(TempPath("missing"));
  EXPECT_FALSE(loaded.ok());
}

TEST(StyleBank, MemoryBytesGrowsWithClipLength) {
  const StyleBank short_bank = Bank(Walk(1.6, 0.5, 0, 60)), long_bank = Bank(Walk(1.6, 0.5, 0, 240));
  std::printf("bank memory: 60 frames %zu bytes, 240 frames %zu bytes\n", short_bank.MemoryBytes(),
              long_bank.MemoryBytes());
  EXPECT_GT(short_bank.MemoryBytes(), 0u);
  EXPECT_GT(long_bank.MemoryBytes(), short_bank.MemoryBytes());
  // The whitened latents dominate: at least their floats are counted.
  EXPECT_GE(long_bank.MemoryBytes(), sizeof(float) * static_cast<std::size_t>(long_bank.whitened.size()));
  EXPECT_EQ(long_bank.clip_frames, 240);
  EXPECT_EQ(long_bank.num_patches(), 2 * (240 - long_bank.patch_frames + 1));
}

// ---------------------------------------------------------------------------------------------
// Small pieces

TEST(ElasticPatchMatcher, CandidateLengths) {
  EXPECT_EQ(CandidateLengths(16, 0.25, 2), (std::vector<int>{12, 14, 16, 18, 20}));
  EXPECT_EQ(CandidateLengths(16, 0, 2), (std::vector<int>{16}));
}

TEST(Curve, ConstantRampAndCheck) {
  const Curve c = Curve::Constant(0.3);
  EXPECT_DOUBLE_EQ(c.At(-5), 0.3);
  EXPECT_DOUBLE_EQ(c.At(0), 0.3);
  EXPECT_DOUBLE_EQ(c.At(100), 0.3);
  EXPECT_DOUBLE_EQ(c.Min(), 0.3);
  EXPECT_DOUBLE_EQ(c.Max(), 0.3);
  EXPECT_EQ(c.Check(), "");

  const Curve r = Curve::Ramp(0, 1, 2, 1.5);
  EXPECT_DOUBLE_EQ(r.At(0), 0);
  EXPECT_DOUBLE_EQ(r.At(2), 0);
  EXPECT_DOUBLE_EQ(r.At(2.75), 0.5);
  EXPECT_DOUBLE_EQ(r.At(3.5), 1);
  EXPECT_DOUBLE_EQ(r.At(10), 1);
  EXPECT_DOUBLE_EQ(r.Min(), 0);
  EXPECT_DOUBLE_EQ(r.Max(), 1);
  EXPECT_EQ(r.Check(), "");

  const Curve step = Curve::Ramp(0, 1, 2, 0);
  EXPECT_DOUBLE_EQ(step.At(1.999), 0);
  EXPECT_DOUBLE_EQ(step.At(2), 1);  // the new value from the step's own time on (a live control's)
  EXPECT_DOUBLE_EQ(step.At(2.001), 1);

  EXPECT_NE(Curve({{1.0, 0.0}, {0.5, 1.0}}).Check(), "");
  EXPECT_NE(Curve({{0.0, std::nan("")}}).Check(), "");
  EXPECT_NE(Curve(std::vector<std::pair<double, double>>{}).Check(), "");
}

TEST(StylizerErrors, UnsortedStrengthCurveIsRefused) {
  const StyleBank bank = Bank(Walk(2.2));
  StylizeOptions options;
  options.strength = Curve({{1.0, 0.0}, {0.5, 1.0}});
  auto out = Stylize(TestModel(), Walk(1.6), {{&bank, Curve::Constant(1)}}, options);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(out.status().message(), HasSubstr("strength"));
}

}  // namespace
}  // namespace motionstyle
