// The style distance on the real motion capture: real walks of a style that no reference
// contains are near 0 of their own style and nearer their own style than any other; normal
// walks that are not in the neutral set are near 1 of every style. The same at the minimum
// length (2 s). Figures of the converters are in bench/style_quality.cc.
#include "motionstyle/style_distance.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "motionstyle/stream_stylizer.h"
#include "motionstyle/stylizer.h"
#include "test_data.h"

namespace motionstyle {
namespace {

const char* const kStyles[] = {"active", "elderly", "exhausted", "feminine", "masculine", "youthful"};
constexpr int kNumStyles = 6;
constexpr int kHeldOut = 3;  // the last takes of each style: in no reference

// dataset-2's straight walks of `style`, sorted by name.
std::vector<Clip> Walks(const std::string& style) {
  std::vector<Clip> clips;
  for (const std::string& path : testing::RealTakes("dataset-2", "dataset-2_walk_" + style + "_"))
    clips.push_back(testing::ReadTestClip(path));
  return clips;
}

std::vector<const Clip*> Pointers(const std::vector<Clip>& clips, std::size_t from, std::size_t to) {
  std::vector<const Clip*> out;
  for (std::size_t i = from; i < to; ++i) out.push_back(&clips[i]);
  return out;
}

TEST(StyleDistanceRealData, HeldOutWalksAreRecognisedAndNormalWalksAreFar) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const FeatureLayout& layout = testing::BundledModel().layout;
  const std::vector<Clip> normal = Walks("normal");
  ASSERT_GE(normal.size(), 16u);
  const std::vector<const Clip*> neutral = Pointers(normal, 0, 10);  // the rest are held out
  std::vector<std::vector<Clip>> walks(kNumStyles);
  std::vector<StyleReference> references;
  for (int s = 0; s < kNumStyles; ++s) {
    walks[s] = Walks(kStyles[s]);
    ASSERT_GE(walks[s].size(), kHeldOut + 8u) << kStyles[s];
    auto reference = BuildStyleReference(layout, Pointers(walks[s], 0, walks[s].size() - kHeldOut), neutral);
    ASSERT_TRUE(reference.ok()) << reference.status();
    references.push_back(*std::move(reference));
  }
  auto distances = [&](const Clip& clip) {
    std::vector<double> d;
    for (const StyleReference& r : references) d.push_back(*NormalisedStyleDistance(r, *StyleFrechetDistance(layout, r, clip)));
    return d;
  };

  // Held-out real walks of each style, whole and cut to the minimum length (their first 2 s).
  int recognised = 0, recognised_short = 0, count = 0;
  double sum = 0, sum_short = 0;
  for (int s = 0; s < kNumStyles; ++s)
    for (std::size_t i = walks[s].size() - kHeldOut; i < walks[s].size(); ++i) {
      const Clip& clip = walks[s][i];
      const std::vector<double> d = distances(clip);
      const std::vector<double> d_short = distances(SubClip(clip, 0, MinimumStyleFrames(clip.frame_rate)));
      recognised += std::min_element(d.begin(), d.end()) - d.begin() == s;
      recognised_short += std::min_element(d_short.begin(), d_short.end()) - d_short.begin() == s;
      sum += d[s], sum_short += d_short[s], ++count;
      std::printf("%-10s take %zu: own style %.2f (2 s: %.2f), nearest other %.2f\n", kStyles[s], i, d[s], d_short[s],
                  [&] {
                    double best = 1e9;
                    for (int o = 0; o < kNumStyles; ++o)
                      if (o != s) best = std::min(best, d[o]);
                    return best;
                  }());
    }
  std::printf("held-out real walks: mean %.2f of their own style, recognised %d of %d; first 2 s: mean %.2f, %d of %d\n",
              sum / count, recognised, count, sum_short / count, recognised_short, count);
  // Measured: mean 0.06, 17 of 18 recognised (an exhausted take is nearer active); first 2 s:
  // mean 0.34, 17 of 18.
  EXPECT_GE(recognised, 15);
  EXPECT_LT(sum / count, 0.25);
  EXPECT_GE(recognised_short, 14);
  EXPECT_LT(sum_short / count, 0.6);

