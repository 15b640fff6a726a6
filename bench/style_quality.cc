// How much of the style each path keeps (issue 10, part 5): real pairs stylised offline (the
// engine's Stylize, as `motionstyle stylize` does, foot clean-up on) and through the
// streaming converter (StreamStylizer in 8-frame messages, as the server runs it: default
// options with the server's default neutral prior, with another normal walk as that prior,
// with the first style's statistics as the prior (no neutral prior), and with the source
// itself as the statistics prior, the service's source_statistics_style_id), judged by the converter-independent style distance
// (style_distance.h) to real walks of the target style. Also the normal sources themselves
// (1 by construction, on average) and real walks of each style held out of every reference
// (should be about 0).
//
//   MOTIONSTYLE_DATA=/work/shared/data build/bench/style_quality [--sources 10] [--styles-per 2] [--held-out 3]
//
// Data: dataset-2 straight walks. Per style (active, elderly, exhausted, feminine, masculine,
// youthful): the first `--styles-per` takes are style clips, the last `--held-out` are never
// in a reference; the rest are the reference (minus the style clip of each pair). Sources:
// the first `--sources` normal walks, also the neutral set. Takes whose id is a multiple of 5
// are never read. "Recognised": the style whose reference gives the lowest normalised
// distance is the target.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <omp.h>

#include "motionstyle/stream_stylizer.h"
#include "motionstyle/style_distance.h"
#include "motionstyle/stylizer.h"

namespace motionstyle {
namespace {

const char* const kStyles[] = {"active", "elderly", "exhausted", "feminine", "masculine", "youthful"};
constexpr int kNumStyles = 6;

[[noreturn]] void Die(const std::string& message) {
  std::fprintf(stderr, "style_quality: %s\n", message.c_str());
  std::exit(1);
}

template <typename T>
T OrDie(absl::StatusOr<T> value, const std::string& what) {
  if (!value.ok()) Die(what + ": " + std::string(value.status().message()));
  return *std::move(value);
}

// The take id of "dataset-2_walk_active_012.bvh": 12.
int TakeId(const std::string& path) {
  const std::string stem = std::filesystem::path(path).stem().string();
  return std::atoi(stem.substr(stem.rfind('_') + 1).c_str());
}

// dataset-2 straight walks of `style`, sorted by name, without take ids that are multiples of 5.
std::vector<std::string> Walks(const std::string& dir, const std::string& style) {
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("dataset-2_walk_" + style + "_", 0) == 0 && e.path().extension() == ".bvh" &&
        TakeId(name) % 5 != 0)
      files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

Clip Read(const std::string& path) {
  return OrDie(ClipFromBvh(OrDie(ReadBvhFile(path), path)), path);
}

// `source` through a stream of `style` with these priors (StreamOptions), 8-frame messages.
Clip StreamThrough(const Model& model, const StyleBank& style, const StyleBank* source_prior,
                   const StyleBank* neutral_prior, const Clip& source) {
  StreamOptions options;
  options.source_prior = source_prior;
  options.neutral_prior = neutral_prior;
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
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const char* value = argv[i + 1];
    if (flag == "--sources") num_sources = std::atoi(value);
    else if (flag == "--styles-per") styles_per = std::atoi(value);
    else if (flag == "--held-out") held_out = std::atoi(value);
    else if (flag == "--components") options.components = std::atoi(value);
    else if (flag == "--window") options.window_seconds = std::atof(value);
    else Die("unknown flag " + flag);
  }
  omp_set_num_threads(1);
  Eigen::setNbThreads(1);
  const auto start = std::chrono::steady_clock::now();
  const char* env = std::getenv("MOTIONSTYLE_DATA");
  const std::string dir = std::string(env && *env ? env : "../shared/data") + "/bandai/dataset-2";
  const Model model = OrDie(LoadModel(DefaultModelPath()), "default model");
  const FeatureLayout& layout = model.layout;

  const std::vector<std::string> normal_files = Walks(dir, "normal");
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
    const std::vector<std::string> files = Walks(dir, kStyles[s]);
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

  Tally offline, streamed, other_neutral, style_prior, registered, source_rows, held_out_rows;
  std::vector<StyleBank> source_banks;
  for (const Clip& c : sources) source_banks.push_back(OrDie(BuildStyleBank(model, c), "source bank"));
  // The server's default neutral prior (the bundled normal walk 001, which is also the first
  // source here), and a normal walk that is no source, to show the prior need not be the source.
  const std::string neutral_path = DefaultNeutralPriorPath();
  const StyleBank neutral_walk = OrDie(BuildStyleBank(model, Read(neutral_path)), neutral_path);
  if (static_cast<int>(normal_files.size()) <= num_sources) Die("no normal walk beyond the sources");
  const StyleBank other = OrDie(BuildStyleBank(model, Read(normal_files[num_sources])), normal_files[num_sources]);
  double stylize_s = 0, measure_s = 0;
  for (int s = 0; s < kNumStyles; ++s)
    for (int k = 0; k < styles_per; ++k) {
      const StyleBank bank = OrDie(BuildStyleBank(model, sets[s].style_clips[k]), sets[s].style_files[k]);
      const StyleReference& reference = sets[s].without[k];
      for (int i = 0; i < num_sources; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        const Clip off = OrDie(Stylize(model, sources[i], {{&bank, Curve::Constant(1)}}, StylizeOptions()), "stylize").clip;
        const Clip stream = StreamThrough(model, bank, nullptr, &neutral_walk, sources[i]);
        const Clip stream_other = StreamThrough(model, bank, nullptr, &other, sources[i]);
        const Clip stream_style = StreamThrough(model, bank, nullptr, nullptr, sources[i]);
        const Clip reg = StreamThrough(model, bank, &source_banks[i], nullptr, sources[i]);
        const auto t1 = std::chrono::steady_clock::now();
        offline.Add(judge(off, s, reference));
        streamed.Add(judge(stream, s, reference));
        other_neutral.Add(judge(stream_other, s, reference));
        style_prior.Add(judge(stream_style, s, reference));
        registered.Add(judge(reg, s, reference));
        source_rows.Add(judge(sources[i], s, reference));
        stylize_s += std::chrono::duration<double>(t1 - t0).count();
        measure_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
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
    std::printf("%-44s %8.2f %8.2f %7.0f %% (%d of %d)\n", name, t.Mean(), t.Median(),
                100.0 * t.recognised / t.distances.size(), t.recognised, static_cast<int>(t.distances.size()));
  };
  row("offline Stylize (motionstyle stylize)", offline);
  row("stream, default (bundled neutral walk prior)", streamed);
  row("stream, another normal walk as neutral prior", other_neutral);
  row("stream, the first style's statistics (before)", style_prior);
  row("stream, the source as statistics prior", registered);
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
    std::printf("%-10s %s | %s | %s | %s\n", kStyles[s], cell(offline).c_str(), cell(streamed).c_str(),
                cell(registered).c_str(), cell(held_out_rows).c_str());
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
