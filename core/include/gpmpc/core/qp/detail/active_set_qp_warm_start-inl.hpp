// Warm-start phase of ActiveSetQp (active_set_qp.hpp): the start requests
// (warm_start(), warm_start_from_primal(), cold_start()), the list of the
// start's constraints, the preview of their multipliers that judges a
// stale start, and the appends that build the starting working set.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "gpmpc/core/qp/active_set_qp.hpp"
#include "gpmpc/core/qp/detail/kernels.hpp"

namespace gpmpc::core {

namespace qp_detail {

// The warm start preview counts a candidate as dependent below this
// squared relative residual: its Gram matrix resolves no finer.
constexpr double kPreviewDependency = 1e-12;

}  // namespace qp_detail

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
  if (m_ > 0) multiply_rows(primal_guess_, row_values_);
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
  const int first_column = working_set_size_;
  // The candidates' L^-1 n go into the free basis columns (when they fit),
  // for the preview and then for the appends.
  const bool fits = count <= n_ - working_set_size_;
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
    // Column first_column + j is at or after the next free basis column.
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
  const int e = working_set_size_;
  const int count = candidate_count_;
  const ConstMatrixMap W(basis_storage_.data() + static_cast<Eigen::Index>(e) * n_, n_, count);
  const ConstMatrixMap QE(basis_storage_.data(), n_, e);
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
    basis_triangle_.topLeftCorner(e, e).transpose().template triangularView<Eigen::Lower>().solveInPlace(
        work_q_.head(e));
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

}  // namespace gpmpc::core
