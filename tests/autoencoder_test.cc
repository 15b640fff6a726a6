// Tests of the tied-weight convolutional autoencoder: the forward passes against direct loops,
// the decoder's convolution as the adjoint of the encoder's, the analytic gradient against
// finite differences (in double, through the templated kernels), batching, determinism and a
// short training run.

// GCC 12 reports the _mm512_undefined_pd() in its AVX-512 intrinsics, inlined here by Eigen's
// GEMM, as uninitialised in sanitizer builds (GCC bug 105593): silenced for those headers only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <Eigen/Core>
#pragma GCC diagnostic pop

#include "motionstyle/autoencoder.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <omp.h>

#include "../engine/src/autoencoder_kernels.h"

namespace motionstyle {
namespace {

namespace internal = autoencoder_internal;
using RowMatrixXd = internal::RowMatrix<double>;
using WeightsD = internal::BasicWeights<double>;

RowMatrixXd RandomMatrix(Eigen::Index rows, Eigen::Index cols, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  RowMatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = normal(rng);
  return m;
}

RowMatrixXf RandomMatrixF(Eigen::Index rows, Eigen::Index cols, unsigned seed) {
  return RandomMatrix(rows, cols, seed).cast<float>();
}

// He-initialised weights with small random biases, so every bias term is exercised.
AutoencoderWeights TestWeights(const AutoencoderShape& shape, unsigned seed) {
  AutoencoderWeights w = AutoencoderWeights::Random(shape, seed);
  w.b1 = 0.2f * RandomMatrixF(shape.hidden, 1, seed + 1);
  w.b2 = 0.2f * RandomMatrixF(shape.latent, 1, seed + 2);
  return w;
}

WeightsD ToDouble(const AutoencoderWeights& w) {
  return {w.w1.cast<double>(), w.b1.cast<double>(), w.w2.cast<double>(), w.b2.cast<double>(),
          w.kernel};
}

template <typename S>
std::vector<const internal::RowMatrix<S>*> Pointers(const std::vector<internal::RowMatrix<S>>& v) {
  std::vector<const internal::RowMatrix<S>*> pointers;
  for (const auto& m : v) pointers.push_back(&m);
  return pointers;
}

// Largest |actual - expected|, relative to max(1, largest |expected|).
template <typename A, typename B>
double RelativeError(const A& actual, const B& expected) {
  const Eigen::MatrixXd a = actual.template cast<double>(), e = expected.template cast<double>();
  if (e.size() == 0) return 0;
  return (a - e).cwiseAbs().maxCoeff() / std::max(1.0, e.cwiseAbs().maxCoeff());
}

// Sets OpenMP's and Eigen's thread counts for a scope.
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads) : saved_(omp_get_max_threads()) {
    omp_set_num_threads(threads);
    Eigen::setNbThreads(threads);
  }
  ~ScopedThreads() {
    omp_set_num_threads(saved_);
    Eigen::setNbThreads(0);  // back to following OpenMP's count
  }
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;

 private:
  int saved_;
};

// ---- A direct-loop reference, straight from the formulas in autoencoder.h ----

double Relu(double v) { return std::max(v, 0.0); }

// pre[t, h] = sum_{k,d} w1[h, kP + d] x[t + k - r, d], frames outside the sequence zero.
RowMatrixXd ReferenceConvolve(const RowMatrixXd& x, const RowMatrixXd& w1, int kernel) {
  const int frames = x.rows(), pose_dim = x.cols(), hidden = w1.rows(), r = kernel / 2;
  RowMatrixXd pre = RowMatrixXd::Zero(frames, hidden);
  for (int t = 0; t < frames; ++t)
    for (int h = 0; h < hidden; ++h)
      for (int k = 0; k < kernel; ++k) {
        const int s = t + k - r;
        if (s < 0 || s >= frames) continue;
        for (int d = 0; d < pose_dim; ++d) pre(t, h) += w1(h, k * pose_dim + d) * x(s, d);
      }
  return pre;
}

// The transpose, as the scatter that defines it: frame t's tap k sends w1[h, kP + d] v[t, h]
// to frame t + k - r.
RowMatrixXd ReferenceConvolveTransposed(const RowMatrixXd& v, const RowMatrixXd& w1, int kernel) {
  const int frames = v.rows(), hidden = w1.rows(), pose_dim = w1.cols() / kernel, r = kernel / 2;
  RowMatrixXd y = RowMatrixXd::Zero(frames, pose_dim);
  for (int t = 0; t < frames; ++t)
    for (int k = 0; k < kernel; ++k) {
      const int s = t + k - r;
      if (s < 0 || s >= frames) continue;
      for (int h = 0; h < hidden; ++h)
        for (int d = 0; d < pose_dim; ++d) y(s, d) += w1(h, k * pose_dim + d) * v(t, h);
    }
  return y;
}

