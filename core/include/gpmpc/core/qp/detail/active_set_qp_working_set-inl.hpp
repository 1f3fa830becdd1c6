// Working-set phase of ActiveSetQp (active_set_qp.hpp): the factorisation
// L^-1 N = Q R of the working set's normals and its updates (append,
// remove), the manifold minimum on the working set with its refinement,
// and the removal of negative multipliers.
#pragma once

#include <algorithm>
#include <cmath>

#include "gpmpc/core/qp/active_set_qp.hpp"
#include "gpmpc/core/qp/detail/kernels.hpp"

namespace gpmpc::core {

namespace qp_detail {

// Working-set residuals (relative) above which the manifold minimum is refined.
constexpr double kRefinementThreshold = 1e-14;
// A Gram-Schmidt pass that leaves less than this fraction of a vector's
// norm is repeated.
constexpr double kReorthogonalizeBelow = 0.7071067811865476;

}  // namespace qp_detail

template <int kMaxN, int kMaxM>
typename ActiveSetQp<kMaxN, kMaxM>::Scalar ActiveSetQp<kMaxN, kMaxM>::normal_dot(int c,
                                                                                 const VectorN& v) const noexcept {
  if (is_bound(c)) return v[c];
  const auto i = static_cast<std::size_t>(c - n_);
  const Scalar* row = a_storage_.data() + static_cast<Eigen::Index>(c - n_) * n_;
  return qp_detail::dot(row, v.data(), row_begin_[i], row_end_[i]);
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::multiply_rows(const VectorN& x, VectorM& out) const noexcept {
  for (int i = 0; i < m_; ++i) {
    const Scalar* row = a_storage_.data() + static_cast<Eigen::Index>(i) * n_;
    out[i] =
        qp_detail::dot(row, x.data(), row_begin_[static_cast<std::size_t>(i)], row_end_[static_cast<std::size_t>(i)]);
  }
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::reset_working_set() noexcept {
  working_set_size_ = 0;
  std::fill(side_of_.begin(), side_of_.begin() + n_ + m_, ActiveSide::kInactive);
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::transform_normal(int c, Scalar sign) noexcept {
  // The normal is zero before its first column (a bound's e_c before c, a
  // row before its span), and so is L^-1 of it: solve only the trailing
  // block from there.
  w_.setZero();
  int first = c;
  if (is_bound(c)) {
    w_[c] = sign;
  } else {
    const auto i = static_cast<std::size_t>(c - n_);
    const Scalar* row = a_storage_.data() + static_cast<Eigen::Index>(c - n_) * n_;
    first = row_begin_[i];
    for (int j = first; j < row_end_[i]; ++j) w_[j] = sign * row[j];
  }
  if (first >= n_) return;
  const Eigen::Index corner = static_cast<Eigen::Index>(first) * n_ + first;
  qp_detail::solve_lower_in_place(factor_storage_.data() + corner, n_, inverse_diagonal_.data() + first, n_ - first,
                                  w_.data() + first);
}

template <int kMaxN, int kMaxM>
typename ActiveSetQp<kMaxN, kMaxM>::Scalar ActiveSetQp<kMaxN, kMaxM>::orthogonalize(Scalar norm_w) noexcept {
  const int size = working_set_size_;
  w2_ = w_;
  if (size == 0) return w2_.norm();
  if (size >= n_) {
    d_.head(size).noalias() = basis().transpose() * w_;
    w2_.setZero();
    return 0.0;
  }
  const auto Q = basis();
  // Classical Gram-Schmidt, with a second pass only when the first one
  // cancelled much of w ("twice is enough"; the test of Daniel, Gragg,
  // Kaufman and Stewart, 1976): the remainder is then orthogonal to the
  // basis to working precision.
  d_.head(size).noalias() = Q.transpose() * w2_;
  w2_.noalias() -= Q * d_.head(size);
  Scalar norm_w2 = w2_.norm();
  if (norm_w2 < qp_detail::kReorthogonalizeBelow * norm_w) {
    work_q_.head(size).noalias() = Q.transpose() * w2_;
    w2_.noalias() -= Q * work_q_.head(size);
    d_.head(size) += work_q_.head(size);
    norm_w2 = w2_.norm();
  }
  return norm_w2;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::append(int c, Scalar sign, bool equality, Scalar multiplier, Scalar norm_w2) noexcept {
  const int k = working_set_size_;
  basis_column(k) = w2_ * (1.0 / norm_w2);
  basis_triangle_.col(k).head(k) = d_.head(k);
  basis_triangle_(k, k) = norm_w2;
  active_id_[k] = c;
  active_sign_[k] = sign;
  active_rhs_[k] = signed_bound(c, sign);
  active_equality_[k] = equality;
  u_[k] = multiplier;
  side_of_[c] = equality ? ActiveSide::kEquality : (sign > 0.0 ? ActiveSide::kLower : ActiveSide::kUpper);
  ++working_set_size_;
}

template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::try_append(int c, Scalar sign, bool equality, Scalar multiplier) noexcept {
  if (working_set_size_ >= n_) return false;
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
  const int size = working_set_size_;
  side_of_[active_id_[k]] = ActiveSide::kInactive;
  for (int j = k; j + 1 < size; ++j) {
    active_id_[j] = active_id_[j + 1];
    active_sign_[j] = active_sign_[j + 1];
    active_rhs_[j] = active_rhs_[j + 1];
    active_equality_[j] = active_equality_[j + 1];
    u_[j] = u_[j + 1];
  }
  // The basis turns with R, so that basis * R is still L^-1 N.
  MatrixMap Q(basis_storage_.data(), n_, size);
  qp_detail::remove_triangle_column(
      basis_triangle_, size, k,
      [&Q](int j, const Eigen::JacobiRotation<Scalar>& rotation) { Q.applyOnTheRight(j, j + 1, rotation); });
  --working_set_size_;
  // Keep R's diagonal positive: flip the sign of a column pair if needed.
  for (int j = k; j < working_set_size_; ++j) {
    if (basis_triangle_(j, j) < 0.0) {
      basis_triangle_.row(j).segment(j, working_set_size_ - j) *= -1.0;
      Q.col(j) *= -1.0;
    }
  }
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::solve_on_working_set(bool with_x) noexcept {
  const int size = working_set_size_;
  if (size == 0) {
    y_ = y0_;
  } else {
    // With L^-1 N = Q R: v = R^-T b - Q'y0, u = R^-1 v, y = y0 + Q v.
    const auto Q = basis();
    const auto R = basis_triangle_.topLeftCorner(size, size);
    for (int k = 0; k < size; ++k) v_[k] = active_rhs_[k];
    R.transpose().template triangularView<Eigen::Lower>().solveInPlace(v_.head(size));
    v_.head(size).noalias() -= Q.transpose() * y0_;
    u_.head(size) = v_.head(size);
    R.template triangularView<Eigen::Upper>().solveInPlace(u_.head(size));
    y_ = y0_;
    y_.noalias() += Q * v_.head(size);
  }
  x_current_ = false;
  last_scan_current_ = false;
  refinement_pending_ = size > 0;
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
  const int size = working_set_size_;
  const auto R = basis_triangle_.topLeftCorner(size, size);
  int active_rows = 0;
  for (int k = 0; k < size; ++k) {
    if (!is_bound(active_id_[k])) scan_rows_[static_cast<std::size_t>(active_rows++)] = active_id_[k] - n_;
  }
  qp_detail::dot_rows(a_storage_.data(), n_, row_begin_.data(), row_end_.data(), scan_rows_.data(), active_rows,
                      x_.data(), work_n_.data());
  Scalar worst = 0.0;
  for (int k = 0, row = 0; k < size; ++k) {
    const int c = active_id_[k];
    const Scalar value = is_bound(c) ? x_[c] : work_n_[row++];
    work_q_[k] = active_rhs_[k] - active_sign_[k] * value;
    worst = std::max(worst, std::abs(work_q_[k]) / std::max(1.0, std::abs(active_rhs_[k])));
  }
  if (!(worst > qp_detail::kRefinementThreshold)) return;
  R.transpose().template triangularView<Eigen::Lower>().solveInPlace(work_q_.head(size));
  y_.noalias() += basis() * work_q_.head(size);
  R.template triangularView<Eigen::Upper>().solveInPlace(work_q_.head(size));
  u_.head(size) += work_q_.head(size);
  x_ = y_;
  solve_with_factor_transpose(x_);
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
    const int worst = most_negative_multiplier(u_, working_set_size_, active_equality_.data());
    if (worst < 0) break;
    if (limit_reached()) return false;
    remove(worst);
    ++iterations_;
    solve_on_working_set(false);
  }
  for (int k = 0; k < working_set_size_; ++k) {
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

}  // namespace gpmpc::core
