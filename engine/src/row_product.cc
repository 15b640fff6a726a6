#include "row_product.h"

#include <algorithm>
#include <stdexcept>

#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__)) || defined(__SSE2__)
#include <immintrin.h>
#endif

namespace motionstyle::row_product {
namespace {

using Eigen::Index;

// One SIMD register of floats and the four operations the kernel needs. Each instruction set
// gets the widest register it has; FMA where it exists, multiply then add where it does not
// (the same for every element of a given build, which is what the contract asks).
#if defined(__AVX512F__)
struct Lanes {
  using V = __m512;
  static constexpr int kWidth = 16, kRows = 4, kVectors = 4;  // 16 accumulators of 32 registers
  static V Zero() { return _mm512_setzero_ps(); }
  static V Load(const float* p) { return _mm512_load_ps(p); }
  static V Broadcast(const float* p) { return _mm512_set1_ps(*p); }
  static V MultiplyAdd(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  static void Store(float* p, V v) { _mm512_storeu_ps(p, v); }
};
#elif defined(__AVX2__) && defined(__FMA__)
struct Lanes {
  using V = __m256;
  static constexpr int kWidth = 8, kRows = 4, kVectors = 2;  // 8 accumulators of 16 registers
  static V Zero() { return _mm256_setzero_ps(); }
  static V Load(const float* p) { return _mm256_load_ps(p); }
  static V Broadcast(const float* p) { return _mm256_broadcast_ss(p); }
  static V MultiplyAdd(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  static void Store(float* p, V v) { _mm256_storeu_ps(p, v); }
};
#elif defined(__SSE2__)
struct Lanes {
  using V = __m128;
  static constexpr int kWidth = 4, kRows = 4, kVectors = 2;
  static V Zero() { return _mm_setzero_ps(); }
  static V Load(const float* p) { return _mm_load_ps(p); }
  static V Broadcast(const float* p) { return _mm_set1_ps(*p); }
  static V MultiplyAdd(V a, V b, V c) { return _mm_add_ps(_mm_mul_ps(a, b), c); }
  static void Store(float* p, V v) { _mm_storeu_ps(p, v); }
};
#else
struct Lanes {
  using V = float;
  static constexpr int kWidth = 1, kRows = 4, kVectors = 4;
  static V Zero() { return 0.0f; }
  static V Load(const float* p) { return *p; }
  static V Broadcast(const float* p) { return *p; }
  static V MultiplyAdd(V a, V b, V c) { return a * b + c; }
  static void Store(float* p, V v) { *p = v; }
};
#endif

static_assert(16 % Lanes::kWidth == 0, "padded columns must hold whole registers");

// Rows [i, i + R) by columns [j, j + C registers) of out: R x C accumulators held in registers
// over the whole k loop, each b row loaded once for the R rows.
template <int R, int C>
void Block(const float* a, Index lda, Index k, const float* b, Index ldb, float* out, Index ldo) {
  typename Lanes::V acc[R][C];
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) acc[r][c] = Lanes::Zero();
  for (Index p = 0; p < k; ++p) {
    typename Lanes::V bv[C];
    for (int c = 0; c < C; ++c) bv[c] = Lanes::Load(b + p * ldb + c * Lanes::kWidth);
    for (int r = 0; r < R; ++r) {
      const typename Lanes::V av = Lanes::Broadcast(a + r * lda + p);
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

}  // namespace

void RowProduct(const float* a, Index lda, Index m, const PreparedWeights& b, float* out, Index ldo) {
  if (ldo < b.padded_cols()) throw std::invalid_argument("row_product: the output's row stride is smaller than its row");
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

}  // namespace motionstyle::row_product