// Every pre-activation of a forward pass, the latents and the reconstruction.
struct ReferencePass {
  RowMatrixXd s1, s2, s3;  // encoder convolution, encoder kernel-1, decoder kernel-1
  RowMatrixXd z, y;
};

void ReferenceEncode(const WeightsD& w, const RowMatrixXd& x, ReferencePass* p) {
  p->s1 = ReferenceConvolve(x, w.w1, w.kernel);
  for (int t = 0; t < p->s1.rows(); ++t)
    for (int h = 0; h < p->s1.cols(); ++h) p->s1(t, h) += w.b1(h);
  p->s2 = RowMatrixXd::Zero(x.rows(), w.w2.rows());
  for (int t = 0; t < x.rows(); ++t)
    for (int l = 0; l < w.w2.rows(); ++l) {
      p->s2(t, l) = w.b2(l);
      for (int h = 0; h < w.w2.cols(); ++h) p->s2(t, l) += w.w2(l, h) * Relu(p->s1(t, h));
    }
  p->z = p->s2.unaryExpr(&Relu);
}

void ReferenceDecode(const WeightsD& w, const RowMatrixXd& z, ReferencePass* p) {
  p->s3 = RowMatrixXd::Zero(z.rows(), w.w2.cols());
  for (int t = 0; t < z.rows(); ++t)
    for (int h = 0; h < w.w2.cols(); ++h)
      for (int l = 0; l < w.w2.rows(); ++l) p->s3(t, h) += (z(t, l) - w.b2(l)) * w.w2(l, h);
  RowMatrixXd v = p->s3.unaryExpr(&Relu);
  for (int t = 0; t < v.rows(); ++t)
    for (int h = 0; h < v.cols(); ++h) v(t, h) -= w.b1(h);
  p->y = ReferenceConvolveTransposed(v, w.w1, w.kernel);
}

ReferencePass ReferenceAutoencode(const WeightsD& w, const RowMatrixXd& x) {
  ReferencePass p;
  ReferenceEncode(w, x, &p);
  ReferenceDecode(w, p.z, &p);
  return p;
}

double ReferenceLoss(const WeightsD& w, const std::vector<RowMatrixXd>& batch) {
  double sum = 0, count = 0;
  for (const RowMatrixXd& x : batch) {
    sum += (ReferenceAutoencode(w, x).y - x).squaredNorm();
    count += x.size();
  }
  return sum / count;
}

// ---- (a) the forward passes against the reference ----

struct ForwardCase {
  int pose_dim, hidden, latent, kernel, frames;
};

class ForwardTest : public ::testing::TestWithParam<ForwardCase> {};

TEST_P(ForwardTest, EncodeAndDecodeMatchDirectLoops) {
  const ForwardCase c = GetParam();
  const unsigned seed = 100 * c.kernel + c.frames;
  const AutoencoderWeights w = TestWeights({c.pose_dim, c.hidden, c.latent, c.kernel}, seed);
  const WeightsD wd = ToDouble(w);
  const RowMatrixXf x = RandomMatrixF(c.frames, c.pose_dim, seed + 3);
  const RowMatrixXf z = RandomMatrixF(c.frames, c.latent, seed + 4);  // Decode takes any latents
  ReferencePass expected;
  ReferenceEncode(wd, x.cast<double>(), &expected);
  ReferenceDecode(wd, z.cast<double>(), &expected);

  const RowMatrixXf encoded = Encode(w, x);
  ASSERT_EQ(encoded.rows(), c.frames);
  ASSERT_EQ(encoded.cols(), c.latent);
  EXPECT_LT(RelativeError(encoded, expected.z), 1e-5);
  const RowMatrixXf decoded = Decode(w, z);
  ASSERT_EQ(decoded.rows(), c.frames);
  ASSERT_EQ(decoded.cols(), c.pose_dim);
  EXPECT_LT(RelativeError(decoded, expected.y), 1e-5);

  // The same kernels in double agree to rounding.
  EXPECT_LT(RelativeError(internal::Encode(wd, x.cast<double>()), expected.z), 1e-12);
  EXPECT_LT(RelativeError(internal::Decode(wd, z.cast<double>()), expected.y), 1e-12);
}

