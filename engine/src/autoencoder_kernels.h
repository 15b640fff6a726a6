// The arithmetic of the tied-weight convolutional autoencoder (motionstyle/autoencoder.h),
// templated over the scalar type so the tests can check gradients in double. Private to the
// engine and its tests; autoencoder.cc instantiates it for float behind the public API.
//
// Index conventions, for a kernel K = 2r + 1 and a sequence of T frames x C channels:
//
//   A padded buffer holds the sequence row-major with r zero rows before and after it, so
//   buffer row p is frame p - r. The window of frame t is frames t - r .. t + r, which is
//   buffer rows t .. t + 2r: K * C consecutive scalars starting at buffer row t. So the im2col
//   matrix (T x K*C, column k*C + c = channel c of frame t + k - r, the w1 column convention)
//   is a strided view of the buffer, row t starting at element t * C, with no copy: WindowsOf.
//
//   Convolution, pose_dim P -> hidden H:   pre[t, h] = sum_{k,d} w1[h, kP + d] x[t + k - r, d]
//                                          pre = Windows(x) w1^T.
//   Its transpose (the adjoint linear map, H -> P):
//     y[s, d] = sum_{t,k,h : t + k - r = s} w1[h, kP + d] v[t, h]
//             = sum_{j,h} v[s + j - r, h] w1[h, (K-1-j)P + d]        (j = K - 1 - k)
//   an ordinary convolution of v with the flipped, transposed kernel
//     wt[jH + h, d] = w1[h, (K-1-j)P + d]:                 y = Windows(v) wt.
//
// Weights are motionstyle::AutoencoderWeights or BasicWeights<S>: members w1, b1, w2, b2 and
// kernel, laid out as in autoencoder.h.
#pragma once

#include <algorithm>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

namespace motionstyle::autoencoder_internal {

using Eigen::Index;

template <typename S>
using RowMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename S>
using ColMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
template <typename S>
using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <typename S>
using RowView = Eigen::Map<RowMatrix<S>, Eigen::AlignedMax>;
template <typename S>
using ColView = Eigen::Map<ColMatrix<S>, Eigen::AlignedMax>;
template <typename S>
using Windows = Eigen::Map<const RowMatrix<S>, Eigen::Unaligned, Eigen::OuterStride<>>;

// The weights in any scalar type (autoencoder.h's AutoencoderWeights is the float one).
template <typename S>
struct BasicWeights {
  RowMatrix<S> w1;
  Vector<S> b1;
  RowMatrix<S> w2;
  Vector<S> b2;
  int kernel = 15;
};

template <typename Weights>
using ScalarOf = typename decltype(Weights::w1)::Scalar;

// Storage for the intermediates, kept per thread from call to call. glibc returns freed
// multi-megabyte blocks to the kernel, and faulting their pages back in on every call cost more
// than the arithmetic (a 300-frame Encode + Decode took 2.5x as long). A thread keeps the
// largest size it has needed: about 4 x frames x hidden scalars after a training step.
template <typename S>
class Scratch {
 public:
  enum Slot {
    kPaddedInput, kHidden, kLatent, kDecoderHidden, kPaddedDecoderInput, kFlippedKernel, kDecoderProducts,
    kOutput, kPaddedError, kHiddenGradient, kLatentGradient, kSlots
  };

  static Scratch& ForThisThread() {
    thread_local Scratch scratch;
    return scratch;
  }

  // Slot `slot` as a matrix, contents unspecified, valid until the slot is taken again.
  RowView<S> Row(Slot slot, Index rows, Index cols) {
    return RowView<S>(Take(slot, rows * cols), rows, cols);
  }
  ColView<S> Col(Slot slot, Index rows, Index cols) {
    return ColView<S>(Take(slot, rows * cols), rows, cols);
  }

 private:
  using Storage = std::vector<S, Eigen::aligned_allocator<S>>;

  S* Take(Slot slot, Index size) {
    Storage& storage = storage_[slot];
    if (static_cast<Index>(storage.size()) < size) storage = Storage(static_cast<std::size_t>(size));
    return storage.data();
  }

