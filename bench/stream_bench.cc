// Streaming converter throughput on one core: frames per second through a StreamStylizer,
// for messages of 1 and 8 frames, default and low-latency options, with the foot clean-up
// (the default) and without (StylizeConfig.no_foot_cleanup), for its cost in one run. The server runs one such
// stream per client on its own thread, so this is the per-core ceiling of the service.
//
//   MOTIONSTYLE_DATA=../shared/data stream_bench --benchmark_min_time=1
//
// The source is a real dataset-2 walk looped (the default model's skeleton).

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include <Eigen/Core>
#include <benchmark/benchmark.h>
#include <omp.h>

#include "motionstyle/stream_stylizer.h"

namespace motionstyle {
namespace {

std::string DataFile(const std::string& name) {
  const char* env = std::getenv("MOTIONSTYLE_DATA");
  return std::string(env && *env ? env : "../shared/data") + "/bandai/dataset-2/" + name;
}

Clip ReadOrExit(const std::string& path) {
  auto bvh = ReadBvhFile(path);
  if (!bvh.ok()) {
    std::fprintf(stderr, "%s: set MOTIONSTYLE_DATA to the shared data folder\n", std::string(bvh.status().message()).c_str());
    std::exit(1);
  }
  return *ClipFromBvh(*bvh);
}

Clip Slice(const Clip& clip, int from, int count) {
  Clip out = RestClip(clip.skeleton, count, clip.frame_rate);
  for (int f = 0; f < count; ++f)
    for (int j = 0; j < clip.num_joints(); ++j) {
      out.rotation(f, j) = clip.rotation((from + f) % clip.num_frames, j);
      out.translation(f, j) = clip.translation((from + f) % clip.num_frames, j);
    }
  return out;
}

// Arguments: frames per message, low latency (0/1), foot clean-up (0/1), and optionally the
// gesture term (0: off; default on).
void BM_Stream(benchmark::State& state) {
  omp_set_num_threads(1);
  Eigen::setNbThreads(1);
  static const Model model = *LoadModel(DefaultModelPath());
  static const Clip source = ReadOrExit(DataFile("dataset-2_walk_normal_001.bvh"));
  const bool low_latency = state.range(1) != 0;
  const StyleBank bank =
      *BuildStyleBank(model, ReadOrExit(DataFile("dataset-2_walk_active_001.bvh")), low_latency ? 8 : 0);
  const int chunk = static_cast<int>(state.range(0));
  // Messages prepared up front: the benchmark times the converter, not slicing.
  std::vector<Clip> messages;
  for (int f = 0; f < source.num_frames; f += chunk) messages.push_back(Slice(source, f, chunk));
  StreamOptions options;
  options.low_latency = low_latency;
  options.clean_up_feet = state.range(2) != 0;
  options.keep_gestures = state.range(3) != 0;
  auto stream = *StreamStylizer::Create(model, {&bank}, {1.0}, options);
  std::vector<StreamFrame> out;
  long frames = 0;
  std::size_t next = 0;
  for (auto _ : state) {
    out.clear();
    if (!stream->Push(messages[next], &out).ok()) state.SkipWithError("push failed");
    next = (next + 1) % messages.size();
    frames += chunk;
  }
  state.SetItemsProcessed(frames);
  // The most a stream holds over two passes of the clip (untimed: a fresh stream).
  auto fresh = *StreamStylizer::Create(model, {&bank}, {1.0}, options);
  std::size_t peak = 0;
  for (int pass = 0; pass < 2; ++pass)
    for (const Clip& message : messages) {
      out.clear();
      if (!fresh->Push(message, &out).ok()) state.SkipWithError("push failed");
      peak = std::max(peak, fresh->MemoryBytes());
    }
  state.counters["stream_bytes"] = static_cast<double>(peak);
  state.SetLabel(std::string("products on ") + WindowKernels::InstructionSet());
}
BENCHMARK(BM_Stream)->ArgsProduct({{1, 8}, {0, 1}, {1, 0}, {1}});
BENCHMARK(BM_Stream)->Args({1, 0, 1, 0})->Args({8, 0, 1, 0});

}  // namespace
}  // namespace motionstyle

BENCHMARK_MAIN();
