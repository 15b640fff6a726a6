// The tied-weight 1-D convolutional autoencoder of METHOD.md, on normalised features.
//
//   encoder: h = relu(conv_K(x; W1) + b1)          pose_dim -> hidden, kernel K, same padding
//            z = relu(h W2^T + b2)                 hidden -> latent, kernel 1
//   decoder: u = relu((z - b2) W2)                 the kernel-1 layer transposed
//            y = conv_K^T(u - b1; W1)              the kernel-K layer transposed
//
// Sequences are row-major frames x channels matrices; frames outside a sequence are zero
// (same padding), so each sequence is processed as if alone.
//
// Encode, Decode and the loss throw std::invalid_argument when the tensors, the kernel and
// the inputs' widths disagree. They run Eigen's GEMMs on Eigen::nbThreads() threads (by default
// OpenMP's count), and each calling thread keeps its scratch buffers from call to call.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include <Eigen/Core>

namespace motionstyle {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct AutoencoderShape {
  int pose_dim = 0;
  int hidden = 256;
  int latent = 32;
  int kernel = 15;  // odd
};

// The four tensors. w1 column k * pose_dim + d is the weight of input channel d at tap k,
// where tap k reads frame t + k - kernel / 2.
struct AutoencoderWeights {
  RowMatrixXf w1;        // hidden x (kernel * pose_dim)
  Eigen::VectorXf b1;    // hidden
  RowMatrixXf w2;        // latent x hidden
  Eigen::VectorXf b2;    // latent
  int kernel = 15;       // taps of the first convolution (w1's columns alone cannot tell)

  // Zero tensors of the sizes `shape` asks for (std::invalid_argument unless every size is
  // positive and the kernel odd).
  static AutoencoderWeights Zeros(const AutoencoderShape& shape);
  // He initialisation: w1 and w2 normal with standard deviation sqrt(2 / fan_in) (fan_in is
  // kernel * pose_dim and hidden), zero biases. Deterministic for `seed`, and independent of
  // the standard library (std::normal_distribution's algorithm is not).
  static AutoencoderWeights Random(const AutoencoderShape& shape, unsigned long long seed);
  AutoencoderShape shape() const;
};

// Encodes a sequence (frames x pose_dim, normalised) to latents (frames x latent).
RowMatrixXf Encode(const AutoencoderWeights& w, const RowMatrixXf& x);

// The mean over frames 0, stride, 2 stride, ... of Encode(w, x): the same windows, a
// stride-th of the work. For stride > 1 an estimate of the sequence's mean latent, for
// callers that need only that (the converter's symmetric mean).
Eigen::RowVectorXf MeanLatent(const AutoencoderWeights& w, const RowMatrixXf& x, int stride);

// The weights laid out once for the windowed forms below, which a stream calls for the few
// frames each message makes ready (about 2 MB for the default model; immutable, so one is
// shared by every stream of a model). Eigen's GEMM would repack the whole weight matrix on
// every such call.
//
// Every row these forms compute is bit-identical whatever the other rows of the call, how many
// there are and where the row sits among them: each output element is one fixed sequence of
// multiply-adds (engine/src/row_product.h). So a stream's result does not depend on how its
// frames were grouped into messages, nor on rows of other streams computed with it. They agree
// with Encode and Decode (Eigen's GEMM, another summation order) to float rounding.
class WindowKernels {
 public:
  // Throws std::invalid_argument as Encode does for weights that do not fit together.
  explicit WindowKernels(const AutoencoderWeights& w);
  ~WindowKernels();
  WindowKernels(const WindowKernels&) = delete;
  WindowKernels& operator=(const WindowKernels&) = delete;

  int pose_dim() const;
  int hidden() const;
  int latent() const;
  int kernel() const;
  std::size_t bytes() const;
  // The instruction set the windows' products run on in this process: "avx512f", "avx2+fma"
  // or "baseline" (SSE2 on x86-64), the widest the CPU has where the build allows choosing.
  static const char* InstructionSet();

  struct Prepared;  // private to the engine (autoencoder.cc)
  const Prepared& prepared() const { return *prepared_; }

 private:
  std::unique_ptr<const Prepared> prepared_;
};

// Rows first, first + stride, ... (count of them) of Encode(w, x), computed from their own
// windows only (rows outside x count as zero, as in Encode): what a stream needs as frames
// arrive.
RowMatrixXf EncodeWindow(const WindowKernels& k, const RowMatrixXf& x, int first, int count, int stride = 1);

// The decoder's per-frame first step, v = relu((z - b2) W2) - b1 for each row of z (rows x
// hidden): a row depends on its own latent only, so a stream computes it once per frame.
RowMatrixXf DecoderHiddenRows(const WindowKernels& k, const RowMatrixXf& z);

// Rows [first, first + count) of Decode(w, z), from their own windows of v = DecoderHiddenRows
// of z (rows outside v count as zero, as in Decode).
RowMatrixXf DecodeWindowFromHidden(const WindowKernels& k, const RowMatrixXf& v, int first, int count);

// Rows [first, first + count) of Decode(w, z) from their own windows of z: DecodeWindowFromHidden
// over DecoderHiddenRows of the latents those windows reach.
RowMatrixXf DecodeWindow(const WindowKernels& k, const RowMatrixXf& z, int first, int count);

// Decodes latents (frames x latent) to normalised features (frames x pose_dim).
RowMatrixXf Decode(const AutoencoderWeights& w, const RowMatrixXf& z);

// Mean squared reconstruction error of Decode(Encode(x)) against x over every frame and
// channel of every sequence in `batch` (sequences may differ in length), and its gradient
// with respect to every weight (tied weights get the sum of both uses), added into *grad
// after it is resized to w's shapes and zeroed. Deterministic: the same inputs give
// bit-identical results for a given number of threads.
float ReconstructionLossAndGradient(const AutoencoderWeights& w,
                                    const std::vector<const RowMatrixXf*>& batch,
                                    AutoencoderWeights* grad);

}  // namespace motionstyle
