// Set-up phase of ActiveSetQp (active_set_qp.hpp): the constructor and
// settings, set_matrices() (the Cholesky factorisation of H and the row
// scaling of A) and set_vectors().
#pragma once

#include <algorithm>
#include <cmath>

#include "gpmpc/core/qp/active_set_qp.hpp"
#include "gpmpc/core/qp/detail/kernels.hpp"

namespace gpmpc::core {

namespace qp_detail {

inline bool settings_valid(const QpSettings& s) noexcept {
  const auto positive = [](double v) { return v > 0.0 && !std::isnan(v); };
  return s.max_iterations >= 0 && positive(s.time_budget_s) && positive(s.primal_tolerance) &&
         std::isfinite(s.primal_tolerance) && positive(s.dual_tolerance) &&
         std::isfinite(s.dual_tolerance) && positive(s.dependency_tolerance) &&
         s.dependency_tolerance < 1.0 && s.stale_warm_start_fraction >= 0.0 &&
         s.stale_warm_start_fraction <= 1.0 && s.stale_warm_start_min_drops >= 1;
}

// From this size on Eigen's blocked Cholesky beats the left-looking one.
constexpr int kBlockedCholeskyFrom = 128;

constexpr Eigen::Index kCacheLine = 64;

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
  const Eigen::Index n = H.rows();
  const Eigen::Index m = A.rows();
  if (n < 1 || n > kMaxN || H.cols() != n || m > kMaxM || (m > 0 && A.cols() != n)) {
    matrices_set_ = false;
    return QpError::kBadDimension;
  }
  if (n != n_ || m != m_) {
    vectors_set_ = false;
    start_kind_ = StartKind::kCold;
  }
  n_ = static_cast<int>(n);
  m_ = static_cast<int>(m);
  matrices_set_ = false;

  // Only the lower triangle is read (and factorised in place). A NaN or inf
  // in it always reaches the factor's diagonal, so finiteness is checked
  // there rather than element by element.
  MatrixMap L = cholesky_storage();
  L.template triangularView<Eigen::Lower>() = H.template triangularView<Eigen::Lower>();
  // A is read right after the factorisation, which works on H alone: its
  // lines are requested from memory meanwhile, a share per column.
  const char* a_lines = nullptr;
  Eigen::Index a_bytes = 0;
  if constexpr (static_cast<bool>(DerivedA::Flags & Eigen::DirectAccessBit)) {
    // The span from the first to the last coefficient, strides included.
    const Eigen::Index outer = DerivedA::IsRowMajor ? A.rows() : A.cols();
    const Eigen::Index inner = DerivedA::IsRowMajor ? A.cols() : A.rows();
    if (outer > 0 && inner > 0) {
      a_lines = reinterpret_cast<const char*>(A.derived().data());
      a_bytes = static_cast<Eigen::Index>(sizeof(Scalar)) *
                ((outer - 1) * A.derived().outerStride() + (inner - 1) * A.derived().innerStride() + 1);
    }
  }
  const Eigen::Index lines_per_column = (a_bytes / qp_detail::kCacheLine + n_) / n_;
  bool factored = false;
  if (n_ < qp_detail::kBlockedCholeskyFrom) {
    // Left-looking, one matrix-vector product per column: faster than the
    // blocked factorisation below this size (measured: n = 90, 23 vs 35 us).
    factored = true;
    for (int j = 0; j < n_ && factored; ++j) {
      qp_detail::prefetch_lines(a_lines, a_bytes, j * lines_per_column, lines_per_column);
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
  inverse_diagonal_.resize(n_);
  for (int j = 0; j < n_; ++j) inverse_diagonal_[j] = 1.0 / L(j, j);

  // Rows get unit 2-norm so that one tolerance fits position rows (entries
  // ~1e-4) and torque rows alike.
  row_norm_.resize(m_);
  row_inverse_norm_.resize(m_);
  // Contiguous rows are read in place; anything else is first copied into
  // the row-major storage and normalised there.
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
    const Scalar norm = std::sqrt(qp_detail::squared_norm(row, n_));
    if (!std::isfinite(norm)) return QpError::kNotFinite;
    row_norm_[i] = norm;
    row_inverse_norm_[i] = norm > 0.0 ? 1.0 / norm : 0.0;
    qp_detail::scale(row, row_inverse_norm_[i], n_, scaled);
  }

  g_.resize(n_);
  lb_.resize(n_);
  ub_.resize(n_);
  y0_.resize(n_);
  x_.resize(n_);
  y_.resize(n_);
  w_.resize(n_);
  w2_.resize(n_);
  z_.resize(n_);
  work_n_.resize(n_);
  primal_guess_.resize(n_);
  lba_.resize(m_);
  uba_.resize(m_);
  row_lb_.resize(m_);
  row_ub_.resize(m_);
  row_values_.resize(m_);
  row_margin_.resize(m_);
  x_scan_.resize(n_);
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
template <typename DerivedG, typename DerivedLb, typename DerivedUb, typename DerivedLbA,
          typename DerivedUbA>
QpError ActiveSetQp<kMaxN, kMaxM>::set_vectors(const Eigen::MatrixBase<DerivedG>& g,
                                               const Eigen::MatrixBase<DerivedLb>& lb,
                                               const Eigen::MatrixBase<DerivedUb>& ub,
                                               const Eigen::MatrixBase<DerivedLbA>& lbA,
                                               const Eigen::MatrixBase<DerivedUbA>& ubA) noexcept {
  vectors_set_ = false;
  if (!matrices_set_) return QpError::kNotSetUp;
  if (g.size() != n_ || lb.size() != n_ || ub.size() != n_ || lbA.size() != m_ ||
      ubA.size() != m_) {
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
