// GCC 12 reports the _mm512_undefined_ps() in its AVX-512 intrinsics, which Eigen's GEMM
// inlines here, as uninitialised (GCC bug 105593). CMakeLists.txt turns off the
// -Wmaybe-uninitialized form; optimised sanitizer builds give the -Wuninitialized one, which
// is silenced for the intrinsics headers alone (the diagnostic sits at their lines).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <Eigen/Core>
#pragma GCC diagnostic pop

#include "motionstyle/autoencoder.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include "autoencoder_kernels.h"

namespace motionstyle {
namespace {

// Standard normal deviates by Box-Muller from the raw 64-bit engine, whose output the
// standard fixes; std::normal_distribution's algorithm differs between standard libraries,
// and a seed should give the same weights everywhere.
class NormalSource {
 public:
  explicit NormalSource(unsigned long long seed) : bits_(seed) {}

  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double radius = std::sqrt(-2.0 * std::log(Uniform()));
    const double angle = kTwoPi * Uniform();
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }

 private:
  static constexpr double kTwoPi = 6.283185307179586476925286766559;

  // Uniform in (0, 1): the top 53 bits, offset by half a step so log() never sees 0.
  double Uniform() { return (static_cast<double>(bits_() >> 11) + 0.5) * 0x1.0p-53; }

  std::mt19937_64 bits_;
  bool has_spare_ = false;
  double spare_ = 0;
};

void FillNormal(RowMatrixXf& m, double stddev, NormalSource& normal) {
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) m(r, c) = static_cast<float>(stddev * normal.Next());
}

}  // namespace

AutoencoderWeights AutoencoderWeights::Zeros(const AutoencoderShape& shape) {
  if (shape.pose_dim <= 0 || shape.hidden <= 0 || shape.latent <= 0 || shape.kernel <= 0 ||
      shape.kernel % 2 == 0)
    throw std::invalid_argument("autoencoder: sizes must be positive and the kernel odd");
  AutoencoderWeights w;
  w.w1.setZero(shape.hidden, shape.kernel * shape.pose_dim);
  w.b1.setZero(shape.hidden);
  w.w2.setZero(shape.latent, shape.hidden);
  w.b2.setZero(shape.latent);
  w.kernel = shape.kernel;
  return w;
}

AutoencoderWeights AutoencoderWeights::Random(const AutoencoderShape& shape,
                                              unsigned long long seed) {
  AutoencoderWeights w = Zeros(shape);
  NormalSource normal(seed);
  // He initialisation for ReLU layers: variance 2 / fan_in; w1 drawn before w2, row-major.
  FillNormal(w.w1, std::sqrt(2.0 / static_cast<double>(w.w1.cols())), normal);
  FillNormal(w.w2, std::sqrt(2.0 / static_cast<double>(w.w2.cols())), normal);
  return w;
}

AutoencoderShape AutoencoderWeights::shape() const {
  AutoencoderShape s;
  s.pose_dim = kernel > 0 ? static_cast<int>(w1.cols() / kernel) : 0;
  s.hidden = static_cast<int>(w1.rows());
  s.latent = static_cast<int>(w2.rows());
  s.kernel = kernel;
  return s;
}

RowMatrixXf Encode(const AutoencoderWeights& w, const RowMatrixXf& x) {
  return autoencoder_internal::Encode(w, x);
}

RowMatrixXf EncodeWindow(const AutoencoderWeights& w, const RowMatrixXf& x, int first, int count, int stride) {
  using namespace autoencoder_internal;
  CheckWeights(w, x.cols());
  if (stride < 1) throw std::invalid_argument("autoencoder: stride must be positive");
  const int pad = w.kernel / 2;
  const int n = static_cast<int>(x.rows());
  const int span = count > 0 ? (count - 1) * stride + 1 : 0;  // frames from the first row to the last
  RowMatrixXf context = RowMatrixXf::Zero(span + 2 * pad, x.cols());
  for (int r = 0; r < span + 2 * pad; ++r)
    if (const int f = first - pad + r; f >= 0 && f < n) context.row(r) = x.row(f);
  // The windows of every stride-th frame: rows `stride` context rows apart.
  const Windows<float> windows(context.data(), count, w.kernel * x.cols(), Eigen::OuterStride<>(stride * x.cols()));
  RowMatrixXf h = windows * w.w1.transpose();
  AddBiasRelu(h, w.b1);
  RowMatrixXf z(count, w.w2.rows());
  EncoderLatent(w, h, z);
  return z;
}

RowMatrixXf DecoderKernel(const AutoencoderWeights& w) {
  using namespace autoencoder_internal;
  RowMatrixXf wt(w.kernel * w.w1.rows(), PoseDim(w));
  FlippedTransposedKernel(w.w1, w.kernel, wt);
  return wt;
}

RowMatrixXf DecodeWindow(const AutoencoderWeights& w, const RowMatrixXf& kernel, const RowMatrixXf& z, int first,
                         int count) {
  using namespace autoencoder_internal;
  CheckWeights(w, PoseDim(w));
  const int pad = w.kernel / 2;
  const int n = static_cast<int>(z.rows());
  const int lo = std::max(0, first - pad), hi = std::min(n, first + count + pad);
  RowMatrixXf v = RowMatrixXf::Zero(count + 2 * pad, w.w1.rows());
  if (hi > lo) {
    RowMatrixXf u(hi - lo, w.w1.rows());
    DecoderHidden(w, z.middleRows(lo, hi - lo), u);
    u.rowwise() -= w.b1.transpose();
    v.middleRows(lo - (first - pad), hi - lo) = u;
  }
  return WindowsOf(v, w.kernel) * kernel;
}

Eigen::RowVectorXf MeanLatent(const AutoencoderWeights& w, const RowMatrixXf& x, int stride) {
  using namespace autoencoder_internal;
  CheckWeights(w, x.cols());
  if (stride < 1) throw std::invalid_argument("autoencoder: stride must be positive");
  const int pad = w.kernel / 2;
  RowMatrixXf padded(x.rows() + 2 * pad, x.cols());
  CopyPadded(x, pad, padded);
  // Every stride-th im2col window: the windows view with its rows `stride` buffer rows apart.
  const Index rows = (x.rows() + stride - 1) / stride;
  const Windows<float> windows(padded.data(), rows, w.kernel * x.cols(), Eigen::OuterStride<>(stride * x.cols()));
  RowMatrixXf h = windows * w.w1.transpose();
  AddBiasRelu(h, w.b1);
  RowMatrixXf z(rows, w.w2.rows());
  EncoderLatent(w, h, z);
  return z.colwise().mean();
}

RowMatrixXf Decode(const AutoencoderWeights& w, const RowMatrixXf& z) {
  return autoencoder_internal::Decode(w, z);
}

float ReconstructionLossAndGradient(const AutoencoderWeights& w,
                                    const std::vector<const RowMatrixXf*>& batch,
                                    AutoencoderWeights* grad) {
  return autoencoder_internal::LossAndGradient(w, batch, grad);
}

}  // namespace motionstyle
