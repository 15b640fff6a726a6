// Products of a few rows with a fixed weight matrix, for the stream's windows: out = a b, where
// b (k x n) is prepared once and a has a handful of rows (the frames one message made ready).
//
// Why not Eigen's GEMM: for a product of 1-8 rows with a 1 MB weight matrix, Eigen repacks
// the whole weight matrix on every call, which cost as much as the arithmetic (bench/RESULTS.md,
// "Capacity"). Here b is laid out once, row-major with its columns padded to a multiple of 16,
// and each call streams it through registers.
//
// The contract that matters beyond speed: every output element is computed by the same
// sequence of operations whatever the number of rows and the row's position among them:
// acc = 0, then acc = fma(a[i, p], b[p, j], acc) for p = 0 .. k - 1 (AVX-512 and AVX2 + FMA,
// bit-identical to each other; a multiply then an add on SSE2 and plain C++). So a row's
// result is bit-identical whether it is computed alone, among a message's frames or stacked
// with other streams' rows. The widest of those the CPU has is chosen at run time
// (InstructionSet).
#pragma once

#include <cstdlib>
#include <memory>
#include <new>

#include <Eigen/Core>

namespace motionstyle::row_product {

// b (k x n), laid out for RowProduct: row-major, each row padded with zeros to a multiple of
// 16 floats, 64-byte aligned (whatever the build's own alignment). Movable, not copyable.
class PreparedWeights {
 public:
  PreparedWeights() = default;
  // `b` is any k x n float matrix expression.
  template <typename B>
  explicit PreparedWeights(const Eigen::MatrixBase<B>& b)
      : k_(b.rows()), n_(b.cols()), padded_n_((b.cols() + 15) / 16 * 16), values_(Allocate(k_ * padded_n_)) {
    for (Eigen::Index p = 0; p < k_; ++p)
      for (Eigen::Index j = 0; j < padded_n_; ++j) values_[p * padded_n_ + j] = j < n_ ? b(p, j) : 0.0f;
  }

  Eigen::Index rows() const { return k_; }
  Eigen::Index cols() const { return n_; }
  // Row stride of the laid-out matrix: cols() rounded up to a multiple of 16.
  Eigen::Index padded_cols() const { return padded_n_; }
  const float* data() const { return values_.get(); }
  std::size_t bytes() const { return static_cast<std::size_t>(k_ * padded_n_) * sizeof(float); }

 private:
  struct Free {
    void operator()(float* p) const { std::free(p); }
  };
  static std::unique_ptr<float[], Free> Allocate(Eigen::Index count) {
    const std::size_t bytes = (static_cast<std::size_t>(count) * sizeof(float) + 63) / 64 * 64;
    float* p = static_cast<float*>(std::aligned_alloc(64, bytes == 0 ? 64 : bytes));
    if (p == nullptr) throw std::bad_alloc();
    return std::unique_ptr<float[], Free>(p);
  }

  Eigen::Index k_ = 0, n_ = 0, padded_n_ = 0;
  std::unique_ptr<float[], Free> values_;
};

// out (m x b.padded_cols(), row stride ldo >= b.padded_cols()) = a (m x b.rows(), row stride
// lda) times b; the padding columns of out come out zero. Rows of a may overlap (lda smaller
// than a row: the im2col view of a convolution's windows); a and out must not.
void RowProduct(const float* a, Eigen::Index lda, Eigen::Index m, const PreparedWeights& b, float* out,
                Eigen::Index ldo);

// The instruction set RowProduct runs on here ("avx512f", "avx2+fma" or "baseline": SSE2 on
// x86-64), chosen once per process from the CPU where the compiler allows (GCC on x86-64),
// from the build's target otherwise.
const char* InstructionSet();

}  // namespace motionstyle::row_product
