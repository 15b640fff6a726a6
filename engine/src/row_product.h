// Products of a few rows with a fixed weight matrix, for the stream's windows: out = a b, where
// b (k x n) is prepared once and a has a handful of rows (the frames one message made ready).
//
// Why not Eigen's GEMM: for a product of 1-8 rows with a 1 MB weight matrix, Eigen repacks
// the whole weight matrix on every call, which cost as much as the arithmetic (bench/RESULTS.md,
// "Capacity"). Here b is laid out once, row-major with its columns padded to a multiple of 16,
// and each call streams it through registers.
//
// The contract that matters beyond speed: every output element is computed by the same
// sequence of operations whatever the number of rows, the row's position among them and the
// instruction set: acc = 0, then acc = fma(a[i, p], b[p, j], acc) for p = 0 .. k - 1. So a
// row's result is bit-identical whether it is computed alone, among a message's frames or
// stacked with other streams' rows, and on AVX-512, AVX2 or plain C++.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace motionstyle::row_product {

// b (k x n), laid out for RowProduct.
class PreparedWeights {
 public:
  PreparedWeights() = default;
  // `b` is any k x n float matrix expression; n > 0.
  template <typename B>
  explicit PreparedWeights(const Eigen::MatrixBase<B>& b)
      : k_(b.rows()), n_(b.cols()), padded_n_((b.cols() + 15) / 16 * 16), values_(k_ * padded_n_, 0.0f) {
    for (Eigen::Index p = 0; p < k_; ++p)
      for (Eigen::Index j = 0; j < n_; ++j) values_[p * padded_n_ + j] = b(p, j);
  }

  Eigen::Index rows() const { return k_; }
  Eigen::Index cols() const { return n_; }
  // Row stride of the laid-out matrix: cols() rounded up to a multiple of 16.
  Eigen::Index padded_cols() const { return padded_n_; }
  const float* data() const { return values_.data(); }
  std::size_t bytes() const { return values_.size() * sizeof(float); }

 private:
  Eigen::Index k_ = 0, n_ = 0, padded_n_ = 0;
  std::vector<float, Eigen::aligned_allocator<float>> values_;
};

// out (m x b.padded_cols(), row stride ldo >= b.padded_cols()) = a (m x b.rows(), row stride
// lda) times b; the padding columns of out come out zero. Rows of a may overlap (lda smaller
// than a row: the im2col view of a convolution's windows); a and out must not.
void RowProduct(const float* a, Eigen::Index lda, Eigen::Index m, const PreparedWeights& b, float* out,
                Eigen::Index ldo);

}  // namespace motionstyle::row_product
