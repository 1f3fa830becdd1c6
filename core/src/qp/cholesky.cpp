// The AVX2 Cholesky kernel of detail/cholesky.hpp.
//
// Left-looking by block columns four wide. For the block column [j0, j0+4):
//   1. A[j0:n, j0:j0+4] -= L[j0:n, 0:j0] L[j0:j0+4, 0:j0]ᵀ, in tiles of
//      eight rows by four columns (eight accumulators: enough independent
//      fused multiply-adds to cover their latency, a load of L's column
//      shared by four columns), the rows past a multiple of four with
//      masked loads and stores, the diagonal tile storing only i >= j;
//   2. the 4 × 4 diagonal block factorised column by column, each column
//      below it scaled by its reciprocal pivot.
// Step 1 does all but O(n²) of the n³/6 multiply-adds.
#include "gpmpc/core/qp/detail/cholesky.hpp"

#include <cmath>
#include <cstddef>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define GPMPC_HAVE_VECTOR_CHOLESKY 1
#include <immintrin.h>
#else
#define GPMPC_HAVE_VECTOR_CHOLESKY 0
#endif

namespace gpmpc::core::qp_detail {

#if GPMPC_HAVE_VECTOR_CHOLESKY

namespace {

using Index = std::ptrdiff_t;

// Lanes [0, count) set: the rows of a tile that exist.
[[gnu::target("avx2,fma")]] __m256i row_mask(int count) noexcept {
  const __m256i lanes = _mm256_set_epi64x(3, 2, 1, 0);
  return _mm256_cmpgt_epi64(_mm256_set1_epi64x(count), lanes);
}

// Rows [i0, i0+8) of the block column j0, all eight present.
[[gnu::target("avx2,fma")]] void update_tile8(double* a, Index lda, Index i0, Index j0) noexcept {
  __m256d s00 = _mm256_setzero_pd(), s01 = _mm256_setzero_pd(), s02 = _mm256_setzero_pd(), s03 = _mm256_setzero_pd();
  __m256d s10 = _mm256_setzero_pd(), s11 = _mm256_setzero_pd(), s12 = _mm256_setzero_pd(), s13 = _mm256_setzero_pd();
  for (Index k = 0; k < j0; ++k) {
    const double* column = a + k * lda;
    const __m256d x0 = _mm256_loadu_pd(column + i0);
    const __m256d x1 = _mm256_loadu_pd(column + i0 + 4);
    __m256d b = _mm256_broadcast_sd(column + j0);
    s00 = _mm256_fmadd_pd(x0, b, s00);
    s10 = _mm256_fmadd_pd(x1, b, s10);
    b = _mm256_broadcast_sd(column + j0 + 1);
    s01 = _mm256_fmadd_pd(x0, b, s01);
    s11 = _mm256_fmadd_pd(x1, b, s11);
    b = _mm256_broadcast_sd(column + j0 + 2);
    s02 = _mm256_fmadd_pd(x0, b, s02);
    s12 = _mm256_fmadd_pd(x1, b, s12);
    b = _mm256_broadcast_sd(column + j0 + 3);
    s03 = _mm256_fmadd_pd(x0, b, s03);
    s13 = _mm256_fmadd_pd(x1, b, s13);
  }
  const __m256d upper[4] = {s00, s01, s02, s03};
  const __m256d lower[4] = {s10, s11, s12, s13};
  for (Index c = 0; c < 4; ++c) {
    double* to = a + (j0 + c) * lda + i0;
    _mm256_storeu_pd(to, _mm256_sub_pd(_mm256_loadu_pd(to), upper[c]));
    _mm256_storeu_pd(to + 4, _mm256_sub_pd(_mm256_loadu_pd(to + 4), lower[c]));
  }
}

// Rows [i0, i0+4) of the block column j0, of which `rows` exist, and of its
// first `width` columns. Column c is stored from row j0 + c on when the tile
// is the diagonal one (the strict upper triangle is not written).
[[gnu::target("avx2,fma")]] void update_tile4(double* a, Index lda, Index i0, Index j0, int rows, int width,
                                              bool diagonal) noexcept {
  const __m256i present = row_mask(rows);
  __m256d s0 = _mm256_setzero_pd(), s1 = _mm256_setzero_pd(), s2 = _mm256_setzero_pd(), s3 = _mm256_setzero_pd();
  for (Index k = 0; k < j0; ++k) {
    const double* column = a + k * lda;
    const __m256d x = _mm256_maskload_pd(column + i0, present);
    s0 = _mm256_fmadd_pd(x, _mm256_broadcast_sd(column + j0), s0);
    if (width > 1) s1 = _mm256_fmadd_pd(x, _mm256_broadcast_sd(column + j0 + 1), s1);
    if (width > 2) s2 = _mm256_fmadd_pd(x, _mm256_broadcast_sd(column + j0 + 2), s2);
    if (width > 3) s3 = _mm256_fmadd_pd(x, _mm256_broadcast_sd(column + j0 + 3), s3);
  }
  const __m256d sums[4] = {s0, s1, s2, s3};
  for (int c = 0; c < width; ++c) {
    // On the diagonal tile column c starts at its own row: lanes >= c.
    const __m256i mask = diagonal ? _mm256_andnot_si256(row_mask(c), present) : present;
    double* to = a + (j0 + c) * lda + i0;
    _mm256_maskstore_pd(to, mask, _mm256_sub_pd(_mm256_maskload_pd(to, mask), sums[c]));
  }
}

// Step 2: the diagonal block of columns [j0, j0+width) and the rows below.
[[gnu::target("avx2,fma")]] int factor_block_column(double* a, Index lda, Index n, Index j0, int width) noexcept {
  for (Index j = j0; j < j0 + width; ++j) {
    double* column = a + j * lda;
    for (Index k = j0; k < j; ++k) {
      const double* left = a + k * lda;
      const double factor = left[j];
      for (Index i = j; i < n; ++i) column[i] -= factor * left[i];
    }
    const double pivot = column[j];
    if (!(pivot > 0.0) || !std::isfinite(pivot)) return static_cast<int>(j);
    const double diagonal = std::sqrt(pivot);
    column[j] = diagonal;
    const double inverse = 1.0 / diagonal;
    for (Index i = j + 1; i < n; ++i) column[i] *= inverse;
  }
  return -1;
}

[[gnu::target("avx2,fma")]] int factor_avx2(double* a, int n_in, int lda_in) noexcept {
  const Index n = n_in;
  const Index lda = lda_in;
  for (Index j0 = 0; j0 < n; j0 += 4) {
    const int width = static_cast<int>(n - j0 < 4 ? n - j0 : 4);
    if (j0 > 0) {
      update_tile4(a, lda, j0, j0, width, width, true);
      Index i0 = j0 + 4;
      if (width == 4) {
        for (; i0 + 8 <= n; i0 += 8) update_tile8(a, lda, i0, j0);
      }
      for (; i0 < n; i0 += 4) update_tile4(a, lda, i0, j0, static_cast<int>(n - i0 < 4 ? n - i0 : 4), width, false);
    }
    const int failed = factor_block_column(a, lda, n, j0, width);
    if (failed >= 0) return failed;
  }
  return n_in;
}

}  // namespace

bool vector_cholesky_available() noexcept {
  static const bool available = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return available;
}

int cholesky_lower_in_place(double* a, int n, int lda) noexcept { return factor_avx2(a, n, lda); }

#else

bool vector_cholesky_available() noexcept { return false; }

int cholesky_lower_in_place(double*, int, int) noexcept { return 0; }

#endif

}  // namespace gpmpc::core::qp_detail
