// Issue 11's gesture figures: do gestures survive a walking style? dataset-1's takes of the
// gesture kinds given (every style variant of each; take ids that are multiples of 5 are never
// read), each stylised offline with dataset-2 walking style clips, two ways: the whole body
// (where the converter's gesture term, ConverterOptions::keep_gestures, decides what to keep;
// --no-gestures turns it off), and the style on `--parts` only (default lower-body: the arms
// stay the source's). What is read, per pair:
// - raise kinds: the highest hand over the clip minus the head at that frame; the source's
//   gesture counts when its hand goes above its head, and is kept when the output's does too;
// - wave kinds: the period of the waving hand's side-to-side motion (the source's hand that
//   moves most, the same hand in the output; its position relative to the chest on its main
//   horizontal axis, the first autocorrelation peak in 0.25-2 s); kept when the output's is
//   within 15 % of the source's.
// Then whether the legs still take the style: the lower body's style distance
// (style_distance.h on the pelvis and legs; 0 = dataset-2 real walks of the style but the
// style clip, 1 = ten normal walks) of the gesture takes, their outputs with and without the
// gesture term, and ten other normal walks stylised the same way. --verbose lists the pairs
// that lose their gesture.
//
//   MOTIONSTYLE_DATA=/work/shared/data build/bench/gesture_quality [--raise bye,byebye,guide,respond,call]
//       [--wave bye,byebye] [--styles elderly_001,active_001] [--parts lower-body] [--rigid] [--no-gestures]
//       [--gesture-near 0.4] [--gesture-far 0.75] [--verbose] [--oracle-stance]
//
// --oracle-stance, a diagnostic: in the standing table, each walking bank's mean posture is
// replaced by the model's plus the style's real standing takes' mean less the normal takes'
// (in-sample: how far the right posture alone would go on that measure, not a method).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "motionstyle/bvh.h"
#include "motionstyle/features.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/rig.h"
#include "motionstyle/metrics.h"
#include "motionstyle/style_distance.h"
#include "motionstyle/stylizer.h"
#include "quality_support.h"
#include "test_data.h"

namespace motionstyle {
namespace {

using bench::Die;
using bench::OrDie;
Clip Read(const std::string& path) { return bench::ReadClipOrDie(path); }

struct Joints {
  int head, chest, left_hand, right_hand;
};

// The highest hand above the head over the clip (cm; negative: never above it).
double HandAboveHead(const Clip& clip, const Joints& j) {
  const std::vector<Vec3> p = WorldPositions(clip);
  const int J = clip.num_joints();
  double best = -1e9;
  for (int f = 0; f < clip.num_frames; ++f)
    best = std::max(best, std::max(p[f * J + j.left_hand].y(), p[f * J + j.right_hand].y()) - p[f * J + j.head].y());
  return best;
}

// The waving hand's side-to-side period (seconds; 0 when none is found): of the hand that
// moves most (*hand: which, -1 to find it), else of *hand.
double WavePeriod(const Clip& clip, const Joints& j, int* waving) {
  const std::vector<Vec3> p = WorldPositions(clip);
  const int J = clip.num_joints(), n = clip.num_frames;
  double best_period = 0, best_variance = 0;
  const int given = *waving;
  for (int hand : {j.left_hand, j.right_hand}) {
    if (given >= 0 && hand != given) continue;
    Eigen::MatrixXd xz(n, 2);
    for (int f = 0; f < n; ++f) {
      const Vec3 d = p[f * J + hand] - p[f * J + j.chest];
      xz(f, 0) = d.x();
      xz(f, 1) = d.z();
    }
    xz.rowwise() -= xz.colwise().mean();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> pca(xz.transpose() * xz / n);
    const Eigen::VectorXd s = xz * pca.eigenvectors().col(1);  // the main axis
    const double variance = s.squaredNorm() / n;
    if (variance <= best_variance) continue;
    // The first autocorrelation peak after it has gone negative, within 0.25-2 s.
    const int lo = static_cast<int>(0.25 * clip.frame_rate), hi = std::min(n / 2, static_cast<int>(2 * clip.frame_rate));
    std::vector<double> r(hi + 2, 0);
    for (int lag = 0; lag <= hi + 1; ++lag)
      for (int f = 0; f + lag < n; ++f) r[lag] += s[f] * s[f + lag];
    int lag = 0;
    bool negative = false;
    for (int l = 1; l <= hi; ++l) {
      if (r[l] < 0) negative = true;
      if (negative && l >= lo && r[l] > r[l - 1] && r[l] >= r[l + 1] && r[l] > 0) {
        lag = l;
        break;
      }
    }
    best_variance = variance;
    best_period = lag > 0 ? lag / clip.frame_rate : 0;
    *waving = hand;
  }
  return best_period;
}

std::vector<std::string> List(const std::string& s) { return absl::StrSplit(s, ',', absl::SkipEmpty()); }

}  // namespace
}  // namespace motionstyle

