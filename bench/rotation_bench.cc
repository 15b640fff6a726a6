// The wire's and the BVH writer's rotation conversions, per call: a quaternion to Euler
// angles (three per joint of every frame a server sends) and back, over random rotations
// in every Tait-Bryan order.
//
//   rotation_bench
#include <random>
#include <vector>

#include "benchmark/benchmark.h"
#include "motionstyle/rotation.h"

namespace motionstyle {
namespace {

constexpr int kRotations = 4096;

std::vector<Quat> RandomRotations() {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  std::vector<Quat> out;
  for (int i = 0; i < kRotations; ++i) out.push_back(Quat(normal(rng), normal(rng), normal(rng), normal(rng)).normalized());
  return out;
}

const EulerOrder kOrders[] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};

void BM_EulerFromQuat(benchmark::State& state) {
  const std::vector<Quat> rotations = RandomRotations();
  const EulerOrder order = kOrders[state.range(0)];
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(EulerFromQuat(rotations[i], order));
    i = (i + 1) % rotations.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EulerFromQuat)->DenseRange(0, 5);

// With the previous frame's angles to stay near, as the wire encoder calls it.
void BM_EulerFromQuatNear(benchmark::State& state) {
  const std::vector<Quat> rotations = RandomRotations();
  const EulerOrder order = kOrders[state.range(0)];
  const Vec3 near(0.1, -0.2, 0.3);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(EulerFromQuat(rotations[i], order, near));
    i = (i + 1) % rotations.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EulerFromQuatNear)->Arg(4);  // ZXY, the bundled data's order

// A frame of the bundled skeleton's 26 joints (ZXY), near the previous frame's angles, as the
// wire encoder and the BVH writer convert it: one at a time (0) or batched (1,
// EulerFromQuats). Items are joints.
void BM_EulerFromQuatsFrame(benchmark::State& state) {
  constexpr int kJoints = 26;
  const std::vector<Quat> rotations = RandomRotations();
  const std::vector<EulerOrder> orders(kJoints, kOrders[4]);
  std::vector<Vec3> angles(kJoints, Vec3(0.1, -0.2, 0.3));
  std::size_t i = 0;
  for (auto _ : state) {
    const Quat* frame = rotations.data() + i;
    if (state.range(0) == 1) {
      EulerFromQuats(kJoints, frame, orders.data(), angles.data(), angles.data());
    } else {
      for (int j = 0; j < kJoints; ++j) angles[j] = EulerFromQuat(frame[j], orders[j], angles[j]);
    }
    benchmark::DoNotOptimize(angles.data());
    i = (i + kJoints) % (rotations.size() - kJoints);
  }
  state.SetItemsProcessed(state.iterations() * kJoints);
}
BENCHMARK(BM_EulerFromQuatsFrame)->Arg(0)->Arg(1);

void BM_QuatFromEuler(benchmark::State& state) {
  std::vector<Vec3> angles;
  for (const Quat& q : RandomRotations()) angles.push_back(EulerFromQuat(q, kOrders[4]));
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(QuatFromEuler(angles[i], kOrders[4]));
    i = (i + 1) % angles.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_QuatFromEuler);

}  // namespace
}  // namespace motionstyle

BENCHMARK_MAIN();