  Storage storage_[kSlots];
};

// Throws std::invalid_argument unless the tensors fit together, the kernel is odd and the
// sequences have `pose_dim` channels.
template <typename Weights>
void CheckWeights(const Weights& w, Index pose_dim) {
  auto fail = [](const std::string& what) { throw std::invalid_argument("autoencoder: " + what); };
  if (w.kernel <= 0 || w.kernel % 2 == 0)
    fail("the kernel must be odd and positive, not " + std::to_string(w.kernel));
  if (w.w1.rows() == 0 || w.b1.size() != w.w1.rows() || w.w2.cols() != w.w1.rows())
    fail("b1 and w2 must match w1's " + std::to_string(w.w1.rows()) + " hidden channels");
  if (w.w2.rows() == 0 || w.b2.size() != w.w2.rows())
    fail("b2 must match w2's " + std::to_string(w.w2.rows()) + " latent channels");
  if (w.w1.cols() == 0 || w.w1.cols() % w.kernel != 0)
    fail("w1's " + std::to_string(w.w1.cols()) + " columns are not kernel x pose_dim");
  if (pose_dim != w.w1.cols() / w.kernel)
    fail("sequences have " + std::to_string(pose_dim) + " channels, the weights " +
         std::to_string(w.w1.cols() / w.kernel));
}

template <typename Weights>
Index PoseDim(const Weights& w) {
  return w.kernel > 0 ? w.w1.cols() / w.kernel : 0;
}

// Writes `x` with `pad` zero rows before and after it into `buffer` (x.rows() + 2 pad rows).
template <typename X, typename Buffer>
void CopyPadded(const X& x, int pad, Buffer&& buffer) {
  buffer.topRows(pad).setZero();
  buffer.middleRows(pad, x.rows()) = x;
  buffer.bottomRows(pad).setZero();
}

// The im2col view of a contiguous row-major padded buffer: one row per window of `kernel`
// buffer rows, so buffer.rows() - (kernel - 1) rows of kernel * channels.
template <typename Buffer>
Windows<typename Buffer::Scalar> WindowsOf(const Buffer& buffer, int kernel) {
  static_assert(Buffer::IsRowMajor, "windows need row-major storage");
  eigen_assert(buffer.outerStride() == buffer.cols());
  const Index channels = buffer.cols();
  return Windows<typename Buffer::Scalar>(buffer.data(), buffer.rows() - (kernel - 1),
                                          kernel * channels, Eigen::OuterStride<>(channels));
}

// The flipped, transposed kernel wt (kernel * hidden x pose_dim) that turns the transposed
// convolution into an ordinary one, written into `wt`.
template <typename W1, typename Out>
void FlippedTransposedKernel(const W1& w1, int kernel, Out&& wt) {
  const Index hidden = w1.rows(), pose_dim = w1.cols() / kernel;
  for (int j = 0; j < kernel; ++j)
    wt.middleRows(j * hidden, hidden) = w1.middleCols((kernel - 1 - j) * pose_dim, pose_dim);
}

// The convolution's linear part: `out` (frames x hidden) = Windows(padded_x) w1^T.
template <typename Buffer, typename W1, typename Out>
void Convolve(const Buffer& padded_x, const W1& w1, int kernel, Out&& out) {
  out.noalias() = WindowsOf(padded_x, kernel) * w1.transpose();
}

// The transposed convolution: `out` (frames x pose_dim) = Windows(padded_v) wt, for wt from
// FlippedTransposedKernel.
template <typename Buffer, typename Wt, typename Out>
void ConvolveTransposed(const Buffer& padded_v, const Wt& wt, int kernel, Out&& out) {
  out.noalias() = WindowsOf(padded_v, kernel) * wt;
}

// The transposed convolution again, as products and shifted sums: with P = v w1 (block k of
// its columns = v times w1's k-th column block),
//   out[s] = sum_j P[s + j - r, block K-1-j]   over the rows s + j - r inside v.
// The same arithmetic as ConvolveTransposed without its im2col view of v, which Eigen packs
// at kernel times v's size (3840 columns for the default model), and without a flipped
// kernel: Decode (whole sequences) works this way. Output rows go `block` at a time, each
// block's products from its v rows plus r on either side, so `products` is (block + 2 r) x
// kernel * pose_dim scratch (2 MB for the default model at 512) whatever the length.
template <typename V, typename W1, typename Products, typename Out>
void ConvolveTransposedByShifts(const V& v, const W1& w1, int kernel, Index block, Products&& products, Out&& out) {
  const Index frames = v.rows(), pose_dim = w1.cols() / kernel, pad = kernel / 2;
  out.setZero();
  for (Index b0 = 0; b0 < frames; b0 += block) {
    const Index b1 = std::min(frames, b0 + block);
    const Index v0 = std::max<Index>(0, b0 - pad), v1 = std::min(frames, b1 + pad);
    auto p = products.topRows(v1 - v0);
    p.noalias() = v.middleRows(v0, v1 - v0) * w1;
    for (int j = 0; j < kernel; ++j) {
      const Index offset = j - pad;  // out row s reads v row s + offset
      const Index first = std::max(b0, v0 - offset), last = std::min(b1, v1 - offset);
      if (last > first)
        out.middleRows(first, last - first) +=
            p.block(first + offset - v0, (kernel - 1 - j) * pose_dim, last - first, pose_dim);
    }
  }
}

// m = relu(m + bias), the bias added to every row.
template <typename M, typename Bias>
void AddBiasRelu(M&& m, const Bias& bias) {
  using S = typename std::decay_t<M>::Scalar;
  m = (m.array().rowwise() + bias.transpose().array()).max(S(0)).matrix();
}

// h = relu(conv(x) + b1) into `h` (frames x hidden), from a padded frames x pose_dim buffer.
template <typename Weights, typename Buffer, typename Out>
void EncoderHidden(const Weights& w, const Buffer& padded_x, Out&& h) {
  Convolve(padded_x, w.w1, w.kernel, h);
  AddBiasRelu(h, w.b1);
}

// z = relu(h w2^T + b2) into `z` (frames x latent).
template <typename Weights, typename H, typename Out>
void EncoderLatent(const Weights& w, const H& h, Out&& z) {
  z.noalias() = h * w.w2.transpose();
  AddBiasRelu(z, w.b2);
}

// u = relu((z - b2) w2) into `u` (frames x hidden), as relu(z w2 - w2^T b2) so no
// frames x latent temporary is made.
template <typename Weights, typename Z, typename Out>
void DecoderHidden(const Weights& w, const Z& z, Out&& u) {
  using S = ScalarOf<Weights>;
  const Vector<S> shift = -(w.w2.transpose() * w.b2);
  u.noalias() = z * w.w2;
  AddBiasRelu(u, shift);
}

// Encode of autoencoder.h, for any scalar type.
template <typename Weights>
RowMatrix<ScalarOf<Weights>> Encode(const Weights& w, const RowMatrix<ScalarOf<Weights>>& x) {
  using S = ScalarOf<Weights>;
  CheckWeights(w, x.cols());
  const int pad = w.kernel / 2;
  Scratch<S>& scratch = Scratch<S>::ForThisThread();
  RowView<S> padded_x = scratch.Row(Scratch<S>::kPaddedInput, x.rows() + 2 * pad, x.cols());
  CopyPadded(x, pad, padded_x);
  RowView<S> h = scratch.Row(Scratch<S>::kHidden, x.rows(), w.w1.rows());
  EncoderHidden(w, padded_x, h);
  RowMatrix<S> z(x.rows(), w.w2.rows());
  EncoderLatent(w, h, z);
  return z;
}

// Decode of autoencoder.h, for any scalar type.
template <typename Weights>
RowMatrix<ScalarOf<Weights>> Decode(const Weights& w, const RowMatrix<ScalarOf<Weights>>& z) {
  using S = ScalarOf<Weights>;
  CheckWeights(w, PoseDim(w));
  if (z.cols() != w.w2.rows())
    throw std::invalid_argument("autoencoder: latents have " + std::to_string(z.cols()) +
                                " channels, the weights " + std::to_string(w.w2.rows()));
  const Index frames = z.rows(), hidden = w.w1.rows();
  Scratch<S>& scratch = Scratch<S>::ForThisThread();
  RowView<S> v = scratch.Row(Scratch<S>::kDecoderHidden, frames, hidden);
  DecoderHidden(w, z, v);
  v.rowwise() -= w.b1.transpose();
  constexpr Index kBlock = 512;
  const Index block = std::min(frames, kBlock);
  RowView<S> products = scratch.Row(Scratch<S>::kDecoderProducts, block + 2 * (w.kernel / 2), w.w1.cols());
  RowMatrix<S> y(frames, PoseDim(w));
  ConvolveTransposedByShifts(v, w.w1, w.kernel, block == 0 ? 1 : block, products, y);
  return y;
}

// A batch of sequences stacked into one buffer so every layer is one large GEMM:
//
//   [pad zeros][sequence 0][pad zeros][sequence 1] ... [sequence n-1][pad zeros]
//
// One pad between neighbours suffices: the window of a sequence's last frame ends, and that
// of the next sequence's first frame begins, inside it, so no window reads another sequence.
// Per-frame results have one row per window (buffer rows - 2 pad); result row m is centred on
// buffer row m + pad. Rows centred in a gap between sequences are junk and must be zeroed
// (ZeroGaps) wherever they could reach a real result. Empty sequences are left out.
class Stack {
 public:
  template <typename S>
  Stack(const std::vector<const RowMatrix<S>*>& batch, int pad) : pad_(pad) {
    Index row = 0;  // result row of the next sequence's first frame
    for (const RowMatrix<S>* x : batch) {
      if (x->rows() == 0) continue;
      first_rows_.push_back(row);
      frames_.push_back(x->rows());
      row += x->rows() + pad;
    }
    rows_ = first_rows_.empty() ? 0 : row - pad;
  }