// Kernels 1, 3 and 15; sequences of one frame, shorter than, as long as and longer than the kernel.
INSTANTIATE_TEST_SUITE_P(
    Shapes, ForwardTest,
    ::testing::Values(ForwardCase{5, 7, 3, 1, 1}, ForwardCase{5, 7, 3, 1, 9},
                      ForwardCase{4, 6, 2, 3, 1}, ForwardCase{4, 6, 2, 3, 2},
                      ForwardCase{4, 6, 2, 3, 17}, ForwardCase{3, 9, 4, 15, 1},
                      ForwardCase{3, 9, 4, 15, 6}, ForwardCase{3, 9, 4, 15, 14},
                      ForwardCase{6, 16, 5, 15, 15}, ForwardCase{6, 16, 5, 15, 40},
                      ForwardCase{60, 64, 32, 15, 33}));

// The windowed forms a stream uses: rows of the whole-sequence result from their own windows.
TEST(AutoencoderTest, WindowsAreRowsOfTheWholeSequence) {
  const AutoencoderWeights w = TestWeights({6, 16, 5, 15}, 7);
  const WindowKernels kernels(w);
  const RowMatrixXf x = RandomMatrixF(40, 6, 8), z = RandomMatrixF(40, 5, 9);
  const RowMatrixXf encoded = Encode(w, x), decoded = Decode(w, z);
  for (auto [first, count, stride] : {std::array<int, 3>{0, 40, 1}, {0, 1, 1}, {3, 9, 1}, {35, 5, 1},
                                      {0, 10, 4}, {2, 9, 4}, {5, 3, 7}}) {
    const RowMatrixXf window = EncodeWindow(kernels, x, first, count, stride);
    ASSERT_EQ(window.rows(), count);
    for (int r = 0; r < count; ++r)
      EXPECT_LT((window.row(r) - encoded.row(first + r * stride)).norm(), 1e-5f * encoded.row(first + r * stride).norm() + 1e-6f)
          << "first " << first << " stride " << stride << " row " << r;
  }
  const RowMatrixXf hidden = DecoderHiddenRows(kernels, z);
  for (auto [first, count] : {std::array<int, 2>{0, 40}, {0, 1}, {3, 9}, {35, 5}}) {
    const RowMatrixXf window = DecodeWindow(kernels, z, first, count);
    ASSERT_EQ(window.rows(), count);
    EXPECT_LT((window - decoded.middleRows(first, count)).norm(), 1e-5f * decoded.norm()) << "first " << first;
    EXPECT_EQ(DecodeWindowFromHidden(kernels, hidden, first, count), window) << "first " << first;
  }
  EXPECT_THROW(EncodeWindow(kernels, x, 0, 4, 0), std::invalid_argument);
  EXPECT_THROW(EncodeWindow(kernels, RowMatrixXf(4, 5), 0, 4), std::invalid_argument);
  EXPECT_THROW(DecoderHiddenRows(kernels, RowMatrixXf(4, 6)), std::invalid_argument);
}

// The windowed forms' contract: a row is the same bits whatever else is computed with it, so a
// stream's result cannot depend on how its frames were grouped, nor on rows of other streams.
// Shapes as the default model's (pose_dim 63 pads to 64 columns, hidden 256, latent 32), and
// every row count 1-9 so each tail of the kernel's 4-row blocks is taken.
TEST(AutoencoderTest, WindowRowsAreTheSameBitsHoweverTheyAreGrouped) {
  const AutoencoderWeights w = TestWeights({63, 256, 32, 15}, 11);
  const WindowKernels kernels(w);
  const RowMatrixXf x = RandomMatrixF(30, 63, 12), z = RandomMatrixF(30, 32, 13);
  const RowMatrixXf all_encoded = EncodeWindow(kernels, x, 0, 30), all_decoded = DecodeWindow(kernels, z, 0, 30);
  for (int count = 1; count <= 9; ++count)
    for (int first = 0; first + count <= 30; first += 7) {
      EXPECT_EQ(EncodeWindow(kernels, x, first, count), all_encoded.middleRows(first, count)) << first << "+" << count;
      EXPECT_EQ(DecodeWindow(kernels, z, first, count), all_decoded.middleRows(first, count)) << first << "+" << count;
    }
  // And they are the autoencoder's rows, to float rounding.
  EXPECT_LT((all_encoded - Encode(w, x)).norm(), 1e-5f * all_encoded.norm());
  EXPECT_LT((all_decoded - Decode(w, z)).norm(), 1e-5f * all_decoded.norm());
}

