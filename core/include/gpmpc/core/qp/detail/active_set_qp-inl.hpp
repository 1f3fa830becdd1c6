// Template bodies of ActiveSetQp (active_set_qp.hpp).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "gpmpc/core/qp/active_set_qp.hpp"
#include "gpmpc/core/qp/detail/kernels.hpp"

namespace gpmpc::core {

namespace qp_detail {

inline double monotonic_seconds() noexcept {
  using Clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

inline bool settings_valid(const QpSettings& s) noexcept {
  const auto positive = [](double v) { return v > 0.0 && !std::isnan(v); };
  return s.max_iterations >= 0 && positive(s.time_budget_s) && positive(s.primal_tolerance) &&
         std::isfinite(s.primal_tolerance) && positive(s.dual_tolerance) &&
         std::isfinite(s.dual_tolerance) && positive(s.dependency_tolerance) &&
         s.dependency_tolerance < 1.0 && s.stale_warm_start_fraction >= 0.0 &&
         s.stale_warm_start_fraction <= 1.0 && s.stale_warm_start_min_drops >= 1;
}

constexpr double kInf = std::numeric_limits<double>::infinity();
// From this size on Eigen's blocked Cholesky beats the left-looking one.
constexpr int kBlockedCholeskyFrom = 128;
// Working-set residuals (relative) above which the manifold minimum is refined.
constexpr double kRefinementThreshold = 1e-14;
// Rows skipped by a violation scan keep this relative margin (times
// 1 + |x|) for the rounding of their dot products.
constexpr double kScanRoundingMargin = 1e-12;
// A Gram-Schmidt pass that leaves less than this fraction of a vector's
// norm is repeated.
constexpr double kReorthogonalizeBelow = 0.7071067811865476;
// The warm start preview counts a candidate as dependent below this
// squared relative residual: its Gram matrix resolves no finer.
constexpr double kPreviewDependency = 1e-12;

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
      l_storage_(static_cast<Eigen::Index>(kMaxN) * kMaxN),
      a_storage_(static_cast<Eigen::Index>(kMaxM) * kMaxN),
      q_storage_(static_cast<Eigen::Index>(kMaxN) * kMaxN),
      r_storage_(kMaxN, kMaxN),
      preview_r_(kMaxN, kMaxN) {
  l_storage_.setZero();
  a_storage_.setZero();
  q_storage_.setZero();
  r_storage_.setZero();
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
    lb_.setConstant(-qp_detail::kInf);
    ub_.setConstant(qp_detail::kInf);
    lba_.setConstant(-qp_detail::kInf);
    uba_.setConstant(qp_detail::kInf);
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

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::warm_start(const Working& working_set) noexcept {
  start_set_ = working_set;
  start_kind_ = StartKind::kWorkingSet;
  have_primal_guess_ = false;
}

template <int kMaxN, int kMaxM>
template <typename DerivedX>
void ActiveSetQp<kMaxN, kMaxM>::warm_start_from_primal(const Eigen::MatrixBase<DerivedX>& x) noexcept {
  if (!matrices_set_ || x.size() != n_) {
    cold_start();
    return;
  }
  for (int j = 0; j < n_; ++j) primal_guess_[j] = x(j);
  have_primal_guess_ = primal_guess_.allFinite();
  start_kind_ = have_primal_guess_ ? StartKind::kPrimal : StartKind::kCold;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::cold_start() noexcept {
  start_kind_ = StartKind::kCold;
  have_primal_guess_ = false;
}

template <int kMaxN, int kMaxM>
typename ActiveSetQp<kMaxN, kMaxM>::Scalar ActiveSetQp<kMaxN, kMaxM>::normal_dot(
    int c, const VectorN& v) const noexcept {
  if (is_bound(c)) return v[c];
  return rows().row(c - n_).dot(v);
}

// Normalises the row bounds and catches what needs no iteration to be
// declared infeasible: crossed bounds, and zero rows whose bounds exclude 0.
template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::prepare_problem() noexcept {
  bool infeasible = false;
  const Scalar tol = settings_.primal_tolerance;
  for (int j = 0; j < n_; ++j) {
    if (lb_[j] > ub_[j] || lb_[j] == qp_detail::kInf || ub_[j] == -qp_detail::kInf) infeasible = true;
  }
  for (int i = 0; i < m_; ++i) {
    const Scalar norm = row_norm_[i];
    if (lba_[i] > uba_[i] || lba_[i] == qp_detail::kInf || uba_[i] == -qp_detail::kInf) {
      infeasible = true;
    }
    if (norm > 0.0) {
      row_lb_[i] = lba_[i] * row_inverse_norm_[i];
      row_ub_[i] = uba_[i] * row_inverse_norm_[i];
    } else {
      // A zero row constrains nothing but its own bounds.
      if (lba_[i] > tol * std::max(1.0, std::abs(lba_[i])) ||
          uba_[i] < -tol * std::max(1.0, std::abs(uba_[i]))) {
        infeasible = true;
      }
      row_lb_[i] = -qp_detail::kInf;
      row_ub_[i] = qp_detail::kInf;
    }
  }
  return !infeasible;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::reset_working_set() noexcept {
  q_ = 0;
  std::fill(side_of_.begin(), side_of_.begin() + n_ + m_, ActiveSide::kInactive);
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::transform_normal(int c, Scalar sign) noexcept {
  if (is_bound(c)) {
    // L^-1 e_c vanishes above c: solve only the trailing block.
    const int tail = n_ - c;
    w_.setZero();
    w_[c] = sign;
    const Eigen::Index corner = static_cast<Eigen::Index>(c) * n_ + c;
    qp_detail::solve_lower_in_place(l_storage_.data() + corner, n_, inverse_diagonal_.data() + c, tail,
                                    w_.data() + c);
  } else {
    w_ = rows().row(c - n_).transpose() * sign;
    solve_with_factor(w_);
  }
}

template <int kMaxN, int kMaxM>
typename ActiveSetQp<kMaxN, kMaxM>::Scalar ActiveSetQp<kMaxN, kMaxM>::orthogonalize(Scalar norm_w) noexcept {
  w2_ = w_;
  if (q_ == 0) return w2_.norm();
  if (q_ >= n_) {
    d_.head(q_).noalias() = basis().transpose() * w_;
    w2_.setZero();
    return 0.0;
  }
  const auto Q = basis();
  // Classical Gram-Schmidt, with a second pass only when the first one
  // cancelled much of w ("twice is enough"; the test of Daniel, Gragg,
  // Kaufman and Stewart, 1976): the remainder is then orthogonal to the
  // basis to working precision.
  d_.head(q_).noalias() = Q.transpose() * w2_;
  w2_.noalias() -= Q * d_.head(q_);
  Scalar norm_w2 = w2_.norm();
  if (norm_w2 < qp_detail::kReorthogonalizeBelow * norm_w) {
    work_q_.head(q_).noalias() = Q.transpose() * w2_;
    w2_.noalias() -= Q * work_q_.head(q_);
    d_.head(q_) += work_q_.head(q_);
    norm_w2 = w2_.norm();
  }
  return norm_w2;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::append(int c, Scalar sign, bool equality, Scalar multiplier,
                                       Scalar norm_w2) noexcept {
  const int k = q_;
  basis_column(k) = w2_ * (1.0 / norm_w2);
  r_storage_.col(k).head(k) = d_.head(k);
  r_storage_(k, k) = norm_w2;
  active_id_[k] = c;
  active_sign_[k] = sign;
  active_rhs_[k] = signed_bound(c, sign);
  active_equality_[k] = equality;
  u_[k] = multiplier;
  side_of_[c] = equality ? ActiveSide::kEquality : (sign > 0.0 ? ActiveSide::kLower : ActiveSide::kUpper);
  ++q_;
}

template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::try_append(int c, Scalar sign, bool equality, Scalar multiplier) noexcept {
  if (q_ >= n_) return false;
  transform_normal(c, sign);
  return try_append_transformed(c, sign, equality, multiplier, w_.norm());
}

template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::try_append_transformed(int c, Scalar sign, bool equality, Scalar multiplier,
                                                       Scalar norm_w) noexcept {
  const Scalar norm_w2 = orthogonalize(norm_w);
  if (!(norm_w2 > settings_.dependency_tolerance * norm_w)) return false;
  append(c, sign, equality, multiplier, norm_w2);
  return true;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::remove(int k) noexcept {
  const int q = q_;
  side_of_[active_id_[k]] = ActiveSide::kInactive;
  for (int j = k; j + 1 < q; ++j) {
    active_id_[j] = active_id_[j + 1];
    active_sign_[j] = active_sign_[j + 1];
    active_rhs_[j] = active_rhs_[j + 1];
    active_equality_[j] = active_equality_[j + 1];
    u_[j] = u_[j + 1];
  }
  // The basis turns with R, so that basis * R is still L^-1 N.
  MatrixMap Q(q_storage_.data(), n_, q);
  qp_detail::remove_triangle_column(r_storage_, q, k, [&Q](int j, const Eigen::JacobiRotation<Scalar>& rotation) {
    Q.applyOnTheRight(j, j + 1, rotation);
  });
  --q_;
  // Keep R's diagonal positive: flip the sign of a column pair if needed.
  for (int j = k; j < q_; ++j) {
    if (r_storage_(j, j) < 0.0) {
      r_storage_.row(j).segment(j, q_ - j) *= -1.0;
      Q.col(j) *= -1.0;
    }
  }
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::solve_on_working_set(bool with_x) noexcept {
  if (q_ == 0) {
    y_ = y0_;
  } else {
    // With L^-1 N = Q R: v = R^-T b - Q'y0, u = R^-1 v, y = y0 + Q v.
    const auto Q = basis();
    const auto R = r_storage_.topLeftCorner(q_, q_);
    for (int k = 0; k < q_; ++k) v_[k] = active_rhs_[k];
    R.transpose().template triangularView<Eigen::Lower>().solveInPlace(v_.head(q_));
    v_.head(q_).noalias() -= Q.transpose() * y0_;
    u_.head(q_) = v_.head(q_);
    R.template triangularView<Eigen::Upper>().solveInPlace(u_.head(q_));
    y_ = y0_;
    y_.noalias() += Q * v_.head(q_);
  }
  x_current_ = false;
  last_scan_current_ = false;
  refinement_pending_ = q_ > 0;
  if (with_x) update_x();
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::update_x() noexcept {
  if (!x_current_) {
    x_ = y_;
    solve_with_factor_transpose(x_);
    x_current_ = true;
  }
  if (!refinement_pending_) return;
  refinement_pending_ = false;

  // One step of iterative refinement when the working set is not met to
  // working precision (nearly dependent rows): residual b - N'x, then
  // v += R^-T res, u += R^-1 (R^-T res), y += Q (R^-T res).
  const auto R = r_storage_.topLeftCorner(q_, q_);
  int active_rows = 0;
  for (int k = 0; k < q_; ++k) {
    if (!is_bound(active_id_[k])) scan_rows_[static_cast<std::size_t>(active_rows++)] = active_id_[k] - n_;
  }
  qp_detail::dot_rows(a_storage_.data(), n_, scan_rows_.data(), active_rows, x_.data(), work_n_.data());
  Scalar worst = 0.0;
  for (int k = 0, row = 0; k < q_; ++k) {
    const int c = active_id_[k];
    const Scalar value = is_bound(c) ? x_[c] : work_n_[row++];
    work_q_[k] = active_rhs_[k] - active_sign_[k] * value;
    worst = std::max(worst, std::abs(work_q_[k]) / std::max(1.0, std::abs(active_rhs_[k])));
  }
  if (!(worst > qp_detail::kRefinementThreshold)) return;
  R.transpose().template triangularView<Eigen::Lower>().solveInPlace(work_q_.head(q_));
  y_.noalias() += basis() * work_q_.head(q_);
  R.template triangularView<Eigen::Upper>().solveInPlace(work_q_.head(q_));
  u_.head(q_) += work_q_.head(q_);
  x_ = y_;
  solve_with_factor_transpose(x_);
}

template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::limit_reached() noexcept {
  if (iterations_ >= settings_.max_iterations) {
    status_ = QpStatus::kIterationLimit;
    return true;
  }
  if (std::isfinite(settings_.time_budget_s) &&
      qp_detail::monotonic_seconds() - start_time_s_ > settings_.time_budget_s) {
    status_ = QpStatus::kTimeLimit;
    return true;
  }
  return false;
}

template <int kMaxN, int kMaxM>
int ActiveSetQp<kMaxN, kMaxM>::most_negative_multiplier(const ActiveVector& u, int size,
                                                         const bool* equality) const noexcept {
  int worst = -1;
  Scalar worst_value = -settings_.dual_tolerance;
  for (int k = 0; k < size; ++k) {
    if (!(equality != nullptr && equality[k]) && u[k] < worst_value) {
      worst_value = u[k];
      worst = k;
    }
  }
  return worst;
}

template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::restore_dual_feasibility() noexcept {
  for (;;) {
    const int worst = most_negative_multiplier(u_, q_, active_equality_.data());
    if (worst < 0) break;
    if (limit_reached()) return false;
    remove(worst);
    ++iterations_;
    solve_on_working_set(false);
  }
  for (int k = 0; k < q_; ++k) {
    if (!active_equality_[k] && u_[k] < 0.0) u_[k] = 0.0;
  }
  return true;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::add_equalities() noexcept {
  // Equalities first and for good: their multipliers are free.
  for (int j = 0; j < n_; ++j) {
    if (lb_[j] == ub_[j]) try_append(j, 1.0, true, 0.0);
  }
  for (int i = 0; i < m_; ++i) {
    if (row_norm_[i] > 0.0 && lba_[i] == uba_[i]) try_append(n_ + i, 1.0, true, 0.0);
  }
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::list_warm_start_candidates() noexcept {
  candidate_count_ = 0;
  if (start_kind_ == StartKind::kCold) return;

  const auto add_side = [this](int c, ActiveSide side) {
    if (side_of_[c] != ActiveSide::kInactive) return;
    const bool lower = side == ActiveSide::kLower && std::isfinite(lower_of(c));
    const bool upper = side == ActiveSide::kUpper && std::isfinite(upper_of(c));
    if (!lower && !upper) return;
    const auto k = static_cast<std::size_t>(candidate_count_++);
    candidate_id_[k] = c;
    candidate_sign_[k] = lower ? 1.0 : -1.0;
  };

  if (start_kind_ == StartKind::kWorkingSet) {
    if (start_set_.n() != n_ || start_set_.m() != m_) return;
    for (int j = 0; j < n_; ++j) {
      if (start_set_.bound(j) != ActiveSide::kInactive) add_side(j, start_set_.bound(j));
    }
    for (int i = 0; i < m_; ++i) {
      if (start_set_.row(i) != ActiveSide::kInactive && row_norm_[i] > 0.0) add_side(n_ + i, start_set_.row(i));
    }
    return;
  }

  // From a primal point: whatever is (nearly) active there.
  const Scalar tol = 1e3 * settings_.primal_tolerance;
  const auto near = [tol](Scalar value, Scalar bound) {
    return std::isfinite(bound) && std::abs(value - bound) <= tol * std::max(1.0, std::abs(bound));
  };
  for (int j = 0; j < n_; ++j) {
    if (near(primal_guess_[j], lb_[j])) {
      add_side(j, ActiveSide::kLower);
    } else if (near(primal_guess_[j], ub_[j])) {
      add_side(j, ActiveSide::kUpper);
    }
  }
  if (m_ > 0) row_values_.noalias() = rows() * primal_guess_;
  for (int i = 0; i < m_; ++i) {
    if (row_norm_[i] <= 0.0) continue;
    if (near(row_values_[i], row_lb_[i])) {
      add_side(n_ + i, ActiveSide::kLower);
    } else if (near(row_values_[i], row_ub_[i])) {
      add_side(n_ + i, ActiveSide::kUpper);
    }
  }
}

template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::add_warm_start_constraints() noexcept {
  list_warm_start_candidates();
  const int count = candidate_count_;
  const int first_column = q_;
  // The candidates' L^-1 n go into the free basis columns (when they fit),
  // for the preview and then for the appends.
  const bool fits = count <= n_ - q_;
  if (fits) {
    for (int j = 0; j < count; ++j) {
      const auto k = static_cast<std::size_t>(j);
      transform_normal(candidate_id_[k], candidate_sign_[k]);
      candidate_norm_[k] = w_.norm();
      basis_column(first_column + j) = w_;
    }
    if (count >= settings_.stale_warm_start_min_drops && warm_start_is_stale()) return true;
  }
  for (int j = 0; j < count; ++j) {
    const auto k = static_cast<std::size_t>(j);
    if (!fits) {
      try_append(candidate_id_[k], candidate_sign_[k], false, 0.0);
      continue;
    }
    // Column first_column + j is at or after the next basis column q_.
    w_ = basis_column(first_column + j);
    try_append_transformed(candidate_id_[k], candidate_sign_[k], false, 0.0, candidate_norm_[k]);
  }
  return false;
}

template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::warm_start_is_stale() noexcept {
  // With W = L^-1 N of the candidates and the equalities' basis Q_E (e
  // columns), the candidates' multipliers at the minimum on the working
  // set are u = G^-1 h, for the Gram matrix G = W'W - P'P of the parts of
  // W orthogonal to Q_E (P = Q_E'W) and h = b - W'y0 - P'v_E, v_E being
  // the equalities' R_E^-T b_E - Q_E'y0. G = R'R is factorised in
  // candidate order, skipping dependent candidates as the appends would.
  const int e = q_;
  const int count = candidate_count_;
  const ConstMatrixMap W(q_storage_.data() + static_cast<Eigen::Index>(e) * n_, n_, count);
  const ConstMatrixMap QE(q_storage_.data(), n_, e);
  auto& R = preview_r_;
  // G's upper triangle, four dot products at a time.
  for (int j = 0; j < count; ++j) {
    const Scalar* wj = W.col(j).data();
    for (int i = 0; i <= j; i += 4) {
      const auto column = [&W, i, j](int k) { return W.col(std::min(i + k, j)).data(); };
      Scalar sums[4];
      qp_detail::four_dot_products(column(0), column(1), column(2), column(3), wj, 0, n_, sums);
      for (int k = 0; k < 4 && i + k <= j; ++k) R(i + k, j) = sums[k];
    }
    const auto k = static_cast<std::size_t>(j);
    preview_rhs_[j] = signed_bound(candidate_id_[k], candidate_sign_[k]) - W.col(j).dot(y0_);
  }
  if (e > 0) {
    // P is kept below the rows G uses (count + e <= n).
    auto P = preview_r_.block(count, 0, e, count);
    for (int k = 0; k < e; ++k) work_q_[k] = active_rhs_[static_cast<std::size_t>(k)];
    r_storage_.topLeftCorner(e, e).transpose().template triangularView<Eigen::Lower>().solveInPlace(work_q_.head(e));
    work_q_.head(e).noalias() -= QE.transpose() * y0_;
    for (int j = 0; j < count; ++j) {
      P.col(j).noalias() = QE.transpose() * W.col(j);
      for (int i = 0; i <= j; ++i) R(i, j) -= P.col(i).dot(P.col(j));
      preview_rhs_[j] -= P.col(j).dot(work_q_.head(e));
    }
  }
  // G = R'R, column by column in place (accepted candidates move left).
  int size = 0;
  for (int j = 0; j < count; ++j) {
    for (int i = 0; i < size; ++i) {
      Scalar sum = R(preview_candidate_[static_cast<std::size_t>(i)], j);
      for (int l = 0; l < i; ++l) sum -= R(l, i) * z_[l];
      z_[i] = sum / R(i, i);
    }
    const Scalar pivot = R(j, j) - z_.head(size).squaredNorm();
    const Scalar norm_j = candidate_norm_[static_cast<std::size_t>(j)];
    const Scalar threshold =
        std::max(settings_.dependency_tolerance * settings_.dependency_tolerance, qp_detail::kPreviewDependency) *
        norm_j * norm_j;
    if (!(pivot > threshold)) continue;
    R.col(size).head(size) = z_.head(size);
    R(size, size) = std::sqrt(pivot);
    preview_rhs_[size] = preview_rhs_[j];
    preview_candidate_[static_cast<std::size_t>(size)] = j;
    ++size;
  }
  const int stale_drops = std::max(settings_.stale_warm_start_min_drops,
                                   static_cast<int>(std::floor(settings_.stale_warm_start_fraction * size)) + 1);
  if (size < stale_drops) return false;
  // As restore_dual_feasibility() would: drop the most negative multiplier
  // and re-solve, until none is negative or the set counts as stale.
  for (int drops = 0;;) {
    const auto R_used = R.topLeftCorner(size, size);
    preview_u_.head(size) = preview_rhs_.head(size);
    R_used.transpose().template triangularView<Eigen::Lower>().solveInPlace(preview_u_.head(size));
    R_used.template triangularView<Eigen::Upper>().solveInPlace(preview_u_.head(size));
    const int worst = most_negative_multiplier(preview_u_, size, nullptr);
    if (worst < 0) return false;
    if (++drops >= stale_drops) return true;
    // h just loses the entry; R is re-triangularised.
    for (int k = worst; k + 1 < size; ++k) preview_rhs_[k] = preview_rhs_[k + 1];
    qp_detail::remove_triangle_column(R, size, worst, [](int, const Eigen::JacobiRotation<Scalar>&) {});
    --size;
  }
}

template <int kMaxN, int kMaxM>
int ActiveSetQp<kMaxN, kMaxM>::most_violated(Scalar* sign) noexcept {
  const Scalar tol = settings_.primal_tolerance;
  int best = -1;
  Scalar best_violation = 0.0;
  Scalar max_scaled = 0.0;
  const auto consider = [&](int c, Scalar value, Scalar lower, Scalar upper) {
    const Scalar below = lower - value;
    const Scalar above = value - upper;
    if (below > 0.0) {
      const Scalar scaled = below / std::max(1.0, std::abs(lower));
      max_scaled = std::max(max_scaled, scaled);
      if (scaled > tol && side_of_[c] == ActiveSide::kInactive && below > best_violation) {
        best_violation = below;
        best = c;
        *sign = 1.0;
      }
    } else if (above > 0.0) {
      const Scalar scaled = above / std::max(1.0, std::abs(upper));
      max_scaled = std::max(max_scaled, scaled);
      if (scaled > tol && side_of_[c] == ActiveSide::kInactive && above > best_violation) {
        best_violation = above;
        best = c;
        *sign = -1.0;
      }
    }
  };
  for (int j = 0; j < n_; ++j) consider(j, x_[j], lb_[j], ub_[j]);
  if (m_ > 0) {
    // Rows have unit norm, so a row's value moves by at most |x - x_scan_|
    // from the last full scan: a row that was farther than that from both
    // bounds is inside them now and is neither a candidate nor violated.
    Scalar moved = qp_detail::kInf;
    int to_evaluate = m_;
    if (scan_reference_valid_ && !settings_.full_violation_scan) {
      moved = (x_ - x_scan_).norm();
      moved += qp_detail::kScanRoundingMargin * (1.0 + x_scan_norm_ + moved);
      to_evaluate = 0;
      for (int i = 0; i < m_; ++i) {
        scan_rows_[static_cast<std::size_t>(to_evaluate)] = i;
        to_evaluate += row_margin_[i] > moved ? 0 : 1;
      }
    }
    const auto distance_to_bounds = [](Scalar value, Scalar lower, Scalar upper) {
      return std::min(value - lower, upper - value);
    };
    // A full scan (one matrix-vector product) also renews the reference
    // point; row by row pays while at most half the rows are left (with
    // three quarters, more rows were evaluated in all on the shared small
    // sequence, as the margins wear down without renewal).
    rows_scanned_ += to_evaluate;
    if (2 * to_evaluate > m_) {
      rows_scanned_ += m_ - to_evaluate;
      row_values_.noalias() = rows() * x_;
      for (int i = 0; i < m_; ++i) {
        consider(n_ + i, row_values_[i], row_lb_[i], row_ub_[i]);
        row_margin_[i] = distance_to_bounds(row_values_[i], row_lb_[i], row_ub_[i]);
      }
      x_scan_ = x_;
      x_scan_norm_ = x_.norm();
      scan_reference_valid_ = true;
    } else {
      qp_detail::dot_rows(a_storage_.data(), n_, scan_rows_.data(), to_evaluate, x_.data(), row_values_.data());
      for (int k = 0; k < to_evaluate; ++k) {
        const int i = scan_rows_[static_cast<std::size_t>(k)];
        const Scalar value = row_values_[k];
        consider(n_ + i, value, row_lb_[i], row_ub_[i]);
        // Valid for any later x: its distance to x_scan_ is compared
        // against this margin, and |x_later - x| <= |x_later - x_scan_| + moved.
        row_margin_[i] = distance_to_bounds(value, row_lb_[i], row_ub_[i]) - moved;
      }
    }
  }
  last_scan_violation_ = max_scaled;
  last_scan_current_ = true;
  return best;
}

template <int kMaxN, int kMaxM>
typename ActiveSetQp<kMaxN, kMaxM>::Scalar ActiveSetQp<kMaxN, kMaxM>::max_scaled_violation(
    const VectorN& x) noexcept {
  Scalar worst = 0.0;
  const auto consider = [&worst](Scalar value, Scalar lower, Scalar upper) {
    if (lower - value > 0.0) worst = std::max(worst, (lower - value) / std::max(1.0, std::abs(lower)));
    if (value - upper > 0.0) worst = std::max(worst, (value - upper) / std::max(1.0, std::abs(upper)));
  };
  for (int j = 0; j < n_; ++j) consider(x[j], lb_[j], ub_[j]);
  if (m_ > 0) {
    row_values_.noalias() = rows() * x;
    for (int i = 0; i < m_; ++i) consider(row_values_[i], row_lb_[i], row_ub_[i]);
  }
  return worst;
}

template <int kMaxN, int kMaxM>
const typename ActiveSetQp<kMaxN, kMaxM>::Result& ActiveSetQp<kMaxN, kMaxM>::solve() noexcept {
  start_time_s_ = qp_detail::monotonic_seconds();
  iterations_ = 0;
  rows_scanned_ = 0;
  last_scan_current_ = false;
  scan_reference_valid_ = false;
  x_current_ = false;
  refinement_pending_ = false;
  warm_start_dropped_ = false;
  if (!is_set_up()) {
    result_.status = QpStatus::kNotSetUp;
    result_.iterations = 0;
    result_.rows_scanned = 0;
    result_.x_feasible = false;
    result_.x_from_guess = false;
    result_.warm_start_dropped = false;
    result_.solve_time_s = qp_detail::monotonic_seconds() - start_time_s_;
    return result_;
  }

  reset_working_set();
  status_ = QpStatus::kOptimal;
  const bool consistent = prepare_problem();

  // Unconstrained minimum: x0 = -H^-1 g = L^-T y0 with y0 = -L^-1 g.
  y0_ = -g_;
  solve_with_factor(y0_);

  if (!consistent) {
    status_ = QpStatus::kInfeasible;
    solve_on_working_set(true);
    finish();
    return result_;
  }

  add_equalities();
  warm_start_dropped_ = add_warm_start_constraints();
  solve_on_working_set(true);
  if (!restore_dual_feasibility()) {
    finish();
    return result_;
  }

  const Scalar tol_ratio = 1e-12;
  // Whether y_ and u_ come from the factors (solve_on_working_set) rather
  // than from the steps' updates.
  bool from_factors = true;
  const auto resolve_from_factors = [this, &from_factors] {
    solve_on_working_set(true);
    from_factors = true;
    return restore_dual_feasibility();
  };
  for (;;) {
    update_x();
    if (!x_.allFinite()) {
      status_ = QpStatus::kNumericalFailure;
      break;
    }
    Scalar sign = 1.0;
    const int p = most_violated(&sign);
    if (p < 0) {
      if (from_factors) {
        status_ = QpStatus::kOptimal;
        break;
      }
      // The steps' updates carry rounding: the optimum is confirmed on the
      // minimum recomputed from the factors (and refined).
      if (!resolve_from_factors()) break;
      continue;
    }
    if (limit_reached()) break;

    // Bring p in: partial steps drop blocking constraints until the full
    // step makes p active (or no step exists: infeasible).
    transform_normal(p, sign);
    const Scalar norm_w = w_.norm();
    const Scalar rhs_p = signed_bound(p, sign);
    Scalar u_p = 0.0;
    bool added = false;
    bool resolve = false;
    while (!added) {
      const Scalar norm_w2 = orthogonalize(norm_w);
      const bool dependent = !(norm_w2 > settings_.dependency_tolerance * norm_w);
      r_.head(q_) = d_.head(q_);
      r_storage_.topLeftCorner(q_, q_).template triangularView<Eigen::Upper>().solveInPlace(r_.head(q_));

      // Dual step length: the first inequality multiplier to reach zero.
      const Scalar r_scale = q_ > 0 ? r_.head(q_).cwiseAbs().maxCoeff() : 0.0;
      Scalar t_dual = qp_detail::kInf;
      int blocking = -1;
      for (int k = 0; k < q_; ++k) {
        if (active_equality_[k] || !(r_[k] > tol_ratio * r_scale)) continue;
        const Scalar ratio = std::max(u_[k], 0.0) / r_[k];
        if (ratio < t_dual) {
          t_dual = ratio;
          blocking = k;
        }
      }
      // Primal step length: the step that makes p active. The iterate is
      // kept as y = L'x, where p's slack is w'y (w = L^-1 sign n_p), and
      // moves by t w2 (x by t L^-T w2): w2 is orthogonal to the working
      // set's L^-1 n, and w'w2 = |w2|^2.
      Scalar t_primal = qp_detail::kInf;
      if (!dependent) {
        const Scalar slack = w_.dot(y_) - rhs_p;
        t_primal = std::max(-slack, 0.0) / (norm_w2 * norm_w2);
      }
      if (blocking < 0 && !std::isfinite(t_primal)) {
        // Before p is declared unreachable, make sure that its violation
        // is not the updates' rounding.
        if (!from_factors) {
          resolve = true;
          break;
        }
        status_ = QpStatus::kInfeasible;
        break;
      }
      const Scalar t = std::min(t_dual, t_primal);
      const bool full_step = t_primal <= t_dual;
      if (!dependent && t > 0.0) {
        y_.noalias() += t * w2_;
        x_current_ = false;
        last_scan_current_ = false;
      }
      u_.head(q_).noalias() -= t * r_.head(q_);
      u_p += t;
      ++iterations_;
      from_factors = false;
      if (full_step) {
        append(p, sign, lower_of(p) == upper_of(p), u_p, norm_w2);
        added = true;
      } else {
        remove(blocking);
        if (limit_reached()) break;
      }
    }
    if (resolve) {
      if (!resolve_from_factors()) break;
      continue;
    }
    if (!added) break;
    if (!restore_dual_feasibility()) break;
  }
  finish();
  return result_;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::finish() noexcept {
  update_x();
  Result& res = result_;
  res.status = status_;
  res.iterations = iterations_;
  res.rows_scanned = rows_scanned_;
  res.active_count = q_;
  res.warm_start_dropped = warm_start_dropped_;
  res.x = x_;
  res.lambda_bounds.setZero(n_);
  res.lambda_rows.setZero(m_);
  res.working_set.clear(n_, m_);
  for (int k = 0; k < q_; ++k) {
    const int c = active_id_[k];
    const Scalar signed_u = active_sign_[k] * u_[k];
    if (is_bound(c)) {
      res.lambda_bounds[c] = signed_u;
      res.working_set.set_bound(c, side_of_[c]);
    } else {
      res.lambda_rows[c - n_] = signed_u * row_inverse_norm_[c - n_];
      res.working_set.set_row(c - n_, side_of_[c]);
    }
  }

  const Scalar violation = last_scan_current_ ? last_scan_violation_ : max_scaled_violation(x_);
  res.x_feasible = violation <= settings_.primal_tolerance && x_.allFinite();
  res.x_from_guess = false;
  if ((status_ == QpStatus::kIterationLimit || status_ == QpStatus::kTimeLimit) && !res.x_feasible &&
      have_primal_guess_ && max_scaled_violation(primal_guess_) <= settings_.primal_tolerance) {
    res.x = primal_guess_;
    res.x_feasible = true;
    res.x_from_guess = true;
  }

  // Objective and stationarity through the factor: H x = L (L'x).
  const auto L = factor();
  if (!res.x_from_guess) {
    work_n_ = y_;
  } else {
    work_n_.noalias() = L.transpose().template triangularView<Eigen::Upper>() * res.x;
  }
  res.objective = 0.5 * work_n_.squaredNorm() + g_.dot(res.x);
  if (settings_.compute_kkt_residuals) {
    KktResiduals& kkt = res.kkt;
    kkt.primal = res.x_from_guess ? 0.0 : violation;
    z_.noalias() = L.template triangularView<Eigen::Lower>() * work_n_;
    z_ += g_;
    z_ -= res.lambda_bounds;
    kkt.dual = 0.0;
    kkt.complementarity = 0.0;
    for (int k = 0; k < q_; ++k) {
      const int c = active_id_[k];
      const Scalar signed_u = active_sign_[k] * u_[k];
      if (!is_bound(c)) z_.noalias() -= signed_u * rows().row(c - n_).transpose();
      if (!active_equality_[k]) kkt.dual = std::max(kkt.dual, -u_[k]);
      const Scalar slack = active_sign_[k] * normal_dot(c, res.x) - active_rhs_[k];
      kkt.complementarity = std::max(kkt.complementarity, std::abs(u_[k] * slack));
    }
    kkt.stationarity = z_.template lpNorm<Eigen::Infinity>();
  } else {
    res.kkt = KktResiduals{};
  }

  // The next solve starts from here unless the caller says otherwise.
  if (status_ != QpStatus::kNumericalFailure) {
    start_set_ = res.working_set;
    start_kind_ = StartKind::kWorkingSet;
  } else {
    start_kind_ = StartKind::kCold;
  }
  have_primal_guess_ = false;
  res.solve_time_s = qp_detail::monotonic_seconds() - start_time_s_;
}

}  // namespace gpmpc::core
