// GCC 12 reports the _mm512_undefined_ps() in its AVX-512 intrinsics, which Eigen's GEMM
// inlines here, as uninitialised (GCC bug 105593). CMakeLists.txt turns off the
// -Wmaybe-uninitialized form; optimised sanitizer builds give the -Wuninitialized one, which
// is silenced for the intrinsics headers alone (the diagnostic sits at their lines).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <Eigen/Core>
#pragma GCC diagnostic pop

#include "motionstyle/autoencoder.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "autoencoder_kernels.h"
#include "row_product.h"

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

struct WindowKernels::Prepared {
  int pose_dim, hidden, latent, kernel;
  row_product::PreparedWeights w1_transposed;   // kernel * pose_dim x hidden
  row_product::PreparedWeights w2_transposed;   // hidden x latent
  row_product::PreparedWeights w2;              // latent x hidden
  row_product::PreparedWeights flipped_kernel;  // kernel * hidden x pose_dim (autoencoder_kernels.h)
  Eigen::RowVectorXf b1, b2;
  Eigen::RowVectorXf decoder_shift;             // -(W2^T b2)
};

namespace {

std::unique_ptr<const WindowKernels::Prepared> Prepare(const AutoencoderWeights& w) {
  using namespace autoencoder_internal;
  CheckWeights(w, PoseDim(w));
  RowMatrixXf flipped(w.kernel * w.w1.rows(), PoseDim(w));
  FlippedTransposedKernel(w.w1, w.kernel, flipped);
  return std::unique_ptr<const WindowKernels::Prepared>(new WindowKernels::Prepared{
      static_cast<int>(PoseDim(w)), static_cast<int>(w.w1.rows()), static_cast<int>(w.w2.rows()), w.kernel,
      row_product::PreparedWeights(w.w1.transpose()), row_product::PreparedWeights(w.w2.transpose()),
      row_product::PreparedWeights(w.w2), row_product::PreparedWeights(flipped), w.b1.transpose(), w.b2.transpose(),
      -(w.w2.transpose() * w.b2).transpose()});
}

// rows x b.padded_cols() = the rows of `a` (row stride lda) times b, plus `bias`, through a
// relu when `relu`; the padding columns are cut off.
RowMatrixXf Layer(const float* a, Eigen::Index lda, Eigen::Index rows, const row_product::PreparedWeights& b,
                  const Eigen::RowVectorXf& bias, bool relu) {
  RowMatrixXf out(rows, b.padded_cols());
  row_product::RowProduct(a, lda, rows, b, out.data(), out.cols());
  RowMatrixXf result = out.leftCols(b.cols()).rowwise() + bias;
  if (relu) result = result.cwiseMax(0.0f);
  return result;
}

}  // namespace

WindowKernels::WindowKernels(const AutoencoderWeights& w) : prepared_(Prepare(w)) {}
WindowKernels::~WindowKernels() = default;
int WindowKernels::pose_dim() const { return prepared_->pose_dim; }
int WindowKernels::hidden() const { return prepared_->hidden; }
int WindowKernels::latent() const { return prepared_->latent; }
int WindowKernels::kernel() const { return prepared_->kernel; }
const char* WindowKernels::InstructionSet() { return row_product::InstructionSet(); }
std::size_t WindowKernels::bytes() const {
  const Prepared& p = *prepared_;
  return p.w1_transposed.bytes() + p.w2_transposed.bytes() + p.w2.bytes() + p.flipped_kernel.bytes();
}

RowMatrixXf EncodeWindow(const WindowKernels& k, const RowMatrixXf& x, int first, int count, int stride) {
  const WindowKernels::Prepared& p = k.prepared();
  if (x.cols() != p.pose_dim)
    throw std::invalid_argument("autoencoder: sequences have " + std::to_string(x.cols()) + " channels, the weights " +
                                std::to_string(p.pose_dim));
  if (stride < 1) throw std::invalid_argument("autoencoder: stride must be positive");
  if (count <= 0) return RowMatrixXf(0, p.latent);
  const int pad = p.kernel / 2;
  const int n = static_cast<int>(x.rows());
  const int span = (count - 1) * stride + 1;  // frames from the first row to the last
  RowMatrixXf context = RowMatrixXf::Zero(span + 2 * pad, x.cols());
  for (int r = 0; r < span + 2 * pad; ++r)
    if (const int f = first - pad + r; f >= 0 && f < n) context.row(r) = x.row(f);
  // The windows of every stride-th frame: kernel consecutive context rows, `stride` rows apart.
  const RowMatrixXf h = Layer(context.data(), stride * x.cols(), count, p.w1_transposed, p.b1, true);
  return Layer(h.data(), h.cols(), count, p.w2_transposed, p.b2, true);
}

RowMatrixXf DecoderHiddenRows(const WindowKernels& k, const RowMatrixXf& z) {
  const WindowKernels::Prepared& p = k.prepared();
  if (z.cols() != p.latent)
    throw std::invalid_argument("autoencoder: latents have " + std::to_string(z.cols()) + " channels, the weights " +
                                std::to_string(p.latent));
  RowMatrixXf v = Layer(z.data(), z.cols(), z.rows(), p.w2, p.decoder_shift, true);
  v.rowwise() -= p.b1;
  return v;
}

RowMatrixXf DecodeWindowFromHidden(const WindowKernels& k, const RowMatrixXf& v, int first, int count) {
  const WindowKernels::Prepared& p = k.prepared();
  if (v.cols() != p.hidden)
    throw std::invalid_argument("autoencoder: decoder rows have " + std::to_string(v.cols()) + " channels, the weights " +
                                std::to_string(p.hidden));
  if (count <= 0) return RowMatrixXf(0, p.pose_dim);
  const int pad = p.kernel / 2;
  const int n = static_cast<int>(v.rows());
  RowMatrixXf context = RowMatrixXf::Zero(count + 2 * pad, p.hidden);
  for (int r = 0; r < count + 2 * pad; ++r)
    if (const int f = first - pad + r; f >= 0 && f < n) context.row(r) = v.row(f);
  // The transposed convolution as an ordinary one (autoencoder_kernels.h): window r is
  // context rows r .. r + kernel - 1.
  return Layer(context.data(), p.hidden, count, p.flipped_kernel, Eigen::RowVectorXf::Zero(p.pose_dim), false);
}

RowMatrixXf DecodeWindow(const WindowKernels& k, const RowMatrixXf& z, int first, int count) {
  const int pad = k.kernel() / 2;
  const int n = static_cast<int>(z.rows());
  const int lo = std::clamp(first - pad, 0, n), hi = std::clamp(first + count + pad, lo, n);
  return DecodeWindowFromHidden(k, DecoderHiddenRows(k, z.middleRows(lo, hi - lo)), first - lo, count);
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
