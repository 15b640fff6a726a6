// The style converter on the real motion capture (dataset-2 walks): timing moves toward the
// style, turns survive, the output is as clean as real data, and nothing breaks over many
// random pairs. Each test prints the figures it judges, for bench/RESULTS.md and the README.
#include "motionstyle/stylizer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>

#include "motionstyle/gait.h"
#include "motionstyle/metrics.h"
#include "motionstyle/motion_codec.h"
#include "test_data.h"
#include "turn_classifier.h"

namespace motionstyle {
namespace {

// dataset-2 files of one content and style, e.g. ("walk", "active"), sorted.
std::vector<std::string> Files(const std::string& content, const std::string& style) {
  std::vector<std::string> out;
  for (const std::string& f : testing::RealBvhFiles("dataset-2"))
    if (std::filesystem::path(f).filename().string().rfind("dataset-2_" + content + "_" + style + "_", 0) == 0)
      out.push_back(f);
  return out;
}

const std::vector<std::string> kStyles = {"active", "elderly", "exhausted", "feminine", "masculine", "normal", "youthful"};

StyleBank Bank(const Clip& clip) {
  auto bank = BuildStyleBank(testing::BundledModel(), clip);
  EXPECT_TRUE(bank.ok()) << bank.status();
  return *std::move(bank);
}

Clip Stylized(const Clip& source, const StyleBank& bank, const StylizeOptions& options) {
  auto out = Stylize(testing::BundledModel(), source, {{&bank, Curve::Constant(1)}}, options);
  EXPECT_TRUE(out.ok()) << out.status();
  return out->clip;
}

TEST(StylizerRealData, ElasticMovesCadenceTowardTheStyleAndRigidDoesNot) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const FeatureLayout& layout = testing::BundledModel().layout;
  std::printf("style cadences (steps/s, mean of the first 6 straight walks):\n");
  for (const std::string& s : kStyles) {
    const auto files = Files("walk", s);
    double sum = 0;
    for (int i = 0; i < 6; ++i) sum += Cadence(layout, testing::ReadTestClip(files[i]));
    std::printf("  %-10s %.2f\n", s.c_str(), sum / 6);
  }
  // Sources of every style against the three styles whose cadence differs most from normal's.
  double src_gap = 0, elastic_gap = 0, rigid_gap = 0, plain_gap = 0;
  int pairs = 0;
  StylizeOptions elastic, rigid, plain;
  rigid.elastic = false;
  plain.tempo_weight = 0;  // the report's greedy search alone
  for (const std::string& source_style : kStyles) {
    for (const std::string style_style : {"active", "elderly", "masculine"}) {
      for (int k = 0; k < 2 && source_style != style_style; ++k) {
        const Clip source = testing::ReadTestClip(Files("walk", source_style)[k]);
        const Clip style = testing::ReadTestClip(Files("walk", style_style)[k + 2]);
        const double cs = Cadence(layout, source), ct = Cadence(layout, style);
        if (std::abs(cs - ct) < 0.15) continue;
        const StyleBank bank = Bank(style);
        const double ce = Cadence(layout, Stylized(source, bank, elastic));
        const double cr = Cadence(layout, Stylized(source, bank, rigid));
        const double cp = Cadence(layout, Stylized(source, bank, plain));
        std::printf("  %-9s -> %-9s source %.2f style %.2f | elastic %.2f plain-greedy %.2f rigid %.2f\n",
                    source_style.c_str(), style_style.c_str(), cs, ct, ce, cp, cr);
        src_gap += std::abs(cs - ct);
        elastic_gap += std::abs(ce - ct);
        plain_gap += std::abs(cp - ct);
        rigid_gap += std::abs(cr - ct);
        ++pairs;
      }
    }
  }
  std::printf("%d pairs: remaining cadence gap / source gap: elastic %.2f, plain greedy %.2f, rigid %.2f\n", pairs,
              elastic_gap / src_gap, plain_gap / src_gap, rigid_gap / src_gap);
  ASSERT_GE(pairs, 10);
  EXPECT_LE(elastic_gap / src_gap, 0.35);
  EXPECT_GE(rigid_gap / src_gap, 0.8);
}

TEST(StylizerRealData, TurnsSurviveAStraightStyle) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  // The classifier learns from the even-numbered files and is judged on the odd ones.
  std::vector<Clip> fit_turns, fit_straight, test_turns, straight_styles;
  for (const std::string& s : kStyles) {
    for (const char* content : {"walk-turn-left", "walk-turn-right"}) {
      const auto files = Files(content, s);
      for (std::size_t i = 0; i < files.size() && i < 12; ++i) (i % 2 == 0 ? fit_turns : test_turns).push_back(testing::ReadTestClip(files[i]));
    }
    const auto walks = Files("walk", s);
    for (std::size_t i = 0; i < walks.size() && i < 12; i += 2) fit_straight.push_back(testing::ReadTestClip(walks[i]));
    straight_styles.push_back(testing::ReadTestClip(walks[1]));
  }
  std::vector<const Clip*> turns, straight;
  for (const Clip& c : fit_turns) turns.push_back(&c);
  for (const Clip& c : fit_straight) straight.push_back(&c);
  const auto classifier = testing::TurnClassifier::Fit(testing::BundledModel(), turns, straight);