TEST(AutoencoderTest, EmptySequencesGiveEmptyResults) {
  const AutoencoderWeights w = TestWeights({4, 6, 3, 15}, 1);
  const RowMatrixXf z = Encode(w, RowMatrixXf(0, 4));
  EXPECT_EQ(z.rows(), 0);
  EXPECT_EQ(z.cols(), 3);
  const RowMatrixXf y = Decode(w, RowMatrixXf(0, 3));
  EXPECT_EQ(y.rows(), 0);
  EXPECT_EQ(y.cols(), 4);
}

// Encode of a long sequence then of a short one on the same thread: the reused scratch
// storage must not leak the first call's values into the second.
TEST(AutoencoderTest, CallsDoNotSeeEachOthersScratch) {
  const AutoencoderWeights w = TestWeights({4, 6, 3, 5}, 2);
  const RowMatrixXf long_x = RandomMatrixF(50, 4, 3), short_x = RandomMatrixF(3, 4, 4);
  const RowMatrixXf short_first = Decode(w, Encode(w, short_x));
  Decode(w, Encode(w, long_x));
  EXPECT_EQ(Decode(w, Encode(w, short_x)), short_first);
}

TEST(AutoencoderTest, MismatchedShapesThrow) {
  const AutoencoderWeights w = TestWeights({4, 6, 3, 15}, 1);
  EXPECT_THROW(Encode(w, RowMatrixXf::Zero(10, 5)), std::invalid_argument);
  EXPECT_THROW(Decode(w, RowMatrixXf::Zero(10, 4)), std::invalid_argument);
  AutoencoderWeights broken = w;
  broken.b1.resize(5);
  EXPECT_THROW(Encode(broken, RowMatrixXf::Zero(10, 4)), std::invalid_argument);
  broken = w;
  broken.kernel = 4;
  EXPECT_THROW(Encode(broken, RowMatrixXf::Zero(10, 15)), std::invalid_argument);
  broken.kernel = 7;  // w1's 60 columns are not 7 x pose_dim
  EXPECT_THROW(Decode(broken, RowMatrixXf::Zero(10, 3)), std::invalid_argument);

  AutoencoderWeights grad;
  const RowMatrixXf a = RowMatrixXf::Zero(10, 4), b = RowMatrixXf::Zero(10, 5);
  EXPECT_THROW(ReconstructionLossAndGradient(w, {&a, &b}, &grad), std::invalid_argument);
  EXPECT_THROW(ReconstructionLossAndGradient(w, {&a, nullptr}, &grad), std::invalid_argument);
  EXPECT_THROW(ReconstructionLossAndGradient(w, {&a}, nullptr), std::invalid_argument);
  EXPECT_THROW(AutoencoderWeights::Zeros({4, 6, 3, 4}), std::invalid_argument);
  EXPECT_THROW(AutoencoderWeights::Zeros({0, 6, 3, 5}), std::invalid_argument);
}

// ---- Zeros, Random and shape() ----

TEST(AutoencoderTest, ZerosHasTheShapeAskedFor) {
  const AutoencoderWeights w = AutoencoderWeights::Zeros({60, 256, 32, 15});
  EXPECT_EQ(w.w1.rows(), 256);
  EXPECT_EQ(w.w1.cols(), 15 * 60);
  EXPECT_EQ(w.b1.size(), 256);
  EXPECT_EQ(w.w2.rows(), 32);
  EXPECT_EQ(w.w2.cols(), 256);
  EXPECT_EQ(w.b2.size(), 32);
  EXPECT_EQ(w.w1.squaredNorm() + w.b1.squaredNorm() + w.w2.squaredNorm() + w.b2.squaredNorm(), 0);

  for (const AutoencoderShape& shape : {AutoencoderShape{60, 256, 32, 15}, AutoencoderShape{4, 6, 3, 5}}) {
    const AutoencoderShape back = AutoencoderWeights::Zeros(shape).shape();
    EXPECT_EQ(back.pose_dim, shape.pose_dim);
    EXPECT_EQ(back.hidden, shape.hidden);
    EXPECT_EQ(back.latent, shape.latent);
    EXPECT_EQ(back.kernel, shape.kernel);
  }
}