  // Normal walks outside the neutral set: about 1 from every style.
  double normal_sum = 0;
  int normal_count = 0;
  for (std::size_t i = 10; i < normal.size(); ++i)
    for (double d : distances(normal[i])) normal_sum += d, ++normal_count;
  std::printf("held-out normal walks: mean %.2f from the six styles\n", normal_sum / normal_count);
  // Measured: 0.97.
  EXPECT_NEAR(normal_sum / normal_count, 1, 0.2);
}

// `source` through a default stream of `style` (8-frame messages) with this neutral prior.
Clip Streamed(const Model& model, const StyleBank& style, const StyleBank* neutral_prior, const Clip& source) {
  StreamOptions options;
  options.neutral_prior = neutral_prior;
  auto stream = StreamStylizer::Create(model, {&style}, {1.0}, options);
  EXPECT_TRUE(stream.ok()) << stream.status();
  std::vector<StreamFrame> frames;
  for (int f = 0; f < source.num_frames; f += 8)
    EXPECT_TRUE((*stream)->Push(SubClip(source, f, std::min(source.num_frames, f + 8)), &frames).ok());
  (*stream)->Finish(&frames);
  Clip out = RestClip(source.skeleton, static_cast<int>(frames.size()), source.frame_rate);
  for (int f = 0; f < out.num_frames; ++f)
    for (int j = 0; j < out.num_joints(); ++j)
      out.rotation(f, j) = frames[f].rotations[j], out.translation(f, j) = frames[f].translations[j];
  return out;
}

// The server's default stream whitens with the bundled neutral walk (DefaultNeutralPriorPath)
// until the stream's own statistics take over: it keeps about as much of the style as the
// offline converter, where the first style's own statistics as the prior lost much of it.
TEST(StyleDistanceRealData, TheDefaultStreamKeepsTheStyleAsOfflineDoes) {
  MOTIONSTYLE_REQUIRE_REAL_DATA();
  const Model& model = testing::BundledModel();
  const FeatureLayout& layout = model.layout;
  const std::vector<Clip> normal = Walks("normal");
  ASSERT_GE(normal.size(), 10u);
  const std::vector<const Clip*> neutral = Pointers(normal, 0, 10);
  const StyleBank neutral_walk = *BuildStyleBank(model, testing::ReadTestClip(DefaultNeutralPriorPath()));
  double offline = 0, stream = 0, style_prior = 0;
  int n = 0;
  for (const char* style : {"active", "feminine", "masculine"}) {
    const std::vector<Clip> walks = Walks(style);
    ASSERT_GE(walks.size(), 4u) << style;
    const StyleReference reference = *BuildStyleReference(layout, Pointers(walks, 1, walks.size()), neutral);
    const StyleBank bank = *BuildStyleBank(model, walks[0]);
    for (int i : {1, 2, 3}) {  // not normal walk 001, the neutral prior itself
      const auto d = [&](const Clip& c) { return *NormalisedStyleDistance(reference, *StyleFrechetDistance(layout, reference, c)); };
      const double o = d(Stylize(model, normal[i], {{&bank, Curve::Constant(1)}}, StylizeOptions())->clip);
      const double a = d(Streamed(model, bank, &neutral_walk, normal[i])), b = d(Streamed(model, bank, nullptr, normal[i]));
      std::printf("%-9s source %d: offline %.2f, stream %.2f, stream with the style's statistics %.2f\n", style, i, o, a, b);
      offline += o, stream += a, style_prior += b, ++n;
    }
  }
  std::printf("mean style distance: offline %.2f, default stream %.2f, with the style's statistics %.2f\n", offline / n,
              stream / n, style_prior / n);
  // Measured: offline 0.16, default stream 0.19, with the style's statistics 0.37.
  EXPECT_LE(stream / n, offline / n + 0.08);
  EXPECT_LT(stream / n, style_prior / n - 0.1);
}

}  // namespace
}  // namespace motionstyle