  std::vector<StyleBank> banks;
  for (const Clip& c : straight_styles) banks.push_back(Bank(c));
  StylizeOptions with, without;
  without.keep_content = false;
  int sources = 0, real_read = 0, kept_with = 0, kept_without = 0;
  double style_gain_with = 0, style_gain_without = 0;
  for (std::size_t i = 0; i < test_turns.size(); ++i) {
    const Clip& source = test_turns[i];
    const double turn = testing::TurnClassifier::RootTurn(testing::BundledModel(), source);
    if (std::abs(turn) < 0.8) continue;
    const int truth = turn > 0 ? 1 : -1;
    const StyleBank& bank = banks[(i / 2 + 1) % banks.size()];  // another style's straight walk
    ++sources;
    real_read += classifier.Direction(source) == truth;
    const Clip a = Stylized(source, bank, with), b = Stylized(source, bank, without);
    kept_with += classifier.Direction(a) == truth;
    kept_without += classifier.Direction(b) == truth;
    // Style carried over: the output's latent statistics against the style's, relative to the
    // source's distance from the style (below 1: closer to the style than the source was).
    auto distance = [&](const Clip& c) {
      const RowMatrixXf z = EncodeFeatures(testing::BundledModel(), *ModelFeatures(testing::BundledModel(), c));
      const LatentStatistics s = FitLatentStatistics({&z});
      return (s.mean - bank.statistics.mean).norm() + (s.colour - bank.statistics.colour).norm();
    };
    const double d_source = distance(source);
    style_gain_with += distance(a) / d_source;
    style_gain_without += distance(b) / d_source;
  }
  std::printf("%d turning sources (root turn > 0.8 rad), classifier threshold %.3f\n", sources, classifier.threshold());
  std::printf("  read as turning in the right direction: real %d (%.0f%%), stylised with content kept %d (%.0f%%), "
              "without %d (%.0f%%)\n", real_read, 100.0 * real_read / sources, kept_with, 100.0 * kept_with / sources,
              kept_without, 100.0 * kept_without / sources);
  std::printf("  style distance output/source (latent mean + covariance root): with %.2f, without %.2f\n",
              style_gain_with / sources, style_gain_without / sources);
  ASSERT_GE(sources, 40);
  EXPECT_GE(kept_with, 0.95 * sources);  // issue 10's offline bar (the content window follows the turn)
  EXPECT_LT(style_gain_with / sources, 0.8);
}

// The converter's identity: the foot clean-up is a separate pass that moves the legs on
// purpose (the plain reconstruction skates), so it is judged off and reported on.
TEST(StylizerRealData, StylisingWithItselfStaysNearTheReconstruction) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model& model = testing::BundledModel();
  StylizeOptions converter;
  converter.clean_up_feet = false;
  for (const std::string s : {"normal", "active", "elderly", "masculine"}) {
    const Clip clip = testing::ReadTestClip(Files("walk", s)[3]);
    const StyleBank bank = Bank(clip);
    const double reconstruction = MeanJointPositionError(model.layout, clip, *ReconstructClip(model, clip));
    const double stylised = MeanJointPositionError(model.layout, clip, Stylized(clip, bank, converter));
    const double with_feet = MeanJointPositionError(model.layout, clip, Stylized(clip, bank, StylizeOptions()));
    std::printf("  walk %-9s reconstruction %.2f cm, stylised with itself %.2f cm (%.2fx), with the foot clean-up "
                "%.2f cm\n", s.c_str(), reconstruction, stylised, stylised / reconstruction, with_feet);
    EXPECT_LE(stylised, 1.5 * reconstruction) << s;
  }
}