TEST(AutoencoderTest, RandomIsHeInitialisedAndDeterministic) {
  const AutoencoderShape shape{60, 256, 32, 15};
  const AutoencoderWeights a = AutoencoderWeights::Random(shape, 42);
  const AutoencoderWeights b = AutoencoderWeights::Random(shape, 42);
  const AutoencoderWeights c = AutoencoderWeights::Random(shape, 43);
  EXPECT_EQ(a.w1, b.w1);
  EXPECT_EQ(a.w2, b.w2);
  EXPECT_NE(a.w1, c.w1);
  EXPECT_EQ(a.kernel, 15);
  EXPECT_EQ(a.b1.squaredNorm() + a.b2.squaredNorm(), 0);
  // Sample moments against N(0, 2 / fan_in), from 230k and 8k draws.
  auto stddev = [](const RowMatrixXf& m) {
    const Eigen::ArrayXXd d = m.cast<double>().array();
    return std::sqrt((d - d.mean()).square().mean());
  };
  EXPECT_NEAR(a.w1.cast<double>().mean(), 0, 0.01 * std::sqrt(2.0 / 900));
  EXPECT_NEAR(stddev(a.w1) / std::sqrt(2.0 / 900), 1, 0.01);
  EXPECT_NEAR(stddev(a.w2) / std::sqrt(2.0 / 256), 1, 0.05);
}

// ---- (b) the decoder's convolution is the adjoint of the encoder's ----

TEST(AutoencoderTest, TransposedConvolutionIsTheAdjoint) {
  for (int kernel : {1, 3, 5, 15})
    for (int frames : {1, 2, kernel - 1, kernel, 3 * kernel + 2}) {
      if (frames < 1) continue;
      const int pose_dim = 4, hidden = 7, r = kernel / 2;
      const unsigned seed = 10 * kernel + frames;
      const RowMatrixXd w1 = RandomMatrix(hidden, kernel * pose_dim, seed);
      const RowMatrixXd x = RandomMatrix(frames, pose_dim, seed + 1);
      const RowMatrixXd v = RandomMatrix(frames, hidden, seed + 2);
      RowMatrixXd padded_x(frames + 2 * r, pose_dim), padded_v(frames + 2 * r, hidden);
      internal::CopyPadded(x, r, padded_x);
      internal::CopyPadded(v, r, padded_v);
      RowMatrixXd wt(kernel * hidden, pose_dim), conv_x(frames, hidden), conv_t_v(frames, pose_dim);
      internal::FlippedTransposedKernel(w1, kernel, wt);
      internal::Convolve(padded_x, w1, kernel, conv_x);
      internal::ConvolveTransposed(padded_v, wt, kernel, conv_t_v);

      // <conv(x), v> == <x, conv^T(v)>
      const double lhs = conv_x.cwiseProduct(v).sum(), rhs = x.cwiseProduct(conv_t_v).sum();
      EXPECT_NEAR(lhs, rhs, 1e-12 * (1 + std::abs(lhs))) << "kernel " << kernel << ", frames " << frames;
      // And each is the map it claims to be.
      EXPECT_LT(RelativeError(conv_x, ReferenceConvolve(x, w1, kernel)), 1e-12);
      EXPECT_LT(RelativeError(conv_t_v, ReferenceConvolveTransposed(v, w1, kernel)), 1e-12);
      // Decode's form, in output blocks of every size (the halo crosses block boundaries).
      for (Eigen::Index block : {1, 2, kernel, frames}) {
        RowMatrixXd products(block + 2 * r, kernel * pose_dim), by_shifts(frames, pose_dim);
        internal::ConvolveTransposedByShifts(v, w1, kernel, block, products, by_shifts);
        EXPECT_LT(RelativeError(by_shifts, conv_t_v), 1e-12) << "kernel " << kernel << ", frames " << frames
                                                             << ", block " << block;
      }
    }
}

// With zero biases and inputs that every ReLU passes, the autoencoder is the linear map
// C^T W2^T W2 C for the convolution C: symmetric, so <AE(x1), x2> == <x1, AE(x2)>. This checks
// that the public Encode and Decode use w1 in adjoint directions, beyond the kernel helpers.
TEST(AutoencoderTest, LinearRegimeAutoencoderIsSymmetric) {
  const AutoencoderShape shape{3, 5, 4, 15};
  AutoencoderWeights w = AutoencoderWeights::Zeros(shape);
  // Non-negative weights and inputs keep every pre-activation non-negative.
  w.w1 = RandomMatrixF(shape.hidden, shape.kernel * shape.pose_dim, 7).cwiseAbs();
  w.w2 = RandomMatrixF(shape.latent, shape.hidden, 8).cwiseAbs();
  const RowMatrixXf x1 = RandomMatrixF(20, 3, 9).cwiseAbs(), x2 = RandomMatrixF(20, 3, 10).cwiseAbs();
  const double lhs = Decode(w, Encode(w, x1)).cast<double>().cwiseProduct(x2.cast<double>()).sum();
  const double rhs = x1.cast<double>().cwiseProduct(Decode(w, Encode(w, x2)).cast<double>()).sum();
  EXPECT_NEAR(lhs, rhs, 1e-5 * std::abs(lhs));
}

