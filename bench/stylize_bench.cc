// Style converter speed on one core: building a style bank, stylising a source against a
// cached bank (elastic, every default step), and how both scale with the source's and the
// style's length. The exhaustive patch search is also timed against the same search written
// as direct loops, the baseline that its matrix-product form replaces.
//
//   MOTIONSTYLE_DATA=../shared/data stylize_bench --benchmark_min_time=0.5
//
// Clips are real dataset-2 walks (the default model's skeleton); long ones are several walks
// joined end to end. Times are per CPU second on one thread.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>

#include <Eigen/Core>
#include <benchmark/benchmark.h>
#include <omp.h>

#include "motionstyle/elastic_patch_matcher.h"
#include "motionstyle/features.h"
#include "motionstyle/latent_statistics.h"
#include "motionstyle/motion_codec.h"
#include "motionstyle/style_bank.h"
#include "motionstyle/stylizer.h"

namespace motionstyle {
namespace {

const Model& DefaultModel() {
  static const Model model = [] {
    auto m = LoadModel(DefaultModelPath());
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", std::string(m.status().message()).c_str());
      std::exit(1);
    }
    return *std::move(m);
  }();
  return model;
}

std::vector<Clip> RealWalks(const std::string& style) {
  const char* env = std::getenv("MOTIONSTYLE_DATA");
  const std::string dir = std::string(env && *env ? env : "../shared/data") + "/bandai/dataset-2";
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.path().filename().string().rfind("dataset-2_walk_" + style + "_", 0) == 0) files.push_back(e.path().string());
  if (files.empty()) {
    std::fprintf(stderr, "no dataset-2 walks under %s: set MOTIONSTYLE_DATA to the shared data folder\n", dir.c_str());
    std::exit(1);
  }
  std::sort(files.begin(), files.end());
  std::vector<Clip> clips;
  for (const std::string& f : files) clips.push_back(*ClipFromBvh(*ReadBvhFile(f)));
  return clips;
}

// `frames` frames of walking in `style`: walks joined end to end (the root jumps at the
// joins, which costs the converter nothing extra).
Clip Walk(const std::string& style, int frames) {
  static std::map<std::string, std::vector<Clip>> cache;
  auto& walks = cache[style];
  if (walks.empty()) walks = RealWalks(style);
  Clip out = RestClip(walks[0].skeleton, frames, walks[0].frame_rate);
  for (int f = 0, w = 0, i = 0; f < frames; ++f, ++i) {
    if (i == walks[w].num_frames) i = 0, w = (w + 1) % walks.size();
    for (int j = 0; j < out.num_joints(); ++j) {
      out.rotation(f, j) = walks[w].rotation(i, j);
      out.translation(f, j) = walks[w].translation(i, j);
    }
  }
  return out;
}

// dataset-1's first active bow: a standing take of the active style.
Clip StandingTake() {
  const char* env = std::getenv("MOTIONSTYLE_DATA");
  const std::string path = std::string(env && *env ? env : "../shared/data") + "/bandai/dataset-1/dataset-1_bow_active_001.bvh";
  auto bvh = ReadBvhFile(path);
  if (!bvh.ok()) {
    std::fprintf(stderr, "%s\n", std::string(bvh.status().message()).c_str());
    std::exit(1);
  }
  return *ClipFromBvh(*bvh);
}

void OneCore() {
  omp_set_num_threads(1);
  Eigen::setNbThreads(1);
}

