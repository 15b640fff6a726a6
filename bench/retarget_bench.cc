// What retargeting adds to a stylisation, on one core: binding a rig, bringing a 300-frame
// walk onto the model's skeleton and the result back onto the user's rig, against
// stylising the same walk on a cached 300-frame bank (the work it sits beside).
//
//   MOTIONSTYLE_DATA=../shared/data retarget_bench --benchmark_min_time=0.5
//
// The walk is a real dataset-2 walk moved onto each tool's rig from ../shared/data/rigs (CMU
// 31 joints, Mixamo 55, MakeHuman 75, Z up); times are per CPU second on one thread.

#include <cstdio>
#include <cstdlib>
#include <string>

#include <Eigen/Core>
#include <benchmark/benchmark.h>
#include <omp.h>

#include "motionstyle/model_rig.h"
#include "motionstyle/style_bank.h"
#include "motionstyle/stylizer.h"

namespace motionstyle {
namespace {

std::string DataDir() {
  const char* env = std::getenv("MOTIONSTYLE_DATA");
  return env && *env ? env : "../shared/data";
}

template <typename T>
T OrExit(absl::StatusOr<T> value, const std::string& what) {
  if (!value.ok()) {
    std::fprintf(stderr, "%s: %s\n(set MOTIONSTYLE_DATA to the shared data folder)\n", what.c_str(),
                 std::string(value.status().message()).c_str());
    std::exit(1);
  }
  return *std::move(value);
}

Clip Read(const std::string& path) { return OrExit(ClipFromBvh(OrExit(ReadBvhFile(path), path)), path); }

const Model& TheModel() {
  static const Model model = OrExit(LoadModel(DefaultModelPath()), "model");
  return model;
}

Clip First(const Clip& clip, int frames) { return SubClip(clip, 0, std::min(frames, clip.num_frames)); }

// 300 frames of a real normal walk, and a cached bank of 300 frames of an active one.
const Clip& Source() {
  static const Clip clip = First(Read(DataDir() + "/bandai/dataset-2/dataset-2_walk_normal_001.bvh"), 300);
  return clip;
}
const StyleBank& Bank() {
  static const StyleBank bank = OrExit(
      BuildStyleBank(TheModel(), First(Read(DataDir() + "/bandai/dataset-2/dataset-2_walk_active_001.bvh"), 300)),
      "bank");
  return bank;
}

// The source walk on another tool's rig.
Clip OnRig(const std::string& rig_file) {
  const Clip rig_clip = Read(DataDir() + "/rigs/" + rig_file);
  const RigBinding target = OrExit(BindRig(TheModel(), rig_clip), rig_file);
  const RigPose model_pose = OrExit(ModelRigPose(TheModel()), "model rig");
  return Retarget(Source(), model_pose, 0, target.user, target.user_floor);
}

void OneCore() {
  omp_set_num_threads(1);
  Eigen::setNbThreads(1);
}

void BM_StylizeOnTheModelRig(benchmark::State& state) {
  OneCore();
  const Clip& source = Source();
  for (auto _ : state) {
    auto result = Stylize(TheModel(), source, {{&Bank(), Curve::Constant(1)}}, StylizeOptions{});
    benchmark::DoNotOptimize(result);
  }
  state.SetItemsProcessed(state.iterations() * source.num_frames);
}
BENCHMARK(BM_StylizeOnTheModelRig)->Unit(benchmark::kMillisecond);

// Bind + in + out: everything retargeting adds to one stylisation of the clip.
void BM_Retarget(benchmark::State& state, const std::string& rig_file) {
  OneCore();
  const Clip user = OnRig(rig_file);
  const std::vector<double> times = [&] {
    std::vector<double> t;
    for (int f = 0; f < user.num_frames; ++f) t.push_back(0.9 * f / user.frame_rate);  // a warped time map
    return t;
  }();
  const RigBinding binding = OrExit(BindRig(TheModel(), user), rig_file);
  const Clip on_model = ToModelRig(binding, user);
  for (auto _ : state) {
    auto bound = BindRig(TheModel(), user);
    const Clip in = ToModelRig(*bound, user);
    const Clip out = FromModelRig(*bound, on_model, user, times);
    benchmark::DoNotOptimize(in);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations() * user.num_frames);
}
BENCHMARK_CAPTURE(BM_Retarget, cmu_31_joints, "pybvh-cmu__cmu_12_01_walk.bvh")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Retarget, mixamo_55_joints, "bvh-python__test_freebvh.bvh")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Retarget, makehuman_75_joints_zup, "makehuman__walk1.bvh")->Unit(benchmark::kMillisecond);

// The whole path a user's clip takes (bind, in, stylise, out), for the ratio in one run.
void BM_StylizeOnAnotherRig(benchmark::State& state, const std::string& rig_file) {
  OneCore();
  const Clip user = OnRig(rig_file);
  for (auto _ : state) {
    auto bound = BindRig(TheModel(), user);
    auto result = Stylize(TheModel(), ToModelRig(*bound, user), {{&Bank(), Curve::Constant(1)}}, StylizeOptions{});
    const Clip out = FromModelRig(*bound, result->clip, user, result->source_time);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations() * user.num_frames);
}
BENCHMARK_CAPTURE(BM_StylizeOnAnotherRig, cmu_31_joints, "pybvh-cmu__cmu_12_01_walk.bvh")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_StylizeOnAnotherRig, makehuman_75_joints_zup, "makehuman__walk1.bvh")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace motionstyle

BENCHMARK_MAIN();