// ---- (c) the gradient against finite differences, (d) batching ----

// The small network and batch of the gradient checks: sequences longer than, shorter than and
// (for kernel 5) as long as the kernel, and an empty one.
struct GradientProblem {
  explicit GradientProblem(int kernel) : weights(TestWeights({4, 6, 3, kernel}, 2025 + kernel)) {}

  AutoencoderWeights weights;
  std::vector<RowMatrixXd> batch = {RandomMatrix(9, 4, 1), RandomMatrix(3, 4, 2),
                                    RandomMatrix(0, 4, 3), RandomMatrix(5, 4, 4)};
};

// The smallest |pre-activation| over the batch: finite differences are only valid where no
// ReLU changes side within the step.
double SmallestPreactivation(const WeightsD& w, const std::vector<RowMatrixXd>& batch) {
  double smallest = std::numeric_limits<double>::infinity();
  for (const RowMatrixXd& x : batch) {
    if (x.rows() == 0) continue;
    const ReferencePass p = ReferenceAutoencode(w, x);
    for (const RowMatrixXd* s : {&p.s1, &p.s2, &p.s3}) smallest = std::min(smallest, s->cwiseAbs().minCoeff());
  }
  return smallest;
}

// Central differences of the reference loss for every coordinate of one tensor.
template <typename Tensor>
Tensor FiniteDifferences(WeightsD w, Tensor WeightsD::*tensor, const std::vector<RowMatrixXd>& batch,
                         double step) {
  Tensor fd((w.*tensor).rows(), (w.*tensor).cols());
  for (Eigen::Index i = 0; i < fd.size(); ++i) {
    double& coordinate = (w.*tensor).data()[i];
    const double original = coordinate;
    coordinate = original + step;
    const double up = ReferenceLoss(w, batch);
    coordinate = original - step;
    const double down = ReferenceLoss(w, batch);
    coordinate = original;
    fd.data()[i] = (up - down) / (2 * step);
  }
  return fd;
}

template <typename Tensor>
void ExpectGradientMatches(const Tensor& analytic, const Tensor& numeric, const char* name) {
  ASSERT_EQ(analytic.rows(), numeric.rows()) << name;
  ASSERT_EQ(analytic.cols(), numeric.cols()) << name;
  for (Eigen::Index i = 0; i < analytic.size(); ++i) {
    const double a = analytic.data()[i], n = numeric.data()[i];
    EXPECT_NEAR(a, n, 1e-6 * std::max(std::abs(a), std::abs(n)) + 1e-9) << name << "[" << i << "]";
  }
}

class GradientTest : public ::testing::TestWithParam<int> {};

TEST_P(GradientTest, MatchesFiniteDifferencesInDouble) {
  const GradientProblem problem(GetParam());
  const WeightsD w = ToDouble(problem.weights);
  const std::vector<RowMatrixXd>& batch = problem.batch;
  constexpr double kStep = 1e-6;
  // A perturbed coordinate moves a pre-activation by about step x |input| (< 1e-5 here).
  ASSERT_GT(SmallestPreactivation(w, batch), 1e-4) << "pick another seed: a ReLU sits on its kink";

  WeightsD grad;
  const double loss = internal::LossAndGradient(w, Pointers(batch), &grad);
  EXPECT_NEAR(loss, ReferenceLoss(w, batch), 1e-12 * loss);
  ExpectGradientMatches(grad.w1, FiniteDifferences(w, &WeightsD::w1, batch, kStep), "w1");
  ExpectGradientMatches(grad.b1, FiniteDifferences(w, &WeightsD::b1, batch, kStep), "b1");
  ExpectGradientMatches(grad.w2, FiniteDifferences(w, &WeightsD::w2, batch, kStep), "w2");
  ExpectGradientMatches(grad.b2, FiniteDifferences(w, &WeightsD::b2, batch, kStep), "b2");
}