  int size() const { return static_cast<int>(frames_.size()); }
  // Rows of a per-frame result; a padded buffer has rows() + 2 pad.
  Index rows() const { return rows_; }
  Index padded_rows() const { return rows_ + 2 * pad_; }
  // The result row of stacked sequence i's first frame (empty sequences are not counted).
  Index first_row(int i) const { return first_rows_[i]; }
  Index frames(int i) const { return frames_[i]; }

  // Writes the padded buffer of the stacked sequences into `buffer` (padded_rows() rows).
  template <typename S, typename Buffer>
  void Pack(const std::vector<const RowMatrix<S>*>& batch, Buffer&& buffer) const {
    buffer.setZero();
    int i = 0;
    for (const RowMatrix<S>* x : batch)
      if (x->rows() > 0) buffer.middleRows(pad_ + first_rows_[i++], x->rows()) = *x;
  }

  // Zeroes the junk rows between sequences of a per-frame result.
  template <typename M>
  void ZeroGaps(M&& m) const {
    for (int i = 0; i + 1 < size(); ++i) m.middleRows(first_rows_[i] + frames_[i], pad_).setZero();
  }

 private:
  int pad_;
  Index rows_ = 0;
  std::vector<Index> first_rows_;
  std::vector<Index> frames_;
};

template <typename Weights>
void ZeroGradient(const Weights& w, Weights* grad) {
  grad->w1.setZero(w.w1.rows(), w.w1.cols());
  grad->b1.setZero(w.b1.size());
  grad->w2.setZero(w.w2.rows(), w.w2.cols());
  grad->b2.setZero(w.b2.size());
  grad->kernel = w.kernel;
}

// The sum of squared reconstruction errors of one group of sequences, and the gradient of
// that sum divided by `count` (the whole batch's element count), written into *grad.
//
// Forward, on the stacked group (ZeroGaps keeps junk rows out of everything real):
//   h  = relu(Windows(X) w1^T + b1)       z = relu(h w2^T + b2)
//   u  = relu((z - b2) w2)                v = u - b1 (gaps zeroed)      y = Windows(V) wt
// Backward, with e = dLoss/dy = 2 (y - x) / count on real rows (zero in gaps and padding):
//   dv = Windows(E) w1^T (gaps zeroed)    db1 -= colsum(dv)             dw1 += v^T Windows(E)
//   ds3 = dv [u > 0]                      dw2 += (z - b2)^T ds3
//   dz = ds3 w2^T                         db2 -= colsum(dz)
//   ds2 = dz [z > 0]                      db2 += colsum(ds2)            dw2 += ds2^T h
//   ds1 = (ds2 w2) [h > 0]                db1 += colsum(ds1)            dw1 += ds1^T Windows(X)
// (dw1 += v^T Windows(E) is the decoder's use of w1: y[s,d] = sum v[t,h] w1[h, kP+d] over
// t + k - r = s, so dw1[h, kP+d] = sum_t v[t,h] e[t+k-r, d].) Every step is one Eigen
// expression or GEMM, which sums each output element in a fixed order for a given number of
// threads.
template <typename Weights>
double GroupLossAndGradient(const Weights& w,
                            const std::vector<const RowMatrix<ScalarOf<Weights>>*>& group,
                            Index count, Weights* grad) {
  using S = ScalarOf<Weights>;
  using Slot = typename Scratch<S>::Slot;
  ZeroGradient(w, grad);
  const int kernel = w.kernel, pad = kernel / 2;
  const Stack stack(group, pad);
  if (stack.size() == 0) return 0;
  const Index rows = stack.rows(), padded_rows = stack.padded_rows();
  const Index pose_dim = PoseDim(w), hidden = w.w1.rows(), latent = w.w2.rows();
  Scratch<S>& scratch = Scratch<S>::ForThisThread();
  auto take = [&](Slot slot, Index r, Index c) { return scratch.Row(slot, r, c); };

  // Forward.
  RowView<S> x = take(Scratch<S>::kPaddedInput, padded_rows, pose_dim);
  stack.Pack(group, x);
  RowView<S> h = take(Scratch<S>::kHidden, rows, hidden);
  EncoderHidden(w, x, h);
  RowView<S> z = take(Scratch<S>::kLatent, rows, latent);
  EncoderLatent(w, h, z);
  RowView<S> u = take(Scratch<S>::kDecoderHidden, rows, hidden);
  DecoderHidden(w, z, u);
  RowView<S> padded_v = take(Scratch<S>::kPaddedDecoderInput, padded_rows, hidden);
  padded_v.topRows(pad).setZero();
  padded_v.bottomRows(pad).setZero();
  auto v = padded_v.middleRows(pad, rows);
  v = u.rowwise() - w.b1.transpose();
  stack.ZeroGaps(v);
  RowView<S> wt = take(Scratch<S>::kFlippedKernel, kernel * hidden, pose_dim);
  FlippedTransposedKernel(w.w1, kernel, wt);
  ColView<S> y = scratch.Col(Scratch<S>::kOutput, rows, pose_dim);
  ConvolveTransposed(padded_v, wt, kernel, y);

  // The squared errors, and the loss's gradient e with respect to y in a padded buffer.
  RowView<S> padded_e = take(Scratch<S>::kPaddedError, padded_rows, pose_dim);
  padded_e.setZero();
  double sum_squares = 0;
  for (int i = 0; i < stack.size(); ++i) {
    const Index first = stack.first_row(i), frames = stack.frames(i);
    auto e = padded_e.middleRows(pad + first, frames);
    e = y.middleRows(first, frames) - x.middleRows(pad + first, frames);
    sum_squares += static_cast<double>(e.squaredNorm());
    e *= S(2) / static_cast<S>(count);
  }

  // Backward through the transposed convolution: the decoder's use of w1 and b1.
  RowView<S> d_hidden = take(Scratch<S>::kHiddenGradient, rows, hidden);
  Convolve(padded_e, w.w1, kernel, d_hidden);
  stack.ZeroGaps(d_hidden);
  grad->b1 -= d_hidden.colwise().sum().transpose();
  grad->w1.noalias() += v.transpose() * WindowsOf(padded_e, kernel);

  // Through the decoder's kernel-1 layer: dw2 += (z - b2)^T ds3 = z^T ds3 - b2 colsum(ds3).
  d_hidden = (u.array() > 0).select(d_hidden, S(0));
  grad->w2.noalias() += z.transpose() * d_hidden;
  grad->w2.noalias() -= w.b2 * d_hidden.colwise().sum();
  RowView<S> d_latent = take(Scratch<S>::kLatentGradient, rows, latent);
  d_latent.noalias() = d_hidden * w.w2.transpose();
  grad->b2 -= d_latent.colwise().sum().transpose();

  // Through the encoder's kernel-1 layer.
  d_latent = (z.array() > 0).select(d_latent, S(0));
  grad->b2 += d_latent.colwise().sum().transpose();
  grad->w2.noalias() += d_latent.transpose() * h;

  // Through the encoder's convolution.
  d_hidden.noalias() = d_latent * w.w2;
  d_hidden = (h.array() > 0).select(d_hidden, S(0));
  grad->b1 += d_hidden.colwise().sum().transpose();
  grad->w1.noalias() += d_hidden.transpose() * WindowsOf(x, kernel);
  return sum_squares;
}

// The non-empty sequences of `batch` cut into at most `parts` runs of consecutive sequences
// with about equal frame counts: a sequence goes to the part its middle frame falls in.
template <typename S>
std::vector<std::vector<const RowMatrix<S>*>> SplitBatch(
    const std::vector<const RowMatrix<S>*>& batch, int parts) {
  double total = 0;
  for (const RowMatrix<S>* x : batch) total += static_cast<double>(x->rows());
  std::vector<std::vector<const RowMatrix<S>*>> runs;
  double before = 0;
  int current = -1;
  for (const RowMatrix<S>* x : batch) {
    if (x->rows() == 0) continue;
    const double middle = before + 0.5 * static_cast<double>(x->rows());
    const int part = std::min(parts - 1, static_cast<int>(middle * parts / total));
    if (part != current) runs.emplace_back();
    current = part;
    runs.back().push_back(x);
    before += static_cast<double>(x->rows());
  }
  return runs;
}

// ReconstructionLossAndGradient of autoencoder.h, for any scalar type.
//
// Sequences are independent until their gradients are summed, so with n = Eigen::nbThreads()
// the batch is cut into n runs, each run's whole pass is one thread's work (Eigen runs
// single-threaded inside a parallel region), and the runs' gradients are added in run order.
// That is one fork and join per call, where Eigen's GEMM threading synchronises inside every
// product and busy-waits for a descheduled partner on a shared machine (a training step took
// 8 s instead of 0.1 s here). A lone run, as with one thread or one sequence, is left to
// Eigen's threading. Either way the same inputs and thread count give the same bits.
template <typename Weights>
ScalarOf<Weights> LossAndGradient(const Weights& w,
                                  const std::vector<const RowMatrix<ScalarOf<Weights>>*>& batch,
                                  Weights* grad) {
  using S = ScalarOf<Weights>;
  if (grad == nullptr) throw std::invalid_argument("autoencoder: null gradient");
  Index frames = 0;
  for (const RowMatrix<S>* x : batch) {
    if (x == nullptr) throw std::invalid_argument("autoencoder: null sequence in batch");
    CheckWeights(w, x->cols());
    frames += x->rows();
  }
  const std::vector<std::vector<const RowMatrix<S>*>> runs = SplitBatch(batch, Eigen::nbThreads());
  if (runs.empty()) {
    ZeroGradient(w, grad);
    return S(0);
  }
  const Index count = frames * PoseDim(w);
  if (runs.size() == 1) return static_cast<S>(GroupLossAndGradient(w, runs[0], count, grad) / count);

  // The other runs' gradients, in storage the calling thread keeps for reuse; reached through
  // a pointer, as the thread_local's name inside the parallel region would be each worker's own.
  thread_local std::vector<Weights> kept;
  kept.resize(runs.size() - 1);
  Weights* const others = kept.data();
  std::vector<double> sums(runs.size());
  const int n = static_cast<int>(runs.size());
#pragma omp parallel for num_threads(n) schedule(static, 1)
  for (int i = 0; i < n; ++i)
    sums[i] = GroupLossAndGradient(w, runs[i], count, i == 0 ? grad : &others[i - 1]);
  double sum_squares = sums[0];
  for (int i = 1; i < n; ++i) {
    sum_squares += sums[i];
    grad->w1 += others[i - 1].w1;
    grad->b1 += others[i - 1].b1;
    grad->w2 += others[i - 1].w2;
    grad->b2 += others[i - 1].b2;
  }
  return static_cast<S>(sum_squares / static_cast<double>(count));
}

}  // namespace motionstyle::autoencoder_internal
