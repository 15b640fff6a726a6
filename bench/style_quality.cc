// Issue 10's table: the same real pairs through every path, side by side. Offline (the
// engine's Stylize, as `motionstyle stylize` does) and through the streaming converter
// (StreamStylizer in 8-frame messages, as the server runs it: default options with the
// server's default neutral prior; low latency; each without the foot clean-up; with another
// normal walk as the neutral prior; with the first style's statistics as the prior (no neutral
// prior); with the source itself as the statistics prior, the service's
// source_statistics_style_id). Judged by the converter-independent style distance
// (style_distance.h) to real walks of the target style, and by the cadence gap left, foot
// skating and jerk against real walks, and whether turning walks still read as turns. Also
// the normal sources themselves (1 by construction, on average) and real walks of each style
// held out of every reference (should be about 0).
//
//   MOTIONSTYLE_DATA=/work/shared/data build/bench/style_quality [--sources 10] [--styles-per 2] [--held-out 3]
//       [--components 12] [--window 1] [--foot-strength 0.7] [--foot-threshold 2] [--foot-smoothing 0]
//       [--foot-release 6] [--foot-lookahead 6] [--gestures 1] [--gesture-near 0.4] [--gesture-far 0.75]
//       [--turn-window 0.6]
//
// Data: dataset-2 straight walks. Per style (active, elderly, exhausted, feminine, masculine,
// youthful): the first `--styles-per` takes are style clips, the last `--held-out` are never
// in a reference; the rest are the reference (minus the style clip of each pair). Sources:
// the first `--sources` normal walks, also the neutral set. Takes whose id is a multiple of 5
// are never read. "Recognised": the style whose reference gives the lowest normalised
// distance is the target. Turns: as stylizer_real_data_test's TurnsSurviveAStraightStyle.
// The --foot-* flags set both paths' foot clean-up (foot_contact_cleanup.h) and the stream's
// wait for it.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <omp.h>

#include "motionstyle/gait.h"
#include "motionstyle/metrics.h"
#include "motionstyle/stream_stylizer.h"
#include "motionstyle/style_distance.h"
#include "motionstyle/stylizer.h"
#include "quality_support.h"
#include "test_data.h"
#include "turn_classifier.h"

namespace motionstyle {
namespace {

const char* const kStyles[] = {"active", "elderly", "exhausted", "feminine", "masculine", "youthful"};
constexpr int kNumStyles = 6;

using bench::Die;
using bench::OrDie;
Clip Read(const std::string& path) { return bench::ReadClipOrDie(path); }

// dataset-2 takes of `content` ("walk", "walk-turn-left", ...) and `style`, sorted by name.
std::vector<std::string> Takes(const std::string& content, const std::string& style) {
  return testing::RealTakes("dataset-2", "dataset-2_" + content + "_" + style + "_");
}

// `source` through a stream of `style` with these options, in 8-frame messages.
Clip StreamThrough(const Model& model, const StyleBank& style, const StreamOptions& options, const Clip& source) {
  auto stream = OrDie(StreamStylizer::Create(model, {&style}, {1.0}, options), "stream");
  std::vector<StreamFrame> frames;
  for (int f = 0; f < source.num_frames; f += 8)
    if (absl::Status s = stream->Push(SubClip(source, f, std::min(source.num_frames, f + 8)), &frames); !s.ok())
      Die("push: " + std::string(s.message()));
  stream->Finish(&frames);
  Clip out = RestClip(source.skeleton, static_cast<int>(frames.size()), source.frame_rate);
  for (int f = 0; f < out.num_frames; ++f)
    for (int j = 0; j < out.num_joints(); ++j) {
      out.rotation(f, j) = frames[f].rotations[j];
      out.translation(f, j) = frames[f].translations[j];
    }
  return out;
}

// One clip judged against every style: its normalised distance to each style's reference.
struct Judged {
  int target = -1;
  double distance = 0;  // to the target's reference
  bool recognised = false;
};

// The other figures of a path (issue 10's table), summed over its pairs.
struct Figures {
  double cadence_gap = 0, source_gap = 0;  // |output - style| and |source - style| cadences
  double skating = 0, jerk = 0;
  int clips = 0, turns = 0, turns_kept = 0;
  void Add(const FeatureLayout& layout, const Clip& out, double source_cadence, double style_cadence) {
    if (source_cadence > 0 && style_cadence > 0) {
      cadence_gap += std::abs(Cadence(layout, out) - style_cadence);
      source_gap += std::abs(source_cadence - style_cadence);
    }
    skating += FootSkating(layout, out);
    jerk += MeanJointJerk(layout, out);
    ++clips;
  }
};

struct Tally {
  std::vector<double> distances;
  int recognised = 0;
  double per_style_sum[kNumStyles] = {};
  int per_style_count[kNumStyles] = {}, per_style_recognised[kNumStyles] = {};
  void Add(const Judged& j) {
    distances.push_back(j.distance);
    recognised += j.recognised;
    per_style_sum[j.target] += j.distance;
    ++per_style_count[j.target];
    per_style_recognised[j.target] += j.recognised;
  }
  double Mean() const {
    double s = 0;
    for (double d : distances) s += d;
    return s / distances.size();
  }
  double Median() const {
    std::vector<double> d = distances;
    std::sort(d.begin(), d.end());
    return d.size() % 2 ? d[d.size() / 2] : 0.5 * (d[d.size() / 2 - 1] + d[d.size() / 2]);
  }
};

}  // namespace
}  // namespace motionstyle