// The public float entry point computes the same loss and gradient as the double kernels.
TEST_P(GradientTest, FloatAgreesWithDouble) {
  const GradientProblem problem(GetParam());
  std::vector<RowMatrixXf> batch_f;
  for (const RowMatrixXd& x : problem.batch) batch_f.push_back(x.cast<float>());
  AutoencoderWeights grad_f;
  const float loss_f = ReconstructionLossAndGradient(problem.weights, Pointers(batch_f), &grad_f);
  WeightsD grad_d;
  const double loss_d = internal::LossAndGradient(ToDouble(problem.weights), Pointers(problem.batch), &grad_d);
  EXPECT_NEAR(loss_f, loss_d, 1e-5 * loss_d);
  EXPECT_LT(RelativeError(grad_f.w1, grad_d.w1), 1e-5);
  EXPECT_LT(RelativeError(grad_f.b1, grad_d.b1), 1e-5);
  EXPECT_LT(RelativeError(grad_f.w2, grad_d.w2), 1e-5);
  EXPECT_LT(RelativeError(grad_f.b2, grad_d.b2), 1e-5);
  EXPECT_EQ(grad_f.kernel, problem.weights.kernel);
}

// (d) Sequences in a batch are independent: the batch's loss and gradient are the
// frame-weighted means of each sequence's alone.
TEST_P(GradientTest, BatchIsTheFrameWeightedMeanOfItsSequences) {
  const GradientProblem problem(GetParam());
  const WeightsD w = ToDouble(problem.weights);
  WeightsD batch_grad;
  const double batch_loss = internal::LossAndGradient(w, Pointers(problem.batch), &batch_grad);

  double total_frames = 0;
  for (const RowMatrixXd& x : problem.batch) total_frames += x.rows();
  double loss = 0;
  WeightsD sum{RowMatrixXd::Zero(w.w1.rows(), w.w1.cols()), Eigen::VectorXd::Zero(w.b1.size()),
               RowMatrixXd::Zero(w.w2.rows(), w.w2.cols()), Eigen::VectorXd::Zero(w.b2.size()), w.kernel};
  for (const RowMatrixXd& x : problem.batch) {
    WeightsD g;
    const double weight = x.rows() / total_frames;
    loss += weight * internal::LossAndGradient(w, {&x}, &g);
    sum.w1 += weight * g.w1;
    sum.b1 += weight * g.b1;
    sum.w2 += weight * g.w2;
    sum.b2 += weight * g.b2;
  }
  EXPECT_NEAR(batch_loss, loss, 1e-13 * loss);
  EXPECT_LT(RelativeError(batch_grad.w1, sum.w1), 1e-13);
  EXPECT_LT(RelativeError(batch_grad.b1, sum.b1), 1e-13);
  EXPECT_LT(RelativeError(batch_grad.w2, sum.w2), 1e-13);
  EXPECT_LT(RelativeError(batch_grad.b2, sum.b2), 1e-13);
}

// With n threads the batch is cut into n runs whose gradients are summed: any thread count
// gives the one-thread result up to rounding.
TEST_P(GradientTest, ThreadCountsAgree) {
  const GradientProblem problem(GetParam());
  const WeightsD w = ToDouble(problem.weights);
  WeightsD one;
  double one_loss;
  {
    ScopedThreads scoped(1);
    one_loss = internal::LossAndGradient(w, Pointers(problem.batch), &one);
  }
  for (int threads : {2, 3, 5}) {
    ScopedThreads scoped(threads);
    WeightsD many;
    EXPECT_NEAR(internal::LossAndGradient(w, Pointers(problem.batch), &many), one_loss, 1e-13 * one_loss);
    EXPECT_LT(RelativeError(many.w1, one.w1), 1e-13) << threads << " threads";
    EXPECT_LT(RelativeError(many.b1, one.b1), 1e-13) << threads << " threads";
    EXPECT_LT(RelativeError(many.w2, one.w2), 1e-13) << threads << " threads";
    EXPECT_LT(RelativeError(many.b2, one.b2), 1e-13) << threads << " threads";
  }
}

INSTANTIATE_TEST_SUITE_P(Kernels, GradientTest, ::testing::Values(1, 3, 5, 15));

TEST(AutoencoderGradientTest, EmptyBatchHasZeroLossAndGradient) {
  const AutoencoderWeights w = TestWeights({4, 6, 3, 15}, 5);
  AutoencoderWeights grad = TestWeights({4, 6, 3, 15}, 6);  // stale values must be cleared
  EXPECT_EQ(ReconstructionLossAndGradient(w, {}, &grad), 0);
  EXPECT_EQ(grad.w1, RowMatrixXf::Zero(6, 60));
  EXPECT_EQ(grad.b1, Eigen::VectorXf::Zero(6));
  EXPECT_EQ(grad.w2, RowMatrixXf::Zero(3, 6));
  EXPECT_EQ(grad.b2, Eigen::VectorXf::Zero(3));
}

// ---- (e) determinism ----

