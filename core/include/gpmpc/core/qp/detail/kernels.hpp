// Kernels of the QP solver: triangular solves with its Cholesky factor L
// (column-major, lower), dot products with a subset of the rows of A, the
// removal of a column from an upper triangle, and the prefetching of a
// matrix's coefficients.
//
// The solver does one or two triangular solves per iteration at
// n = 40..180, where a column-by-column solve is bound by its dependency
// chain (each unknown waits for the one before, through a division) rather
// than by arithmetic. These take four unknowns per block, so the chain is
// paid once per block, multiply by the reciprocal diagonal instead of
// dividing, and vectorise the rest of each block (timings against Eigen's
// solveInPlace in README.md).
#pragma once

#include <algorithm>

#include <Eigen/Core>
#include <Eigen/Jacobi>

namespace gpmpc::core::qp_detail {

// sums[k] = v_k[begin..end) . x[begin..end) for the four vectors v_0..v_3,
// four lanes at a time, each load of x shared by the four.
inline void four_dot_products(const double* v0, const double* v1, const double* v2, const double* v3, const double* x,
                              int begin, int end, double* sums) noexcept {
  using Lanes = Eigen::Array4d;
  using ConstLanes = Eigen::Map<const Lanes>;
  Lanes a0 = Lanes::Zero();
  Lanes a1 = Lanes::Zero();
  Lanes a2 = Lanes::Zero();
  Lanes a3 = Lanes::Zero();
  int i = begin;
  for (; i + 4 <= end; i += 4) {
    const Lanes xi = ConstLanes(x + i);
    a0 += ConstLanes(v0 + i) * xi;
    a1 += ConstLanes(v1 + i) * xi;
    a2 += ConstLanes(v2 + i) * xi;
    a3 += ConstLanes(v3 + i) * xi;
  }
  double s0 = a0.sum();
  double s1 = a1.sum();
  double s2 = a2.sum();
  double s3 = a3.sum();
  for (; i < end; ++i) {
    s0 += v0[i] * x[i];
    s1 += v1[i] * x[i];
    s2 += v2[i] * x[i];
    s3 += v3[i] * x[i];
  }
  // Stored last: sums may alias x.
  sums[0] = s0;
  sums[1] = s1;
  sums[2] = s2;
  sums[3] = s3;
}

// a[begin..end) . x[begin..end), four lanes at a time.
inline double dot(const double* a, const double* x, int begin, int end) noexcept {
  using Lanes = Eigen::Array4d;
  using ConstLanes = Eigen::Map<const Lanes>;
  Lanes lanes = Lanes::Zero();
  int j = begin;
  for (; j + 4 <= end; j += 4) lanes += ConstLanes(a + j) * ConstLanes(x + j);
  double sum = lanes.sum();
  for (; j < end; ++j) sum += a[j] * x[j];
  return sum;
}

// Solves L x = b in place (x holds b on entry). L is n x n lower
// triangular, column-major with leading dimension ld; inverse_diagonal[j]
// is 1 / L(j, j).
inline void solve_lower_in_place(const double* L, Eigen::Index ld, const double* inverse_diagonal, int n,
                                 double* x) noexcept {
  int j = 0;
  for (; j + 4 <= n; j += 4) {
    const double* c0 = L + static_cast<Eigen::Index>(j) * ld;
    const double* c1 = c0 + ld;
    const double* c2 = c1 + ld;
    const double* c3 = c2 + ld;
    const double x0 = x[j] * inverse_diagonal[j];
    const double x1 = (x[j + 1] - x0 * c0[j + 1]) * inverse_diagonal[j + 1];
    const double x2 = (x[j + 2] - x0 * c0[j + 2] - x1 * c1[j + 2]) * inverse_diagonal[j + 2];
    const double x3 = (x[j + 3] - x0 * c0[j + 3] - x1 * c1[j + 3] - x2 * c2[j + 3]) * inverse_diagonal[j + 3];
    x[j] = x0;
    x[j + 1] = x1;
    x[j + 2] = x2;
    x[j + 3] = x3;
    for (int i = j + 4; i < n; ++i) x[i] -= x0 * c0[i] + x1 * c1[i] + x2 * c2[i] + x3 * c3[i];
  }
  for (; j < n; ++j) {
    const double* column = L + static_cast<Eigen::Index>(j) * ld;
    const double xj = x[j] * inverse_diagonal[j];
    x[j] = xj;
    for (int i = j + 1; i < n; ++i) x[i] -= xj * column[i];
  }
}

// Solves L'x = b in place, L as above. Works upwards from the last
// unknown; each block's dot products with the unknowns below it are
// vectorised over four rows at a time.
inline void solve_lower_transpose_in_place(const double* L, Eigen::Index ld, const double* inverse_diagonal, int n,
                                           double* x) noexcept {
  int j = n;
  // The n % 4 last unknowns one at a time, so that the blocks end at 0.
  for (int k = 0; k < n % 4; ++k) {
    --j;
    const double* column = L + static_cast<Eigen::Index>(j) * ld;
    double sum = 0.0;
    for (int i = j + 1; i < n; ++i) sum += column[i] * x[i];
    x[j] = (x[j] - sum) * inverse_diagonal[j];
  }
  while (j >= 4) {
    j -= 4;  // unknowns j .. j+3
    const double* c0 = L + static_cast<Eigen::Index>(j) * ld;
    const double* c1 = c0 + ld;
    const double* c2 = c1 + ld;
    const double* c3 = c2 + ld;
    double s[4];
    four_dot_products(c0, c1, c2, c3, x, j + 4, n, s);
    const double x3 = (x[j + 3] - s[3]) * inverse_diagonal[j + 3];
    const double x2 = (x[j + 2] - s[2] - c2[j + 3] * x3) * inverse_diagonal[j + 2];
    const double x1 = (x[j + 1] - s[1] - c1[j + 2] * x2 - c1[j + 3] * x3) * inverse_diagonal[j + 1];
    const double x0 = (x[j] - s[0] - c0[j + 1] * x1 - c0[j + 2] * x2 - c0[j + 3] * x3) * inverse_diagonal[j];
    x[j] = x0;
    x[j + 1] = x1;
    x[j + 2] = x2;
    x[j + 3] = x3;
  }
}

// out[k] = A.row(rows[k]) . x for k < count, A row-major with n columns and
// row i zero outside the columns [row_begin[i], row_end[i]):
// four rows at a time, sharing each load of x (the violation scan
// evaluates a scattered subset of the rows).
inline void dot_rows(const double* A, int n, const int* row_begin, const int* row_end, const int* rows, int count,
                     const double* x, double* out) noexcept {
  const auto row = [A, n](int i) { return A + static_cast<Eigen::Index>(i) * n; };
  int k = 0;
  for (; k + 4 <= count; k += 4) {
    const int* r = rows + k;
    // The four rows over the union of their spans (zero outside each).
    const int begin = std::min(std::min(row_begin[r[0]], row_begin[r[1]]), std::min(row_begin[r[2]], row_begin[r[3]]));
    const int end = std::max(std::max(row_end[r[0]], row_end[r[1]]), std::max(row_end[r[2]], row_end[r[3]]));
    four_dot_products(row(r[0]), row(r[1]), row(r[2]), row(r[3]), x, begin, end, out + k);
  }
  for (; k < count; ++k) out[k] = dot(row(rows[k]), x, row_begin[rows[k]], row_end[rows[k]]);
}

// Removes column k of the size x size upper triangle R (ld any), leaving
// a size - 1 triangle: the columns after k move left, and Givens rotations
// of rows j, j + 1 restore the triangle; rotate(j, rotation) is called for
// each, for whatever else must turn with R.
template <typename Triangle, typename Rotate>
void remove_triangle_column(Triangle& R, int size, int k, Rotate rotate) noexcept {
  for (int j = k; j + 1 < size; ++j) R.col(j).head(j + 2) = R.col(j + 1).head(j + 2);
  for (int j = k; j + 1 < size; ++j) {
    Eigen::JacobiRotation<double> rotation;
    double diagonal = 0.0;
    rotation.makeGivens(R(j, j), R(j + 1, j), &diagonal);
    R(j, j) = diagonal;
    R(j + 1, j) = 0.0;
    const int right = size - 2 - j;  // columns j+1 .. size-2
    if (right > 0) R.block(0, j + 1, size, right).applyOnTheLeft(j, j + 1, rotation.adjoint());
    rotate(j, rotation);
  }
}

constexpr Eigen::Index kCacheLine = 64;

// A matrix's coefficients in memory, from the first to the last, strides
// included; empty when they are not in memory or there are none.
struct ByteSpan {
  const char* data = nullptr;
  Eigen::Index bytes = 0;
};

template <typename Derived>
ByteSpan coefficient_span(const Eigen::MatrixBase<Derived>& A) noexcept {
  ByteSpan span;
  if constexpr (static_cast<bool>(Derived::Flags & Eigen::DirectAccessBit)) {
    const Eigen::Index outer = Derived::IsRowMajor ? A.rows() : A.cols();
    const Eigen::Index inner = Derived::IsRowMajor ? A.cols() : A.rows();
    if (outer > 0 && inner > 0) {
      span.data = reinterpret_cast<const char*>(A.derived().data());
      span.bytes = static_cast<Eigen::Index>(sizeof(typename Derived::Scalar)) *
                   ((outer - 1) * A.derived().outerStride() + (inner - 1) * A.derived().innerStride() + 1);
    }
  }
  return span;
}

// Asks for `count` cache lines of data[0, bytes), starting at line
// `first`, to be brought into the caches (a hint; no effect elsewhere).
inline void prefetch_lines(const char* data, Eigen::Index bytes, Eigen::Index first, Eigen::Index count) noexcept {
#if defined(__GNUC__)
  const Eigen::Index end = std::min(bytes, (first + count) * kCacheLine);
  for (Eigen::Index offset = first * kCacheLine; offset < end; offset += kCacheLine) {
    __builtin_prefetch(data + offset, 0, 2);
  }
#else
  (void)data, (void)bytes, (void)first, (void)count;
#endif
}

}  // namespace gpmpc::core::qp_detail