int main(int argc, char** argv) {
  using namespace motionstyle;
  std::string raise = "bye,byebye,guide,respond,call", wave = "bye,byebye", styles = "elderly_001,active_001",
              parts = "lower-body";
  bool rigid = false, no_gestures = false, verbose = false, oracle_stance = false;
  double near = StylizeOptions().gesture_near, far = StylizeOptions().gesture_far;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      std::printf("usage: MOTIONSTYLE_DATA=DIR gesture_quality [--raise R] [--wave W] [--styles S] [--parts P]\n"
                  "  [--gesture-near 0.4] [--gesture-far 0.75] [--rigid] [--no-gestures] [--verbose] [--oracle-stance]\n"
                  "Issue 11's gestures against walking styles (bench/RESULTS.md).\n");
      return 0;
    }
    const std::map<std::string, bool*> switches = {
        {"--rigid", &rigid}, {"--no-gestures", &no_gestures}, {"--verbose", &verbose}, {"--oracle-stance", &oracle_stance}};
    if (const auto it = switches.find(flag); it != switches.end()) {
      *it->second = true;
      continue;
    }
    if (i + 1 >= argc) Die(flag + " needs a value");
    ++i;
    if (flag == "--raise") raise = argv[i];
    else if (flag == "--wave") wave = argv[i];
    else if (flag == "--styles") styles = argv[i];
    else if (flag == "--parts") parts = argv[i];
    else if (flag == "--gesture-near") near = std::atof(argv[i]);
    else if (flag == "--gesture-far") far = std::atof(argv[i]);
    else Die("unknown flag " + flag + " (--raise, --wave, --styles, --parts, --gesture-near, --gesture-far, --rigid, --no-gestures, --verbose, --oracle-stance)");
  }
  if (!testing::HaveRealData()) Die("no bandai data under " + testing::DataDir() + ": set MOTIONSTYLE_DATA");
  const std::string d2 = testing::DataDir() + "/bandai/dataset-2";
  const Model model = OrDie(LoadModel(DefaultModelPath()), "model");
  const Rig rig = OrDie(ModelRig(model), "rig");
  const Joints joints{rig.joint(Role::kHead), rig.joint(Role::kChest), rig.joint(Role::kLeftHand),
                      rig.joint(Role::kRightHand)};
  std::vector<StyleBank> banks;
  const std::vector<std::string> bank_names = List(styles);
  for (const std::string& s : bank_names)
    banks.push_back(OrDie(BuildStyleBank(model, Read(d2 + "/dataset-2_walk_" + s + ".bvh")), s));
  const BodyMask mask = OrDie(MakeBodyMask(model, parts), "--parts");
  // Each walking style's standing take for the third way below: its dataset-1 bow (a kind
  // neither raised nor waved, so no source is its own style clip).
  const std::map<std::string, std::string> dataset1_style = {{"elderly", "old"},       {"active", "active"},
                                                             {"exhausted", "tired"},   {"feminine", "feminine"},
                                                             {"masculine", "masculinity"}, {"youthful", "childish"}};
  std::vector<std::optional<StyleBank>> bows;
  for (const std::string& s : bank_names) {
    const auto style = dataset1_style.find(s.substr(0, s.find('_')));
    const std::vector<std::string> bow =
        style == dataset1_style.end() ? std::vector<std::string>{}
                                      : testing::RealTakes("dataset-1", "dataset-1_bow_" + style->second + "_");
    bows.push_back(bow.empty() ? std::nullopt : std::optional<StyleBank>(OrDie(BuildStyleBank(model, Read(bow[0])), bow[0])));
  }
  StylizeOptions options;
  options.elastic = !rigid;
  options.keep_gestures = !no_gestures;
  options.gesture_near = near;
  options.gesture_far = far;
  std::printf("gestures against walking styles (%s)%s; the style on the whole body, and on %s only\n",
              styles.c_str(), rigid ? ", rigid" : "", parts.c_str());
  std::printf("%-10s %-6s %8s %8s %16s %16s %16s\n", "kind", "test", "takes", "gesture", "kept: whole", "kept: parts",
              "kept: + bow take");
  std::vector<std::string> gesture_takes;
  for (int is_wave = 0; is_wave < 2; ++is_wave)
    for (const std::string& kind : List(is_wave ? wave : raise)) {
      int takes = 0, gestures = 0, pairs = 0, kept_whole = 0, kept_parts = 0, pair_pairs = 0, kept_pair = 0;
      for (const std::string& path : testing::RealTakes("dataset-1", "dataset-1_" + kind + "_")) {
        const Clip source = Read(path);
        ++takes;
        int waving = -1;  // the source's waving hand, measured in the outputs too
        const double want = is_wave ? WavePeriod(source, joints, &waving) : HandAboveHead(source, joints);
        if (!(want > 0)) continue;  // no gesture to keep in this take
        ++gestures;
        if (std::find(gesture_takes.begin(), gesture_takes.end(), path) == gesture_takes.end()) gesture_takes.push_back(path);
        for (const StyleBank& bank : banks) {
          const std::size_t b = &bank - banks.data();
          // The whole body, the style on --parts, and the walk with its bow as standing take.
          for (int way = 0; way < 3; ++way) {
            if (way == 2 && !bows[b]) continue;
            std::vector<WeightedStyle> styles = {WeightedStyle(&bank, Curve::Constant(1), way == 1 ? mask : BodyMask())};
            if (way == 2)
              styles = {WeightedStyle(&bank, Curve::Constant(1), {}, Stance::kStepping),
                        WeightedStyle(&*bows[b], Curve::Constant(1), {}, Stance::kStanding)};
            const Clip out = OrDie(Stylize(model, source, styles, options), path).clip;
            int hand = waving;
            const double got = is_wave ? WavePeriod(out, joints, &hand) : HandAboveHead(out, joints);
            const bool kept = is_wave ? std::abs(got - want) <= 0.15 * want : got > 0;
            (way == 0 ? kept_whole : way == 1 ? kept_parts : kept_pair) += kept;
            pair_pairs += way == 2;
            if (verbose && !kept)
              std::printf("  lost (%s): %s with %s: source %.2f, output %.2f\n",
                          way == 0 ? "whole" : way == 1 ? "parts" : "+ bow", std::filesystem::path(path).stem().c_str(),
                          bank_names[b].c_str(), want, got);
          }
          ++pairs;
        }
      }
      std::printf("%-10s %-6s %8d %8d %9d of %3d %9d of %3d %9d of %3d\n", kind.c_str(), is_wave ? "wave" : "raise",
                  takes, gestures, kept_whole, pairs, kept_parts, pairs, kept_pair, pair_pairs);
    }

  // Do the legs still take the style? The lower body's style distance (style_distance.h on
  // the legs' joints; 0 = real walks of the style, 1 = normal walks) of the gesture takes'
  // outputs, with and without the gesture term, beside normal walks stylised the same way.
  StyleDistanceOptions lower;
  const BodyMask legs = OrDie(MakeBodyMask(model, "lower-body"), "lower-body");
  for (int j = 0; j < model.layout.skeleton.num_joints(); ++j)
    if (legs.at(j) > 0) lower.joints.push_back(j);
  const std::vector<std::string> normal = testing::RealTakes("dataset-2", "dataset-2_walk_normal_");
  if (normal.size() < 20) Die("fewer than 20 normal walks under " + d2);
  std::vector<Clip> neutral_clips, walks;
  for (std::size_t i = 0; i < 20; ++i) (i < 10 ? neutral_clips : walks).push_back(Read(normal[i]));
  std::vector<const Clip*> neutral;
  for (const Clip& c : neutral_clips) neutral.push_back(&c);
  std::vector<StyleReference> walk_references;  // per bank, for the stance pairs' walks below
  std::printf("\nlower-body style distance (0 = real walks of the style, 1 = normal walks; means over the clips "
              "of at least %d frames)\n%-14s %22s %22s %22s %22s\n", MinimumStyleFrames(model.layout.frame_rate, lower),
              "style", "gestures, gesture term", "gestures, without it", "the gesture sources", "10 normal walks");
  for (std::size_t b = 0; b < banks.size(); ++b) {
    const std::string style_name = bank_names[b].substr(0, bank_names[b].find('_'));
    std::vector<Clip> real;
    for (const std::string& path : testing::RealTakes("dataset-2", "dataset-2_walk_" + style_name + "_"))
      if (path.find(bank_names[b]) == std::string::npos) real.push_back(Read(path));  // not the style clip
    std::vector<const Clip*> reference;
    for (const Clip& c : real) reference.push_back(&c);
    const StyleReference ref = OrDie(BuildStyleReference(model.layout, reference, neutral, lower), "lower-body reference");
    walk_references.push_back(ref);
    auto measure = [&](const Clip& clip) -> std::optional<double> {
      auto d = StyleFrechetDistance(model.layout, ref, clip);
      return d.ok() ? NormalisedStyleDistance(ref, *d) : std::nullopt;
    };
    auto stylized = [&](const Clip& source, bool keep_gestures) {
      StylizeOptions o = options;
      o.keep_gestures = keep_gestures;
      return OrDie(Stylize(model, source, {WeightedStyle(&banks[b])}, o), "stylize").clip;
    };
    double sum[4] = {0, 0, 0, 0}, skating[3] = {0, 0, 0};
    int count[4] = {0, 0, 0, 0};
    auto add = [&](int column, std::optional<double> d) {
      if (d) sum[column] += *d, ++count[column];
    };
    for (const std::string& path : gesture_takes) {
      const Clip source = Read(path), with = stylized(source, true), without = stylized(source, false);
      add(0, measure(with));
      add(1, measure(without));
      add(2, measure(source));
      skating[0] += FootSkating(model.layout, with) / gesture_takes.size();
      skating[1] += FootSkating(model.layout, without) / gesture_takes.size();
      skating[2] += FootSkating(model.layout, source) / gesture_takes.size();
    }
    for (const Clip& walk : walks) add(3, measure(stylized(walk, true)));
    std::printf("%-14s", bank_names[b].c_str());
    for (int c = 0; c < 4; ++c) std::printf(" %15.3f (%3d)", count[c] ? sum[c] / count[c] : NAN, count[c]);
    std::printf("\n%-14s %22.1f %22.1f %22.1f   foot skating, cm/s (every gesture take)\n", "", skating[0], skating[1],
                skating[2]);
  }

  // A standing person is never close to a walk: the same lower-body distance, but against
  // dataset-1's real standing gestures of the style (bow, bye, byebye, guide: one take each;
  // 0 = those, 1 = their normal takes), for the normal takes stylised.
  const std::vector<std::string> standing = {"bow", "bye", "byebye", "guide"};
  std::vector<Clip> standing_normal;
  for (const std::string& g : standing)
    for (const std::string& path : testing::RealTakes("dataset-1", "dataset-1_" + g + "_normal_")) standing_normal.push_back(Read(path));
  std::vector<const Clip*> standing_neutral;
  for (const Clip& c : standing_normal) standing_neutral.push_back(&c);
  std::printf("\nlower-body style distance against real standing gestures of the style (%zu normal takes of "
              "bow, bye, byebye, guide; 0 = the style's takes of them, 1 = the normal ones)\n%-14s %22s %22s %22s %22s %22s\n",
              standing_normal.size(), "style", "outputs, gesture term", "outputs, without it", "the style's, left out",
              "standing style clips", "walk + standing take");
  // The walks of the table above (0 = real walks of the style), stylised with the walk alone
  // and with the walk and each standing take as one style (WeightedStyle::stance).
  std::vector<std::string> walk_lines;
  for (std::size_t b = 0; b < banks.size(); ++b) {
    const auto style = dataset1_style.find(bank_names[b].substr(0, bank_names[b].find('_')));
    if (style == dataset1_style.end()) continue;
    std::vector<Clip> real;
    std::vector<std::string> standing_paths;
    for (const std::string& g : standing)
      for (const std::string& path : testing::RealTakes("dataset-1", "dataset-1_" + g + "_" + style->second + "_")) {
        real.push_back(Read(path));
        standing_paths.push_back(path);
      }
    auto reference_of = [&](int left_out) {
      std::vector<const Clip*> reference;
      for (std::size_t i = 0; i < real.size(); ++i)
        if (static_cast<int>(i) != left_out) reference.push_back(&real[i]);
      return OrDie(BuildStyleReference(model.layout, reference, standing_neutral, lower), "standing reference");
    };
    const StyleReference ref = reference_of(-1);
    if (oracle_stance) {
      auto mean_of = [&](const std::vector<Clip>& clips) {
        Eigen::RowVectorXf sum = Eigen::RowVectorXf::Zero(model.layout.pose_dim());
        double frames = 0;
        for (const Clip& c : clips) {
          const Features f = OrDie(ToFeatures(model.layout, c), "features");
          sum += f.pose.colwise().sum();
          frames += f.pose.rows();
        }
        return (sum / frames).eval();
      };
      banks[b].mean_pose = model.normalisation.mean.transpose() + mean_of(real) - mean_of(standing_normal);
    }
    double sum[5] = {0, 0, 0, 0, 0}, skating[5] = {0, 0, 0, 0, 0};
    int count[5] = {0, 0, 0, 0, 0}, clips[5] = {0, 0, 0, 0, 0};
    auto add = [&](int column, const StyleReference& r, const Clip& clip) {
      auto d = StyleFrechetDistance(model.layout, r, clip);
      const std::optional<double> n = d.ok() ? NormalisedStyleDistance(r, *d) : std::nullopt;
      if (n) sum[column] += *n, ++count[column];
      skating[column] += FootSkating(model.layout, clip);
      ++clips[column];
    };
    for (const Clip& source : standing_normal)
      for (bool keep : {true, false}) {
        StylizeOptions o = options;
        o.keep_gestures = keep;
        add(keep ? 0 : 1, ref, OrDie(Stylize(model, source, {WeightedStyle(&banks[b])}, o), "stylize").clip);
      }
    // What the converter reaches when its style clip stands too: the normal takes stylised
    // with each standing take of the style, against the reference without that take.
    for (std::size_t i = 0; i < real.size(); ++i) {
      const StyleReference without_it = reference_of(static_cast<int>(i));
      add(2, without_it, real[i]);
      const StyleBank standing_bank = OrDie(BuildStyleBank(model, real[i]), "standing style clip");
      const std::vector<WeightedStyle> pair = {WeightedStyle(&banks[b], Curve::Constant(1), {}, Stance::kStepping),
                                               WeightedStyle(&standing_bank, Curve::Constant(1), {}, Stance::kStanding)};
      for (const Clip& source : standing_normal) {
        add(3, without_it, OrDie(Stylize(model, source, {WeightedStyle(&standing_bank)}, options), "stylize").clip);
        add(4, without_it, OrDie(Stylize(model, source, pair, options), "stylize").clip);
      }
      // The walks: the walk alone, and with this standing take beside it.
      double walk_sum[2] = {0, 0};
      int walk_count[2] = {0, 0};
      for (const Clip& w : walks)
        for (int with_take = 0; with_take < 2; ++with_take) {
          const Clip out = OrDie(Stylize(model, w, with_take ? pair : std::vector<WeightedStyle>{WeightedStyle(&banks[b])}, options),
                                 "stylize").clip;
          auto d = StyleFrechetDistance(model.layout, walk_references[b], out);
          if (const std::optional<double> n = d.ok() ? NormalisedStyleDistance(walk_references[b], *d) : std::nullopt)
            walk_sum[with_take] += *n, ++walk_count[with_take];
        }
      walk_lines.push_back(absl::StrCat(bank_names[b], " + ", std::filesystem::path(standing_paths[i]).stem().string(), ": ",
                                        absl::StrFormat("%.3f (%d) -> %.3f (%d)", walk_sum[0] / walk_count[0], walk_count[0],
                                                        walk_sum[1] / walk_count[1], walk_count[1])));
    }
    std::printf("%-14s", bank_names[b].c_str());
    for (int c = 0; c < 5; ++c) std::printf(" %15.3f (%3d)", count[c] ? sum[c] / count[c] : NAN, count[c]);
    std::printf("\n%-14s", "");
    for (int c = 0; c < 5; ++c) std::printf(" %22.1f", clips[c] ? skating[c] / clips[c] : NAN);
    std::printf("   foot skating, cm/s\n");
  }
  std::printf("\nwalks' lower-body style distance (the first table's reference; %zu normal walks), the walk alone -> "
              "the walk and a standing take as one style:\n", walks.size());
  for (const std::string& line : walk_lines) std::printf("  %s\n", line.c_str());
  return 0;
}