// Skating and jerk of stylised walks against the real walks' own, for both root modes and
// with and without the smoothing of decoded rotations.
TEST(StylizerRealData, SkatingAndJerkStayNearRealData) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const FeatureLayout& layout = testing::BundledModel().layout;
  struct Variant {
    const char* name;
    StylizeOptions options;
    double skating = 0, jerk = 0;
  };
  std::vector<Variant> variants(6);
  variants[0].name = "defaults (root as source, feet, smoothed)";
  variants[1].name = "no foot clean-up";
  variants[1].options.clean_up_feet = false;
  variants[2].name = "no foot clean-up, no smoothing";
  variants[2].options.clean_up_feet = false;
  variants[2].options.smoothing_frames = 0;
  variants[3].name = "root at style stride";
  variants[3].options.root = RootMode::kStyleStride;
  variants[4].name = "root at style stride, no foot clean-up";
  variants[4].options.root = RootMode::kStyleStride;
  variants[4].options.clean_up_feet = false;
  variants[5].name = "plain method (rigid, no prior, content, smoothing, feet)";
  variants[5].options.elastic = false;
  variants[5].options.keep_content = false;
  variants[5].options.smoothing_frames = 0;
  variants[5].options.clean_up_feet = false;
  double real_skating = 0, real_jerk = 0;
  int n = 0;
  for (std::size_t i = 0; i < kStyles.size(); ++i) {
    for (int k = 0; k < 2; ++k) {
      const Clip source = testing::ReadTestClip(Files("walk", kStyles[i])[4 + k]);
      const StyleBank bank = Bank(testing::ReadTestClip(Files("walk", kStyles[(i + 1 + k) % kStyles.size()])[6]));
      real_skating += FootSkating(layout, source);
      real_jerk += MeanJointJerk(layout, source);
      for (Variant& v : variants) {
        const Clip out = Stylized(source, bank, v.options);
        v.skating += FootSkating(layout, out);
        v.jerk += MeanJointJerk(layout, out);
      }
      ++n;
    }
  }
  std::printf("%d stylised walks; real walks: skating %.1f cm/s, jerk %.0f cm/s^3\n", n, real_skating / n, real_jerk / n);
  for (const Variant& v : variants)
    std::printf("  %-58s skating %.1f cm/s (%.2fx real), jerk %.0f cm/s^3 (%.2fx real)\n", v.name, v.skating / n,
                v.skating / real_skating, v.jerk / n, v.jerk / real_jerk);
  // The defaults (smoothed, root as the source) are judged; the rest is reported.
  EXPECT_LE(variants[0].skating, 1.5 * real_skating);
  EXPECT_LE(variants[0].jerk, 1.5 * real_jerk);
}

TEST(StylizerRealData, RandomPairsAreFiniteWithExactBoneLengths) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const std::vector<std::string> files = testing::RealBvhFiles("dataset-2");
  std::mt19937 random(7);
  std::uniform_int_distribution<std::size_t> pick(0, files.size() - 1);
  std::uniform_real_distribution<double> strength(0, 1);
  double worst_bone = 0;
  for (int i = 0; i < 100; ++i) {
    const std::string source_file = files[pick(random)], style_file = files[pick(random)];
    const Clip source = testing::ReadTestClip(source_file);
    const StyleBank bank = Bank(testing::ReadTestClip(style_file));
    StylizeOptions options;
    options.strength = Curve::Constant(strength(random));
    options.elastic = i % 4 != 0;
    options.root = i % 3 == 0 ? RootMode::kStyleStride : RootMode::kSourceTime;
    const Clip out = Stylized(source, bank, options);
    ASSERT_TRUE(AllFinite(out)) << source_file << " with " << style_file;
    worst_bone = std::max(worst_bone, MaxBoneLengthError(out, source));
  }
  std::printf("100 random pairs: all finite, largest bone-length error %.2g cm\n", worst_bone);
  EXPECT_LE(worst_bone, 1e-3);
}

}  // namespace
}  // namespace motionstyle