bool BitIdentical(const AutoencoderWeights& a, const AutoencoderWeights& b) {
  auto same = [](const auto& x, const auto& y) {
    return x.size() == y.size() &&
           std::memcmp(x.data(), y.data(), sizeof(float) * static_cast<std::size_t>(x.size())) == 0;
  };
  return same(a.w1, b.w1) && same(a.b1, b.b1) && same(a.w2, b.w2) && same(a.b2, b.b2);
}

TEST(AutoencoderGradientTest, RepeatedCallsAreBitIdentical) {
  const AutoencoderWeights w = TestWeights({12, 48, 8, 15}, 11);
  std::vector<RowMatrixXf> batch;
  for (int i = 0; i < 6; ++i) batch.push_back(RandomMatrixF(40 + 17 * i, 12, 20 + i));
  for (int threads : {1, 2}) {
    ScopedThreads scoped(threads);
    AutoencoderWeights first, second;
    const float loss1 = ReconstructionLossAndGradient(w, Pointers(batch), &first);
    const float loss2 = ReconstructionLossAndGradient(w, Pointers(batch), &second);
    EXPECT_EQ(std::memcmp(&loss1, &loss2, sizeof(float)), 0) << threads << " threads";
    EXPECT_TRUE(BitIdentical(first, second)) << threads << " threads";
  }
}

// ---- (f) training reduces the loss ----

// Adam over the four tensors.
class Adam {
 public:
  Adam(const AutoencoderWeights& like, float rate) : rate_(rate) {
    m_.w1.setZero(like.w1.rows(), like.w1.cols());
    m_.b1.setZero(like.b1.size());
    m_.w2.setZero(like.w2.rows(), like.w2.cols());
    m_.b2.setZero(like.b2.size());
    v_ = m_;
  }

  void Step(const AutoencoderWeights& grad, AutoencoderWeights* w) {
    ++steps_;
    Update(grad.w1, &m_.w1, &v_.w1, &w->w1);
    Update(grad.b1, &m_.b1, &v_.b1, &w->b1);
    Update(grad.w2, &m_.w2, &v_.w2, &w->w2);
    Update(grad.b2, &m_.b2, &v_.b2, &w->b2);
  }

 private:
  template <typename Tensor>
  void Update(const Tensor& g, Tensor* m, Tensor* v, Tensor* w) const {
    constexpr float kBeta1 = 0.9f, kBeta2 = 0.999f, kEpsilon = 1e-8f;
    *m = kBeta1 * *m + (1 - kBeta1) * g;
    *v = kBeta2 * *v + (1 - kBeta2) * g.cwiseProduct(g);
    const float m_scale = 1 / (1 - std::pow(kBeta1, steps_)), v_scale = 1 / (1 - std::pow(kBeta2, steps_));
    w->array() -= rate_ * (m_scale * m->array()) / ((v_scale * v->array()).sqrt() + kEpsilon);
  }

  float rate_;
  int steps_ = 0;
  AutoencoderWeights m_, v_;
};

// Sums of two sinusoids per channel: smooth, like normalised motion features.
RowMatrixXf SmoothSignal(int frames, int channels, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> frequency(0.02f, 0.15f), phase(0, 6.28f);
  RowMatrixXf x(frames, channels);
  for (int c = 0; c < channels; ++c) {
    const float f1 = frequency(rng), f2 = frequency(rng), p1 = phase(rng), p2 = phase(rng);
    for (int t = 0; t < frames; ++t) x(t, c) = std::sin(f1 * t + p1) + 0.5f * std::sin(f2 * t + p2);
  }
  return x;
}

TEST(AutoencoderTrainingTest, AdamReducesTheLossByALargeFactor) {
  // One thread: with ctest running tests side by side, tiny GEMMs split over two threads
  // spend their time waiting for each other.
  ScopedThreads one_thread(1);
  // Kernel 15 as in the real model; a latent wider than pose_dim can reconstruct almost exactly.
  AutoencoderWeights w = AutoencoderWeights::Random({6, 32, 8, 15}, 3);
  std::vector<RowMatrixXf> batch;
  for (int i = 0; i < 4; ++i) batch.push_back(SmoothSignal(48 + 16 * i, 6, 30 + i));
  Adam adam(w, 3e-3f);
  AutoencoderWeights grad;
  const float initial = ReconstructionLossAndGradient(w, Pointers(batch), &grad);
  float loss = initial;
  for (int step = 0; step < 300; ++step) {
    adam.Step(grad, &w);
    loss = ReconstructionLossAndGradient(w, Pointers(batch), &grad);
  }
  EXPECT_LT(loss, initial / 50) << "initial " << initial << ", after 300 steps " << loss;
}

}  // namespace
}  // namespace motionstyle
