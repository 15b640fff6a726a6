// Autoencoder throughput: Encode + Decode on one core against a direct-loop convolution, a
// stream's thin decoder products warm and after other weights, and a training step (loss and
// gradient of a 16-window batch) at 1 and 2 threads.
//
//   autoencoder_bench --benchmark_min_time=0.5
//
// Shape 63 -> 256 -> 32, kernel 15 (the default model): about 1.0 MFLOP per frame for
// Encode + Decode and about 2.4 MFLOP per frame for a training step. The one-core rates
// are per CPU second, which holds up on a shared machine; the training step's are per
// wall-clock second (its CPU column sums both threads), so run those on a quiet machine.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <benchmark/benchmark.h>
#include <omp.h>

#include "motionstyle/autoencoder.h"

namespace motionstyle {
namespace {

const AutoencoderShape kShape{63, 256, 32, 15};

void UseThreads(int threads) {
  omp_set_num_threads(threads);
  Eigen::setNbThreads(threads);
}

// Smooth, motion-like features: a sinusoid per channel.
RowMatrixXf Sequence(int frames, int seed) {
  RowMatrixXf x(frames, kShape.pose_dim);
  for (int t = 0; t < frames; ++t)
    for (int d = 0; d < kShape.pose_dim; ++d)
      x(t, d) = std::sin(0.05f * (d + 1) * t + 0.3f * (d + seed));
  return x;
}

// Direct convolution loops, the baseline: the obvious code without im2col or GEMM.
RowMatrixXf NaiveEncode(const AutoencoderWeights& w, const RowMatrixXf& x) {
  const int frames = x.rows(), pose_dim = x.cols(), hidden = w.w1.rows(), latent = w.w2.rows();
  const int kernel = w.kernel, r = kernel / 2;
  std::vector<float> h(hidden);
  RowMatrixXf z(frames, latent);
  for (int t = 0; t < frames; ++t) {
    for (int j = 0; j < hidden; ++j) {
      float sum = w.b1(j);
      for (int k = 0; k < kernel; ++k) {
        const int s = t + k - r;
        if (s < 0 || s >= frames) continue;
        for (int d = 0; d < pose_dim; ++d) sum += w.w1(j, k * pose_dim + d) * x(s, d);
      }
      h[j] = std::max(sum, 0.0f);
    }
    for (int l = 0; l < latent; ++l) {
      float sum = w.b2(l);
      for (int j = 0; j < hidden; ++j) sum += w.w2(l, j) * h[j];
      z(t, l) = std::max(sum, 0.0f);
    }
  }
  return z;
}

RowMatrixXf NaiveDecode(const AutoencoderWeights& w, const RowMatrixXf& z) {
  const int frames = z.rows(), hidden = w.w1.rows(), latent = w.w2.rows();
  const int kernel = w.kernel, pose_dim = w.w1.cols() / kernel, r = kernel / 2;
  std::vector<float> v(hidden);
  RowMatrixXf y = RowMatrixXf::Zero(frames, pose_dim);
  for (int t = 0; t < frames; ++t) {
    for (int j = 0; j < hidden; ++j) {
      float sum = 0;
      for (int l = 0; l < latent; ++l) sum += (z(t, l) - w.b2(l)) * w.w2(l, j);
      v[j] = std::max(sum, 0.0f) - w.b1(j);
    }
    // Frame t's tap k lands on output frame t + k - r.
    for (int k = 0; k < kernel; ++k) {
      const int s = t + k - r;
      if (s < 0 || s >= frames) continue;
      for (int j = 0; j < hidden; ++j)
        for (int d = 0; d < pose_dim; ++d) y(s, d) += w.w1(j, k * pose_dim + d) * v[j];
    }
  }
  return y;
}

template <typename EncodeFn, typename DecodeFn>
void RunEncodeDecode(benchmark::State& state, EncodeFn encode, DecodeFn decode) {
  UseThreads(1);
  const int frames = static_cast<int>(state.range(0));
  const AutoencoderWeights w = AutoencoderWeights::Random(kShape, 1);
  const RowMatrixXf x = Sequence(frames, 0);
  for (auto _ : state) {
    RowMatrixXf y = decode(w, encode(w, x));
    benchmark::DoNotOptimize(y.data());
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(frames) * state.iterations(), benchmark::Counter::kIsRate);
}

void BM_EncodeDecode(benchmark::State& state) { RunEncodeDecode(state, Encode, Decode); }
BENCHMARK(BM_EncodeDecode)->Arg(300)->Arg(3000)->Unit(benchmark::kMillisecond);

void BM_NaiveEncodeDecode(benchmark::State& state) {
  RunEncodeDecode(state, NaiveEncode, NaiveDecode);
}
BENCHMARK(BM_NaiveEncodeDecode)->Arg(300)->Unit(benchmark::kMillisecond);

// A stream's decoder window product (DecodeWindowFromHidden: 1 MB of weights, the rows one
// message made ready) per row, warm (the same call again) or, with the second argument 1,
// right after an encoder window product of as many rows (another 1 MB: what a stream does
// between two decodes), timed alone. Arguments: rows, evicted. The figure is us_per_row:
// how much of a thin product's cost is reading the weights back into the cache, the part
// that batching rows (of a longer message, or across streams) spreads.
void BM_DecodeWindowRows(benchmark::State& state) {
  const int rows = static_cast<int>(state.range(0));
  const bool evicted = state.range(1) != 0;
  const WindowKernels kernels(AutoencoderWeights::Random(kShape, 1));
  const RowMatrixXf x = Sequence(rows + kShape.kernel, 2);
  const RowMatrixXf v = DecoderHiddenRows(kernels, EncodeWindow(kernels, x, 0, static_cast<int>(x.rows())));
  double decode_seconds = 0;
  for (auto _ : state) {
    if (evicted) benchmark::DoNotOptimize(EncodeWindow(kernels, x, kShape.kernel / 2, rows));
    const auto start = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(DecodeWindowFromHidden(kernels, v, kShape.kernel / 2, rows));
    decode_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  state.counters["us_per_row"] = 1e6 * decode_seconds / (static_cast<double>(state.iterations()) * rows);
}
BENCHMARK(BM_DecodeWindowRows)->ArgsProduct({{1, 4, 16, 64, 256}, {0, 1}});

// One training step's loss and gradient: 16 windows of up to 240 frames, as the trainer batches
// them (a few shorter, as at the ends of clips). Argument: threads.
void BM_TrainingStep(benchmark::State& state) {
  UseThreads(static_cast<int>(state.range(0)));
  const AutoencoderWeights w = AutoencoderWeights::Random(kShape, 1);
  std::vector<RowMatrixXf> windows;
  double frames = 0;
  for (int i = 0; i < 16; ++i) {
    const int length = i % 5 == 4 ? 200 - 40 * (i / 5) : 240;  // windows 4, 9, 14: 200, 160, 120
    windows.push_back(Sequence(length, i));
    frames += windows.back().rows();
  }
  std::vector<const RowMatrixXf*> batch;
  for (const RowMatrixXf& x : windows) batch.push_back(&x);
  AutoencoderWeights grad;
  for (auto _ : state) benchmark::DoNotOptimize(ReconstructionLossAndGradient(w, batch, &grad));
  state.counters["frames_per_s"] =
      benchmark::Counter(frames * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrainingStep)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

}  // namespace
}  // namespace motionstyle

BENCHMARK_MAIN();
