// The row product's kernel (row_product.h), written once and compiled once per instruction set:
// row_product.cc includes it inside a namespace that defines `Lanes` (one SIMD register of
// floats and its operations) and, for the instruction sets chosen at run time, under a
// `#pragma GCC target`. Not a header: it has no guard on purpose.

// Rows [i, i + R) by columns [j, j + C registers) of out: R x C accumulators held in registers
// over the whole k loop, each b row loaded once for the R rows.
template <int R, int C>
void Block(const float* a, Index lda, Index k, const float* b, Index ldb, float* out, Index ldo) {
  Lanes::V acc[R][C];
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) acc[r][c] = Lanes::Zero();
  for (Index p = 0; p < k; ++p) {
    Lanes::V bv[C];
    for (int c = 0; c < C; ++c) bv[c] = Lanes::Load(b + p * ldb + c * Lanes::kWidth);
    for (int r = 0; r < R; ++r) {
      const Lanes::V av = Lanes::Broadcast(a + r * lda + p);
      for (int c = 0; c < C; ++c) acc[r][c] = Lanes::MultiplyAdd(av, bv[c], acc[r][c]);
    }
  }
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) Lanes::Store(out + r * ldo + c * Lanes::kWidth, acc[r][c]);
}

// The rows [i, i + R) for every column, the last column block narrower where the padded width
// is not a multiple of the full block.
template <int R>
void RowsBlock(const float* a, Index lda, Index k, const PreparedWeights& b, float* out, Index ldo) {
  constexpr int kFull = Lanes::kVectors * Lanes::kWidth;
  const Index n = b.padded_cols();
  Index j = 0;
  for (; j + kFull <= n; j += kFull) Block<R, Lanes::kVectors>(a, lda, k, b.data() + j, n, out + j, ldo);
  for (; j < n; j += Lanes::kWidth) Block<R, 1>(a, lda, k, b.data() + j, n, out + j, ldo);
}

// RowProduct for this instruction set, its arguments checked.
void Product(const float* a, Index lda, Index m, const PreparedWeights& b, float* out, Index ldo) {
  const Index k = b.rows();
  Index i = 0;
  for (; i + Lanes::kRows <= m; i += Lanes::kRows) RowsBlock<Lanes::kRows>(a + i * lda, lda, k, b, out + i * ldo, ldo);
  switch (m - i) {
    case 3: RowsBlock<3>(a + i * lda, lda, k, b, out + i * ldo, ldo); break;
    case 2: RowsBlock<2>(a + i * lda, lda, k, b, out + i * ldo, ldo); break;
    case 1: RowsBlock<1>(a + i * lda, lda, k, b, out + i * ldo, ldo); break;
    default: break;
  }
}
