// How fast BVH text parses and formats, against a naive std::istringstream baseline over
// the same motion block, and (when the shared data is there) how fast real files read.
//
//   bvh_read_bench --benchmark_filter=Synthetic   # no data needed
//   MOTIONSTYLE_DATA=/path/to/shared/data bvh_read_bench
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "motionstyle/bvh.h"

namespace motionstyle {
namespace {

constexpr int kJoints = 21;
constexpr int kChannelsPerJoint = 6;
constexpr std::size_t kTargetBytes = 20 << 20;

// A capture shaped like the real data: a 21-joint chain of 6-channel joints, and frames of
// values like "-12.3456" until the text is about 20 MB.
std::string SyntheticBvh() {
  std::string text = "HIERARCHY\n";
  for (int j = 0; j < kJoints; ++j) {
    const std::string indent(j, '\t');
    text += indent + (j == 0 ? "ROOT" : "JOINT") + " joint" + std::to_string(j) + "\n";
    text += indent + "{\n" + indent + "\tOFFSET 12.9942 -0.242716 4.98039\n";
    text += indent + "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  }
  text += std::string(kJoints, '\t') + "End Site\n" + std::string(kJoints, '\t') + "{\n" +
          std::string(kJoints + 1, '\t') + "OFFSET 0.0 0.0 0.0\n" + std::string(kJoints, '\t') +
          "}\n";
  for (int j = kJoints - 1; j >= 0; --j) text += std::string(j, '\t') + "}\n";

  std::mt19937 random(7);
  std::uniform_real_distribution<double> angle(-180, 180);
  std::string frames;
  int count = 0;
  char value[32];
  while (frames.size() < kTargetBytes) {
    for (int c = 0; c < kJoints * kChannelsPerJoint; ++c) {
      std::snprintf(value, sizeof value, c == 0 ? "%.4f" : " %.4f", angle(random));
      frames += value;
    }
    frames += '\n';
    ++count;
  }
  return text + "MOTION\nFrames:\t" + std::to_string(count) + "\nFrame Time:\t0.0333333\n" + frames;
}

const std::string& Synthetic() {
  static const std::string text = SyntheticBvh();
  return text;
}

// The frames of Synthetic(): what the baseline parses.
std::string_view SyntheticMotion() {
  const std::string& text = Synthetic();
  const std::size_t start = text.find('\n', text.find("Frame Time:")) + 1;
  return std::string_view(text).substr(start);
}

void BM_ParseBvhSynthetic(benchmark::State& state) {
  const std::string& text = Synthetic();
  for (auto _ : state) {
    absl::StatusOr<Bvh> bvh = ParseBvh(text);
    if (!bvh.ok()) state.SkipWithError(std::string(bvh.status().message()).c_str());
    benchmark::DoNotOptimize(bvh);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_ParseBvhSynthetic)->Unit(benchmark::kMillisecond);

// The obvious reader: operator>> into doubles. Only the motion block, so it does less work
// than ParseBvh (no hierarchy, no per-line value counts).
void BM_IstringstreamBaselineSynthetic(benchmark::State& state) {
  const std::string motion(SyntheticMotion());
  std::vector<double> values;
  for (auto _ : state) {
    values.clear();
    std::istringstream in(motion);
    double value;
    while (in >> value) values.push_back(value);
    benchmark::DoNotOptimize(values.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * motion.size()));
}
BENCHMARK(BM_IstringstreamBaselineSynthetic)->Unit(benchmark::kMillisecond);

void BM_FormatBvhSynthetic(benchmark::State& state) {
  const Bvh bvh = *ParseBvh(Synthetic());
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::string text = FormatBvh(bvh);
    bytes += text.size();
    benchmark::DoNotOptimize(text.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(bytes));
}
BENCHMARK(BM_FormatBvhSynthetic)->Unit(benchmark::kMillisecond);

// ---- Real data -----------------------------------------------------------------------------

// $MOTIONSTYLE_DATA, else shared/data beside the checkout (as tests/support/test_data.cc).
std::filesystem::path DataDir() {
  const char* env = std::getenv("MOTIONSTYLE_DATA");
  if (env != nullptr && *env != '\0') return env;
  return std::filesystem::path(__FILE__).parent_path().parent_path() / ".." / "shared" / "data";
}

struct FileSet {
  std::vector<std::string> paths;
  std::size_t bytes = 0;
};

const FileSet& Dataset2() {
  static const FileSet files = [] {
    FileSet set;
    std::error_code error;
    for (const auto& entry :
         std::filesystem::directory_iterator(DataDir() / "bandai" / "dataset-2", error)) {
      if (entry.path().extension() != ".bvh") continue;
      set.paths.push_back(entry.path().string());
      set.bytes += entry.file_size();
    }
    return set;
  }();
  return files;
}

// Every dataset-2 file through ReadBvhFile: file system and parser together.
void BM_ReadBvhFileDataset2(benchmark::State& state) {
  const FileSet& files = Dataset2();
  if (files.paths.empty()) {
    state.SkipWithError(
        ("no dataset-2 under " + DataDir().string() + "; set MOTIONSTYLE_DATA").c_str());
    return;
  }
  for (auto _ : state) {
    for (const std::string& path : files.paths) {
      absl::StatusOr<Bvh> bvh = ReadBvhFile(path);
      if (!bvh.ok()) state.SkipWithError(std::string(bvh.status().message()).c_str());
      benchmark::DoNotOptimize(bvh);
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * files.bytes));
  state.counters["files"] = static_cast<double>(files.paths.size());
}
BENCHMARK(BM_ReadBvhFileDataset2)->Unit(benchmark::kMillisecond)->Iterations(3);

// The same files parsed from memory: the parser alone on real text.
void BM_ParseBvhDataset2InMemory(benchmark::State& state) {
  const FileSet& files = Dataset2();
  if (files.paths.empty()) {
    state.SkipWithError(
        ("no dataset-2 under " + DataDir().string() + "; set MOTIONSTYLE_DATA").c_str());
    return;
  }
  std::vector<std::string> texts;
  for (const std::string& path : files.paths) {
    std::ifstream in(path, std::ios::binary);
    texts.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  for (auto _ : state) {
    for (const std::string& text : texts) {
      absl::StatusOr<Bvh> bvh = ParseBvh(text);
      if (!bvh.ok()) state.SkipWithError(std::string(bvh.status().message()).c_str());
      benchmark::DoNotOptimize(bvh);
    }
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * files.bytes));
}
BENCHMARK(BM_ParseBvhDataset2InMemory)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace motionstyle

BENCHMARK_MAIN();
