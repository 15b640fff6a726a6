#include "row_product.h"

#include <stdexcept>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

// With GCC on x86-64 the kernel is compiled for AVX-512 and for AVX2 + FMA as well as for the
// build's own target, and the widest the CPU has is chosen once at run time: a portable build
// (MOTIONSTYLE_NATIVE=OFF, the Docker image) would otherwise run the stream's products on
// SSE2. Other compilers (clang, for the fuzz targets) take the build's target alone.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define MOTIONSTYLE_ROW_PRODUCT_DISPATCH 1
#endif

namespace motionstyle::row_product {
namespace {

using Eigen::Index;

// One SIMD register of floats and the four operations the kernel needs, per instruction set:
// FMA where it has it, multiply then add where it does not (the same for every element on a
// given path, which is what the contract asks). The AVX ones are compiled for their target
// when the CPU is chosen at run time, and only where the build targets them otherwise.
#if defined(MOTIONSTYLE_ROW_PRODUCT_DISPATCH)
#define MOTIONSTYLE_HAVE_AVX512 1
#define MOTIONSTYLE_HAVE_AVX2 1
#else
#if defined(__AVX512F__)
#define MOTIONSTYLE_HAVE_AVX512 1
#elif defined(__AVX2__) && defined(__FMA__)
#define MOTIONSTYLE_HAVE_AVX2 1
#endif
#endif

#if defined(MOTIONSTYLE_HAVE_AVX512)
#if defined(MOTIONSTYLE_ROW_PRODUCT_DISPATCH)
#pragma GCC push_options
#pragma GCC target("avx512f")
#endif
namespace avx512 {
struct Lanes {
  using V = __m512;
  static constexpr int kWidth = 16, kRows = 4, kVectors = 4;  // 16 accumulators of 32 registers
  static V Zero() { return _mm512_setzero_ps(); }
  static V Load(const float* p) { return _mm512_load_ps(p); }
  static V Broadcast(const float* p) { return _mm512_set1_ps(*p); }
  static V MultiplyAdd(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  static void Store(float* p, V v) { _mm512_storeu_ps(p, v); }
};
#include "row_product_kernel.inc"
}  // namespace avx512
#if defined(MOTIONSTYLE_ROW_PRODUCT_DISPATCH)
#pragma GCC pop_options
#endif
#endif

#if defined(MOTIONSTYLE_HAVE_AVX2)
#if defined(MOTIONSTYLE_ROW_PRODUCT_DISPATCH)
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif
namespace avx2 {
struct Lanes {
  using V = __m256;
  static constexpr int kWidth = 8, kRows = 4, kVectors = 2;  // 8 accumulators of 16 registers
  static V Zero() { return _mm256_setzero_ps(); }
  static V Load(const float* p) { return _mm256_load_ps(p); }
  static V Broadcast(const float* p) { return _mm256_broadcast_ss(p); }
  static V MultiplyAdd(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  static void Store(float* p, V v) { _mm256_storeu_ps(p, v); }
};
#include "row_product_kernel.inc"
}  // namespace avx2
#if defined(MOTIONSTYLE_ROW_PRODUCT_DISPATCH)
#pragma GCC pop_options
#endif
#endif

// What every x86-64 has (SSE2), or plain C++ elsewhere.
namespace baseline {
#if defined(__SSE2__)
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
#include "row_product_kernel.inc"
}  // namespace baseline

using Kernel = void (*)(const float*, Index, Index, const PreparedWeights&, float*, Index);

struct Choice {
  Kernel kernel;
  const char* name;
};

Choice Choose() {
#if defined(MOTIONSTYLE_ROW_PRODUCT_DISPATCH)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) return {&avx512::Product, "avx512f"};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return {&avx2::Product, "avx2+fma"};
#elif defined(MOTIONSTYLE_HAVE_AVX512)
  return {&avx512::Product, "avx512f"};
#elif defined(MOTIONSTYLE_HAVE_AVX2)
  return {&avx2::Product, "avx2+fma"};
#endif
  return {&baseline::Product, "baseline"};
}

const Choice& Chosen() {
  static const Choice choice = Choose();
  return choice;
}

}  // namespace

void RowProduct(const float* a, Index lda, Index m, const PreparedWeights& b, float* out, Index ldo) {
  if (ldo < b.padded_cols()) throw std::invalid_argument("row_product: the output's row stride is smaller than its row");
  Chosen().kernel(a, lda, m, b, out, ldo);
}

const char* InstructionSet() { return Chosen().name; }

}  // namespace motionstyle::row_product
