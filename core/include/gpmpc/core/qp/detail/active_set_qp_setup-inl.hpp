// Set-up phase of ActiveSetQp (active_set_qp.hpp): the constructor and
// settings, set_matrices() (the Cholesky factorisation of H and the row
// scaling of A) and set_vectors().
#pragma once

#include <algorithm>
#include <cmath>
#include <initializer_list>

#include "gpmpc/core/memory/prefault.hpp"
#include "gpmpc/core/qp/active_set_qp.hpp"
#include "gpmpc/core/qp/detail/cholesky.hpp"
#include "gpmpc/core/qp/detail/kernels.hpp"

namespace gpmpc::core {

namespace qp_detail {

inline bool settings_valid(const QpSettings& s) noexcept {
  const auto positive = [](double v) { return v > 0.0 && !std::isnan(v); };
  return s.max_iterations >= 0 && positive(s.time_budget_s) && positive(s.primal_tolerance) &&
         std::isfinite(s.primal_tolerance) && positive(s.dual_tolerance) && std::isfinite(s.dual_tolerance) &&
         positive(s.dependency_tolerance) && s.dependency_tolerance < 1.0 && s.stale_warm_start_fraction >= 0.0 &&
         s.stale_warm_start_fraction <= 1.0 && s.stale_warm_start_min_drops >= 1;
}

// From this size on Eigen's blocked Cholesky beats the left-looking one.
constexpr int kBlockedCholeskyFrom = 128;
// From this size on the AVX2 kernel (detail/cholesky.hpp), where the
// processor has it, beats the left-looking one (the shared sequences,
// --repeat 5, warm: n = 40 7.2 against 10.1 us a solve, n = 90 45 against
// 50 us; README.md, Cost per problem).
constexpr int kVectorCholeskyFrom = 64;

// Sum of squares of a contiguous array, four lanes at a time: Eigen's
// reduction of a short dynamic row spends more on set-up than on the sum.
inline double squared_norm(const double* values, int size) noexcept {
  Eigen::Array4d lanes = Eigen::Array4d::Zero();
  int j = 0;
  for (; j + 4 <= size; j += 4) {
    const Eigen::Map<const Eigen::Array4d> chunk(values + j);
    lanes += chunk * chunk;
  }
  double sum = lanes.sum();
  for (; j < size; ++j) sum += values[j] * values[j];
  return sum;
}

// to[j] = factor * from[j] (from may be to), four lanes at a time.
inline void scale(const double* from, double factor, int size, double* to) noexcept {
  int j = 0;
  for (; j + 4 <= size; j += 4) {
    Eigen::Map<Eigen::Array4d>(to + j) = Eigen::Map<const Eigen::Array4d>(from + j) * factor;
  }
  for (; j < size; ++j) to[j] = from[j] * factor;
}

}  // namespace qp_detail

template <int kMaxN, int kMaxM>
ActiveSetQp<kMaxN, kMaxM>::ActiveSetQp(const QpSettings& settings)
    : settings_(qp_detail::settings_valid(settings) ? settings : QpSettings{}),
      factor_storage_(static_cast<Eigen::Index>(kMaxN) * kMaxN),
      a_storage_(static_cast<Eigen::Index>(kMaxM) * kMaxN),
      basis_storage_(static_cast<Eigen::Index>(kMaxN) * kMaxN),
      basis_triangle_(kMaxN, kMaxN),
      preview_r_(kMaxN, kMaxN) {
  factor_storage_.setZero();
  a_storage_.setZero();
  basis_storage_.setZero();
  basis_triangle_.setZero();
  preview_r_.setZero();
  preview_rhs_.setZero(kMaxN);
  preview_u_.setZero(kMaxN);
  d_.setZero(kMaxN);
  r_.setZero(kMaxN);
  u_.setZero(kMaxN);
  v_.setZero(kMaxN);
  work_q_.setZero(kMaxN);
  side_of_.fill(ActiveSide::kInactive);
  // Zeroed is not mapped (memory/prefault.hpp): map the pages here, not in the first solve.
  for (auto* storage : {&factor_storage_, &a_storage_, &basis_storage_}) prefault(*storage);
  prefault(basis_triangle_);
  prefault(preview_r_);
  prefault(this, sizeof(*this));
}

template <int kMaxN, int kMaxM>
QpError ActiveSetQp<kMaxN, kMaxM>::set_settings(const QpSettings& settings) noexcept {
  if (!qp_detail::settings_valid(settings)) return QpError::kBadSettings;
  settings_ = settings;
  return QpError::kNone;
}

template <int kMaxN, int kMaxM>
template <typename DerivedH, typename DerivedA>
QpError ActiveSetQp<kMaxN, kMaxM>::set_matrices(const Eigen::MatrixBase<DerivedH>& H,
                                                const Eigen::MatrixBase<DerivedA>& A) noexcept {
  return set_matrices(H, A, nullptr, nullptr);
}

template <int kMaxN, int kMaxM>
template <typename DerivedH, typename DerivedA>
QpError ActiveSetQp<kMaxN, kMaxM>::set_matrices(const Eigen::MatrixBase<DerivedH>& H,
                                                const Eigen::MatrixBase<DerivedA>& A, const int* row_begin,
                                                const int* row_end) noexcept {
  const Eigen::Index n = H.rows();
  const Eigen::Index m = A.rows();
  if (n < 1 || n > kMaxN || H.cols() != n || m > kMaxM || (m > 0 && A.cols() != n) ||
      (row_begin == nullptr) != (row_end == nullptr)) {
    matrices_set_ = false;
    return QpError::kBadDimension;
  }
  if (row_begin != nullptr) {
    for (Eigen::Index i = 0; i < m; ++i) {
      if (row_begin[i] < 0 || row_begin[i] > row_end[i] || row_end[i] > n) {
        matrices_set_ = false;
        return QpError::kBadDimension;
      }
    }
  }
  if (n != n_ || m != m_) {
    vectors_set_ = false;
    start_kind_ = StartKind::kCold;
    set_dimensions(static_cast<int>(n), static_cast<int>(m));
  }
  matrices_set_ = false;

  const QpError factor_error = factorize(H, qp_detail::coefficient_span(A));
  if (factor_error != QpError::kNone) return factor_error;
  const QpError rows_error = load_rows(A, row_begin, row_end);
  if (rows_error != QpError::kNone) return rows_error;
  if (!vectors_set_) {
    g_.setZero();
    lb_.setConstant(-kInf);
    ub_.setConstant(kInf);
    lba_.setConstant(-kInf);
    uba_.setConstant(kInf);
  }
  matrices_set_ = true;
  return QpError::kNone;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::set_dimensions(int n, int m) noexcept {
  n_ = n;
  m_ = m;
  for (VectorN* v :
       {&g_, &lb_, &ub_, &inverse_diagonal_, &x_scan_, &y0_, &x_, &y_, &w_, &w2_, &z_, &work_n_, &primal_guess_}) {
    v->resize(n);
  }
  for (VectorM* v : {&lba_, &uba_, &row_norm_, &row_inverse_norm_, &row_lb_, &row_ub_, &row_values_, &row_margin_}) {
    v->resize(m);
  }
  // The row storage's stride changed: zero, with empty spans.
  a_storage_.head(static_cast<Eigen::Index>(m) * n).setZero();
  std::fill(row_begin_.begin(), row_begin_.end(), 0);
  std::fill(row_end_.begin(), row_end_.end(), 0);
}

template <int kMaxN, int kMaxM>
template <typename DerivedH>
QpError ActiveSetQp<kMaxN, kMaxM>::factorize(const Eigen::MatrixBase<DerivedH>& H,
                                             qp_detail::ByteSpan prefetch) noexcept {
  // Only the lower triangle is read (and factorised in place). A NaN or inf
  // in it always reaches the factor's diagonal, so finiteness is checked
  // there rather than element by element.
  MatrixMap L = cholesky_storage();
  L.template triangularView<Eigen::Lower>() = H.template triangularView<Eigen::Lower>();
  // A is read right after the factorisation, which works on H alone: its
  // lines are requested from memory meanwhile, a share per column.
  const Eigen::Index lines_per_column = (prefetch.bytes / qp_detail::kCacheLine + n_) / n_;
  bool factored = false;
  if (n_ >= qp_detail::kVectorCholeskyFrom && qp_detail::vector_cholesky_available()) {
    // AVX2 and FMA (detail/cholesky.hpp).
    factored = qp_detail::cholesky_lower_in_place(L.data(), n_, static_cast<int>(L.outerStride())) == n_;
  } else if (n_ < qp_detail::kBlockedCholeskyFrom) {
    // Left-looking, one matrix-vector product per column: faster than the
    // blocked factorisation below this size (README.md, Cost per problem).
    factored = true;
    for (int j = 0; j < n_ && factored; ++j) {
      qp_detail::prefetch_lines(prefetch.data, prefetch.bytes, j * lines_per_column, lines_per_column);
      const int below = n_ - j;
      if (j > 0) L.col(j).tail(below).noalias() -= L.bottomLeftCorner(below, j) * L.row(j).head(j).transpose();
      const Scalar pivot = L(j, j);
      factored = pivot > 0.0 && std::isfinite(pivot);
      if (factored) {
        const Scalar diagonal = std::sqrt(pivot);
        L(j, j) = diagonal;
        L.col(j).tail(below - 1) *= 1.0 / diagonal;
      }
    }
  } else {
    Eigen::Ref<Eigen::MatrixXd> in_place(L);
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(in_place);
    factored = llt.info() == Eigen::Success;
  }
  for (int j = 0; j < n_ && factored; ++j) factored = L(j, j) > 0.0 && std::isfinite(L(j, j));
  if (!factored) {
    for (int j = 0; j < n_; ++j) {
      for (int i = j; i < n_; ++i) {
        if (!std::isfinite(H(i, j))) return QpError::kNotFinite;
      }
    }
    return QpError::kNotPositiveDefinite;
  }
  for (int j = 0; j < n_; ++j) inverse_diagonal_[j] = 1.0 / L(j, j);
  return QpError::kNone;
}

namespace qp_detail {

// The first index in [begin, end) whose value is not zero (end if none),
// four at a time; a NaN is not zero.
inline int first_nonzero(const double* values, int begin, int end) noexcept {
  int j = begin;
  for (; j + 4 <= end; j += 4) {
    if (!(Eigen::Map<const Eigen::Array4d>(values + j) == 0.0).all()) break;
  }
  while (j < end && values[j] == 0.0) ++j;
  return j;
}

// One past the last index in [begin, end) whose value is not zero (begin if
// none), four at a time from the end.
inline int end_of_nonzeros(const double* values, int begin, int end) noexcept {
  int j = end;
  for (; j - 4 >= begin; j -= 4) {
    if (!(Eigen::Map<const Eigen::Array4d>(values + j - 4) == 0.0).all()) break;
  }
  while (j > begin && values[j - 1] == 0.0) --j;
  return j;
}

}  // namespace qp_detail

template <int kMaxN, int kMaxM>
template <typename DerivedA>
QpError ActiveSetQp<kMaxN, kMaxM>::load_rows(const Eigen::MatrixBase<DerivedA>& A, const int* row_begin,
                                             const int* row_end) noexcept {
  // Rows get unit 2-norm so that one tolerance fits position rows (entries
  // ~1e-4) and torque rows alike. Contiguous rows are read in place;
  // anything else is first copied into the row-major storage and
  // normalised there.
  const Scalar* source = a_storage_.data();
  Eigen::Index source_stride = n_;
  if constexpr (static_cast<bool>(DerivedA::IsRowMajor) &&
                static_cast<bool>(DerivedA::Flags & Eigen::DirectAccessBit) &&
                DerivedA::InnerStrideAtCompileTime == 1) {
    source = A.derived().data();
    source_stride = A.derived().outerStride();
  } else {
    rows_storage() = A;
  }
  for (int i = 0; i < m_; ++i) {
    const Scalar* row = source + static_cast<Eigen::Index>(i) * source_stride;
    Scalar* scaled = a_storage_.data() + static_cast<Eigen::Index>(i) * n_;
    // The span: the caller's, or from the first to the last entry that is
    // not zero (a NaN is not zero, so it is inside and reaches the norm).
    int begin = 0;
    int end = n_;
    if (row_begin != nullptr) {
      begin = row_begin[i];
      end = row_end[i];
    } else {
      begin = qp_detail::first_nonzero(row, 0, n_);
      end = qp_detail::end_of_nonzeros(row, begin, n_);
    }
    const Scalar norm = std::sqrt(qp_detail::squared_norm(row + begin, end - begin));
    if (!std::isfinite(norm)) return QpError::kNotFinite;
    row_norm_[i] = norm;
    row_inverse_norm_[i] = norm > 0.0 ? 1.0 / norm : 0.0;
    // Outside the new span, zero what the last span left.
    const int old_begin = row_begin_[static_cast<std::size_t>(i)];
    const int old_end = row_end_[static_cast<std::size_t>(i)];
    if (source != a_storage_.data()) {
      for (int j = old_begin; j < std::min(old_end, begin); ++j) scaled[j] = 0.0;
      for (int j = std::max(old_begin, end); j < old_end; ++j) scaled[j] = 0.0;
    }
    row_begin_[static_cast<std::size_t>(i)] = begin;
    row_end_[static_cast<std::size_t>(i)] = end;
    qp_detail::scale(row + begin, row_inverse_norm_[i], end - begin, scaled + begin);
  }
  return QpError::kNone;
}

template <int kMaxN, int kMaxM>
template <typename DerivedG, typename DerivedLb, typename DerivedUb, typename DerivedLbA, typename DerivedUbA>
QpError ActiveSetQp<kMaxN, kMaxM>::set_vectors(const Eigen::MatrixBase<DerivedG>& g,
                                               const Eigen::MatrixBase<DerivedLb>& lb,
                                               const Eigen::MatrixBase<DerivedUb>& ub,
                                               const Eigen::MatrixBase<DerivedLbA>& lbA,
                                               const Eigen::MatrixBase<DerivedUbA>& ubA) noexcept {
  vectors_set_ = false;
  if (!matrices_set_) return QpError::kNotSetUp;
  if (g.size() != n_ || lb.size() != n_ || ub.size() != n_ || lbA.size() != m_ || ubA.size() != m_) {
    return QpError::kBadDimension;
  }
  for (int j = 0; j < n_; ++j) {
    g_[j] = g(j);
    lb_[j] = lb(j);
    ub_[j] = ub(j);
    if (!std::isfinite(g_[j]) || std::isnan(lb_[j]) || std::isnan(ub_[j])) return QpError::kNotFinite;
  }
  for (int i = 0; i < m_; ++i) {
    lba_[i] = lbA(i);
    uba_[i] = ubA(i);
    if (std::isnan(lba_[i]) || std::isnan(uba_[i])) return QpError::kNotFinite;
  }
  vectors_set_ = true;
  return QpError::kNone;
}

}  // namespace gpmpc::core