int main(int argc, char** argv) {
  using namespace motionstyle;
  int num_sources = 10, styles_per = 2, held_out = 3;
  StyleDistanceOptions options;
  FootCleanupOptions feet;  // both paths'
  int foot_lookahead = StreamOptions().foot_lookahead_frames;
  ConverterOptions converter;  // both paths' gesture and turn-window options
  for (int i = 1; i < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      std::printf("usage: MOTIONSTYLE_DATA=DIR style_quality [--sources 10] [--styles-per 2] [--held-out 3]\n"
                  "  [--components 12] [--window 1] [--foot-strength 0.7] [--foot-threshold 2] [--foot-smoothing 0]\n"
                  "  [--foot-release 6] [--foot-lookahead 6] [--gestures 1] [--gesture-near 0.4] [--gesture-far 0.75]\n"
                  "  [--turn-window 0.6]\n"
                  "Issue 10's table: the same real pairs offline and through every stream path (bench/RESULTS.md).\n");
      return 0;
    }
    if (i + 1 >= argc) Die(flag + " needs a value");
    const char* value = argv[i + 1];
    if (flag == "--sources") num_sources = std::atoi(value);
    else if (flag == "--styles-per") styles_per = std::atoi(value);
    else if (flag == "--held-out") held_out = std::atoi(value);
    else if (flag == "--components") options.components = std::atoi(value);
    else if (flag == "--window") options.window_seconds = std::atof(value);
    else if (flag == "--foot-strength") feet.strength = std::atof(value);
    else if (flag == "--foot-threshold") feet.contact_threshold = std::atof(value);
    else if (flag == "--foot-smoothing") feet.smoothing_frames = std::atof(value);
    else if (flag == "--foot-release") feet.release_frames = std::atoi(value);
    else if (flag == "--foot-lookahead") foot_lookahead = std::atoi(value);
    else if (flag == "--gestures") converter.keep_gestures = std::atoi(value) != 0;
    else if (flag == "--gesture-near") converter.gesture_near = std::atof(value);
    else if (flag == "--gesture-far") converter.gesture_far = std::atof(value);
    else if (flag == "--turn-window") converter.turn_content_window_seconds = std::atof(value);
    else Die("unknown flag " + flag);
  }
  omp_set_num_threads(1);
  Eigen::setNbThreads(1);
  const auto start = std::chrono::steady_clock::now();
  const std::string dir = testing::DataDir() + "/bandai/dataset-2";
  const Model model = OrDie(LoadModel(DefaultModelPath()), "default model");
  const FeatureLayout& layout = model.layout;

  const std::vector<std::string> normal_files = Takes("walk", "normal");
  if (static_cast<int>(normal_files.size()) < num_sources)
    Die("fewer than " + std::to_string(num_sources) + " normal walks under " + dir + ": set MOTIONSTYLE_DATA");
  std::vector<Clip> sources;
  for (int i = 0; i < num_sources; ++i) sources.push_back(Read(normal_files[i]));
  std::vector<const Clip*> neutral;
  for (const Clip& c : sources) neutral.push_back(&c);

  // Per style: style clips, reference clips, held-out clips.
  struct StyleSet {
    std::vector<std::string> style_files, reference_files, held_out_files;
    std::vector<Clip> style_clips, reference_clips, held_out_clips;
    StyleReference full;                    // every reference clip
    std::vector<StyleReference> without;    // without style clip k (the pairs' targets)
  };
  std::vector<StyleSet> sets(kNumStyles);
  for (int s = 0; s < kNumStyles; ++s) {
    const std::vector<std::string> files = Takes("walk", kStyles[s]);
    if (static_cast<int>(files.size()) < styles_per + held_out + 2) Die(std::string("too few walks of ") + kStyles[s]);
    StyleSet& set = sets[s];
    for (std::size_t i = 0; i < files.size(); ++i) {
      auto& list = i < static_cast<std::size_t>(styles_per) ? set.style_files
                   : i + held_out >= files.size()            ? set.held_out_files
                                                             : set.reference_files;
      list.push_back(files[i]);
    }
    for (const auto& f : set.style_files) set.style_clips.push_back(Read(f));
    for (const auto& f : set.reference_files) set.reference_clips.push_back(Read(f));
    for (const auto& f : set.held_out_files) set.held_out_clips.push_back(Read(f));
    // The style clips are in the style's reference except in their own pairs'.
    std::vector<const Clip*> all;
    for (const Clip& c : set.style_clips) all.push_back(&c);
    for (const Clip& c : set.reference_clips) all.push_back(&c);
    set.full = OrDie(BuildStyleReference(layout, all, neutral, options), kStyles[s]);
    for (int k = 0; k < styles_per; ++k) {
      std::vector<const Clip*> without = all;
      without.erase(without.begin() + k);
      set.without.push_back(OrDie(BuildStyleReference(layout, without, neutral, options), kStyles[s]));
    }
  }
  const double prepare_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // `clip` against every style; the target's reference is `target_reference`.
  auto judge = [&](const Clip& clip, int target, const StyleReference& target_reference) {
    Judged j;
    j.target = target;
    int best = -1;
    double best_distance = 0;
    for (int s = 0; s < kNumStyles; ++s) {
      const StyleReference& r = s == target ? target_reference : sets[s].full;
      const double d = *NormalisedStyleDistance(r, OrDie(StyleFrechetDistance(layout, r, clip), "distance"));
      if (s == target) j.distance = d;
      if (best < 0 || d < best_distance) best = s, best_distance = d;
    }
    j.recognised = best == target;
    return j;
  };

  std::vector<StyleBank> source_banks;
  for (const Clip& c : sources) source_banks.push_back(OrDie(BuildStyleBank(model, c), "source bank"));
  // The server's default neutral prior (the bundled normal walk 001, which is also the first
  // source here), and a normal walk that is no source, to show the prior need not be the source.
  const std::string neutral_path = DefaultNeutralPriorPath();
  const StyleBank neutral_walk = OrDie(BuildStyleBank(model, Read(neutral_path)), neutral_path);
  if (static_cast<int>(normal_files.size()) <= num_sources) Die("no normal walk beyond the sources");
  const StyleBank other = OrDie(BuildStyleBank(model, Read(normal_files[num_sources])), normal_files[num_sources]);

  // The paths, each a source and a style bank in, a clip out. `source_bank` is the source's
  // own bank (for the registered-source path), null for sources that have none.
  struct Path {
    const char* name;
    std::function<Clip(const StyleBank& style, const Clip& source, const StyleBank* source_bank)> run;
    bool needs_source_bank = false;  // not run on the turning walks, which have none
    Tally tally;
    Figures figures;
  };
  auto stream = [&](auto configure) {
    return [&, configure](const StyleBank& style, const Clip& source, const StyleBank* source_bank) {
      StreamOptions o;
      o.neutral_prior = &neutral_walk;  // the server's default
      o.feet = feet;
      o.foot_lookahead_frames = foot_lookahead;
      o.keep_gestures = converter.keep_gestures;
      o.gesture_near = converter.gesture_near;
      o.gesture_far = converter.gesture_far;
      o.turn_content_window_seconds = converter.turn_content_window_seconds;
      configure(o, source_bank);
      return StreamThrough(model, style, o, source);
    };
  };
  std::vector<Path> paths;
  auto add = [&paths](const char* name, auto run, bool needs_source_bank = false) {
    Path path;
    path.name = name;
    path.run = run;
    path.needs_source_bank = needs_source_bank;
    paths.push_back(std::move(path));
  };
  add("offline Stylize (motionstyle stylize)", [&](const StyleBank& style, const Clip& source, const StyleBank*) {
    StylizeOptions o;
    o.feet = feet;
    o.keep_gestures = converter.keep_gestures;
    o.gesture_near = converter.gesture_near;
    o.gesture_far = converter.gesture_far;
    o.turn_content_window_seconds = converter.turn_content_window_seconds;
    return OrDie(Stylize(model, source, {{&style, Curve::Constant(1)}}, o), "stylize").clip;
  });
  add("stream, default (the server's default config)", stream([](StreamOptions&, const StyleBank*) {}));
  add("stream, low latency", stream([](StreamOptions& o, const StyleBank*) { o.low_latency = true; }));
  add("stream, no foot clean-up", stream([](StreamOptions& o, const StyleBank*) { o.clean_up_feet = false; }));
  add("stream, low latency, no foot clean-up", stream([](StreamOptions& o, const StyleBank*) {
        o.low_latency = true;
        o.clean_up_feet = false;
      }));
  add("stream, another normal walk as neutral prior",
      stream([&](StreamOptions& o, const StyleBank*) { o.neutral_prior = &other; }));
  add("stream, the first style's statistics (before)",
      stream([](StreamOptions& o, const StyleBank*) { o.neutral_prior = nullptr; }));
  add("stream, the source as statistics prior", stream([](StreamOptions& o, const StyleBank* own) {
        o.source_prior = own;
        o.neutral_prior = nullptr;
      }), true);
  Tally source_rows, held_out_rows;
  Figures real, real_sources;  // every straight walk read; the sources alone
  for (const Clip& c : sources) {
    real.Add(layout, c, 0, 0);
    real_sources.Add(layout, c, 0, 0);
  }
  for (const StyleSet& set : sets)
    for (const auto* clips : {&set.style_clips, &set.reference_clips, &set.held_out_clips})
      for (const Clip& c : *clips) real.Add(layout, c, 0, 0);
  double stylize_s = 0, measure_s = 0;
  for (int s = 0; s < kNumStyles; ++s)
    for (int k = 0; k < styles_per; ++k) {
      const StyleBank bank = OrDie(BuildStyleBank(model, sets[s].style_clips[k]), sets[s].style_files[k]);
      const StyleReference& reference = sets[s].without[k];
      const double style_cadence = Cadence(layout, sets[s].style_clips[k]);
      for (int i = 0; i < num_sources; ++i) {
        const double source_cadence = Cadence(layout, sources[i]);
        for (Path& path : paths) {
          const auto t0 = std::chrono::steady_clock::now();
          const Clip out = path.run(bank, sources[i], &source_banks[i]);
          const auto t1 = std::chrono::steady_clock::now();
          path.tally.Add(judge(out, s, reference));
          path.figures.Add(layout, out, source_cadence, style_cadence);
          stylize_s += std::chrono::duration<double>(t1 - t0).count();
          measure_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
        }
        source_rows.Add(judge(sources[i], s, reference));
      }
    }

  // Turns still turns, as stylizer_real_data_test's TurnsSurviveAStraightStyle reads them: a
  // pose-only classifier fitted on the even-numbered turning and straight walks of every
  // style, judged on the odd-numbered turning walks (root turn > 0.8 rad), each stylised with
  // another style's straight walk.
  const char* const kTurnStyles[] = {"active", "elderly", "exhausted", "feminine", "masculine", "normal", "youthful"};
  std::vector<Clip> fit_turns, fit_straight, test_turns, straight_styles;
  for (const char* style : kTurnStyles) {
    for (const char* content : {"walk-turn-left", "walk-turn-right"}) {
      const std::vector<std::string> files = Takes(content, style);
      for (std::size_t i = 0; i < files.size() && i < 12; ++i) (i % 2 == 0 ? fit_turns : test_turns).push_back(Read(files[i]));
    }
    const std::vector<std::string> walks = Takes("walk", style);
    for (std::size_t i = 0; i < walks.size() && i < 12; i += 2) fit_straight.push_back(Read(walks[i]));
    straight_styles.push_back(Read(walks[1]));
  }
  std::vector<const Clip*> turn_fit, straight_fit;
  for (const Clip& c : fit_turns) turn_fit.push_back(&c);
  for (const Clip& c : fit_straight) straight_fit.push_back(&c);
  const auto classifier = testing::TurnClassifier::Fit(model, turn_fit, straight_fit);
  std::vector<StyleBank> straight_banks;
  for (const Clip& c : straight_styles) straight_banks.push_back(OrDie(BuildStyleBank(model, c), "straight style"));
  int turning_sources = 0, real_turns_read = 0;
  for (std::size_t i = 0; i < test_turns.size(); ++i) {
    const double turn = testing::TurnClassifier::RootTurn(model, test_turns[i]);
    if (std::abs(turn) < 0.8) continue;
    const int truth = turn > 0 ? 1 : -1;
    ++turning_sources;
    real_turns_read += classifier.Direction(test_turns[i]) == truth;
    const StyleBank& bank = straight_banks[(i / 2 + 1) % straight_banks.size()];
    for (Path& path : paths) {
      if (path.needs_source_bank) continue;
      path.figures.turns_kept += classifier.Direction(path.run(bank, test_turns[i], nullptr)) == truth;
      ++path.figures.turns;
    }
  }
  for (int s = 0; s < kNumStyles; ++s)
    for (const Clip& c : sets[s].held_out_clips) held_out_rows.Add(judge(c, s, sets[s].full));
  // Normal walks that are not sources (so not in the neutral set), against every style.
  Tally normal_rows;
  for (std::size_t i = num_sources; i < normal_files.size(); ++i) {
    const Clip c = Read(normal_files[i]);
    for (int s = 0; s < kNumStyles; ++s) normal_rows.Add(judge(c, s, sets[s].full));
  }

  std::printf("style distance (0 = real walks of the style, 1 = the normal sources), window %.1f s, %d components\n",
              options.window_seconds, options.components);
  std::printf("%d pairs: %d normal walks x %d style clips of %d styles; references of %d-%d walks, neutral set: the "
              "%d sources\n\n",
              num_sources * styles_per * kNumStyles, num_sources, styles_per * kNumStyles, kNumStyles,
              static_cast<int>(sets[0].reference_files.size()), static_cast<int>(sets[0].reference_files.size()) + 1,
              num_sources);
  std::printf("%-44s %8s %8s %12s  (for normal walks: chance, 17 %%)\n", "clips", "mean", "median", "recognised");
  auto row = [](const char* name, const Tally& t) {
    std::printf("%-44s %8.3f %8.3f %7.0f %% (%d of %d)\n", name, t.Mean(), t.Median(),
                100.0 * t.recognised / t.distances.size(), t.recognised, static_cast<int>(t.distances.size()));
  };
  for (const Path& path : paths) row(path.name, path.tally);
  row("normal sources themselves", source_rows);
  row("other normal walks (not in the neutral set)", normal_rows);
  row("held-out real walks of the style", held_out_rows);
  std::printf("\nper style: mean distance (recognised of pairs), offline | stream default | stream source prior | "
              "held-out real\n");
  for (int s = 0; s < kNumStyles; ++s) {
    auto cell = [s](const Tally& t) {
      char text[48];
      std::snprintf(text, sizeof text, "%5.2f (%2d/%2d)", t.per_style_sum[s] / t.per_style_count[s],
                    t.per_style_recognised[s], t.per_style_count[s]);
      return std::string(text);
    };
    std::printf("%-10s %s | %s | %s | %s\n", kStyles[s], cell(paths[0].tally).c_str(), cell(paths[1].tally).c_str(),
                cell(paths.back().tally).c_str(), cell(held_out_rows).c_str());
  }
  std::printf("\nthe same pairs' other figures (x real: against all %d real straight walks read; cadence: the gap "
              "left of the source's to the style's; turns: %d turning walks, of which real %d%% read as turns):\n",
              real.clips, turning_sources, 100 * real_turns_read / std::max(1, turning_sources));
  std::printf("%-44s %10s %22s %22s %10s\n", "clips", "cadence", "skating (cm/s)", "jerk (cm/s^3)", "turns");
  std::printf("%-44s %10s %12.1f %9s %12.0f %9s\n", "real straight walks, all read", "", real.skating / real.clips, "",
              real.jerk / real.clips, "");
  std::printf("%-44s %10s %12.1f %9s %12.0f %9s\n", "real: the normal sources alone", "",
              real_sources.skating / real_sources.clips, "", real_sources.jerk / real_sources.clips, "");
  for (const Path& p : paths) {
    const Figures& f = p.figures;
    char turns[32] = "";
    if (f.turns) std::snprintf(turns, sizeof turns, "%.0f %%", 100.0 * f.turns_kept / f.turns);
    std::printf("%-44s %10.2f %12.1f %8.2fx %12.0f %8.2fx %10s\n", p.name, f.cadence_gap / f.source_gap,
                f.skating / f.clips, (f.skating / f.clips) / (real.skating / real.clips), f.jerk / f.clips,
                (f.jerk / f.clips) / (real.jerk / real.clips), turns);
  }
  std::printf("\nreal walks of each style measured against the others (leave-one-out), raw Frechet distance "
              "median; normal sources' mean:\n");
  for (int s = 0; s < kNumStyles; ++s)
    std::printf("%-10s real %.2f, neutral %.2f, %d reference windows\n", kStyles[s], sets[s].full.real,
                sets[s].full.neutral, sets[s].full.num_windows);
  std::printf("\nprepare %.1f s, stylise %.1f s, measure %.1f s, total %.1f s\n", prepare_s, stylize_s, measure_s,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return 0;
}