void BM_BuildStyleBank(benchmark::State& state) {
  OneCore();
  const Clip style = Walk("active", static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(BuildStyleBank(DefaultModel(), style));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_BuildStyleBank)->Arg(150)->Arg(300)->Arg(1000)->Arg(3000)->Arg(9000)->Unit(benchmark::kMillisecond);

// The same with two threads, as the server registers a style: the clip and its mirror are
// converted and encoded side by side. Wall time.
void BM_BuildStyleBankTwoThreads(benchmark::State& state) {
  omp_set_num_threads(2);
  Eigen::setNbThreads(1);
  const Clip style = Walk("active", static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(BuildStyleBank(DefaultModel(), style));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_BuildStyleBankTwoThreads)->Arg(300)->Arg(3000)->UseRealTime()->Unit(benchmark::kMillisecond);

// Arguments: source frames, style frames; elastic with every default step.
void BM_Stylize(benchmark::State& state) {
  OneCore();
  const Clip source = Walk("normal", static_cast<int>(state.range(0)));
  const StyleBank bank = *BuildStyleBank(DefaultModel(), Walk("active", static_cast<int>(state.range(1))));
  const StylizeOptions options;
  for (auto _ : state) benchmark::DoNotOptimize(Stylize(DefaultModel(), source, {{&bank, Curve::Constant(1)}}, options));
  state.SetItemsProcessed(state.iterations() * state.range(0));
  state.counters["bank_MB"] = bank.MemoryBytes() / 1e6;
}
BENCHMARK(BM_Stylize)
    ->Args({300, 300})
    ->Args({150, 300})->Args({1000, 300})->Args({3000, 300})->Args({9000, 300})
    ->Args({300, 150})->Args({300, 1000})->Args({300, 3000})->Args({300, 9000})
    ->Unit(benchmark::kMillisecond);

// The rigid method and the plain report settings, for what each added step costs.
void BM_StylizeVariant(benchmark::State& state) {
  OneCore();
  const Clip source = Walk("normal", 300);
  const StyleBank bank = *BuildStyleBank(DefaultModel(), Walk("active", 300));
  StylizeOptions options;
  switch (state.range(0)) {
    case 0: state.SetLabel("rigid"); options.elastic = false; break;
    case 1: state.SetLabel("no foot clean-up"); options.clean_up_feet = false; break;
    case 2: state.SetLabel("no content term, no smoothing"); options.keep_content = false; options.smoothing_frames = 0; break;
    case 3: state.SetLabel("lower-body mask"); break;
    case 4: state.SetLabel("no gesture term"); options.keep_gestures = false; break;
    case 5: state.SetLabel("the walk and a standing take (stance)"); break;
  }
  std::vector<WeightedStyle> styles = {WeightedStyle(&bank, Curve::Constant(1),
                                                     state.range(0) == 3 ? *MakeBodyMask(DefaultModel(), "lower-body") : BodyMask())};
  std::optional<StyleBank> standing;
  if (state.range(0) == 5) {
    standing = *BuildStyleBank(DefaultModel(), StandingTake());
    styles = {WeightedStyle(&bank, Curve::Constant(1), {}, Stance::kStepping),
              WeightedStyle(&*standing, Curve::Constant(1), {}, Stance::kStanding)};
  }
  for (auto _ : state) benchmark::DoNotOptimize(Stylize(DefaultModel(), source, styles, options));
}
BENCHMARK(BM_StylizeVariant)->DenseRange(0, 5)->Unit(benchmark::kMillisecond);

// The search alone: ours (per patch, one product of its window's rows with the bank's
// frames, then L interpolated entries per candidate and patch) against direct loops over
// every candidate, bank patch and value (baseline), same choices. Each window is searched
// on its own, as a stream searches.
struct SearchCase {
  RowMatrixXf whitened;
  StyleBank bank;
  ElasticSearch search;
};
const SearchCase& Case() {
  static const SearchCase c = [] {
    SearchCase s;
    const Model& model = DefaultModel();
    const RowMatrixXf z = EncodeFeatures(model, *ModelFeatures(model, Walk("normal", 300)));
    s.whitened = Whiten(FitLatentStatistics({&z}), z);
    s.bank = *BuildStyleBank(model, Walk("active", 300));
    s.search.lengths = CandidateLengths(s.bank.patch_frames, 0.25, 2);
    return s;
  }();
  return c;
}

// Arg 0: the bank's prepared transpose (StyleBank::search_weights), as every built bank has;
// 1: a bank without it, laid out again by each search (what Eigen's GEMM did when it repacked
// the bank for each product, before the bank kept it).
void BM_SearchSourceBankProducts(benchmark::State& state) {
  OneCore();
  const SearchCase& prepared = Case();
  SearchCase bare;
  if (state.range(0) == 1) {
    bare = prepared;
    bare.bank.search_weights.reset();
  }
  const SearchCase& c = state.range(0) == 1 ? bare : prepared;
  const int N = static_cast<int>(c.whitened.rows());
  const int reach = c.search.lengths.back() + 1;
  for (auto _ : state) {
    // The converter's greedy walk (stream_stylizer.cc AdvanceTrack): each patch searched in
    // the window of rows its candidates read.
    int chosen_total = 0;
    for (int start = 0; start < N - 1; ++chosen_total) {
      const RowMatrixXf window = c.whitened.middleRows(start, std::min(reach, N - start));
      start += ChooseElasticPatch(window, 0, c.bank, c.search, 0).source_length;
    }
    benchmark::DoNotOptimize(chosen_total);
  }
}
BENCHMARK(BM_SearchSourceBankProducts)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_SearchDirectLoops(benchmark::State& state) {
  OneCore();
  const SearchCase& c = Case();
  const int L = c.bank.patch_frames, width = L * static_cast<int>(c.bank.whitened.cols());
  const int N = static_cast<int>(c.whitened.rows());
  for (auto _ : state) {
    int chosen_total = 0;
    for (int start = 0; start < N - 1;) {
      int best_length = L;
      float best = -2;
      for (int length : c.search.lengths) {
        std::vector<double> frames(L);
        for (int i = 0; i < L; ++i) frames[i] = start + static_cast<double>(i) * length / L;
        const RowMatrixXf window = SampleRows(c.whitened, frames.data(), L);
        const float norm = window.norm();
        for (int p = 0; p < c.bank.num_patches(); ++p) {
          const float* patch = c.bank.whitened.row(c.bank.patch_start[p]).data();
          float dot = 0;
          for (int k = 0; k < width; ++k) dot += window.data()[k] * patch[k];
          const float similarity = dot / (norm * c.bank.patch_norm[p]);
          if (similarity > best) best = similarity, best_length = length;
        }
      }
      start += best_length;
      ++chosen_total;
    }
    benchmark::DoNotOptimize(chosen_total);
  }
}
BENCHMARK(BM_SearchDirectLoops)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace motionstyle

BENCHMARK_MAIN();
