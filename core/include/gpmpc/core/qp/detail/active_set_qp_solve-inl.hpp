// Solve phase of ActiveSetQp (active_set_qp.hpp): solve() and its main
// loop (the dual steps that bring violated constraints in), the limits,
// and the result with its multipliers and KKT residuals.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>

#include "gpmpc/core/qp/active_set_qp.hpp"

namespace gpmpc::core {

namespace qp_detail {

// An entry of the dual step direction r blocks a step only above this
// fraction of r's largest entry.
constexpr double kBlockingRatio = 1e-12;

inline double monotonic_seconds() noexcept {
  using Clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

}  // namespace qp_detail

// Normalises the row bounds and catches what needs no iteration to be
// declared infeasible: crossed bounds, and zero rows whose bounds exclude 0.
template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::prepare_problem() noexcept {
  bool infeasible = false;
  const Scalar tol = settings_.primal_tolerance;
  for (int j = 0; j < n_; ++j) {
    if (lb_[j] > ub_[j] || lb_[j] == kInf || ub_[j] == -kInf) infeasible = true;
  }
  for (int i = 0; i < m_; ++i) {
    const Scalar norm = row_norm_[i];
    if (lba_[i] > uba_[i] || lba_[i] == kInf || uba_[i] == -kInf) {
      infeasible = true;
    }
    if (norm > 0.0) {
      row_lb_[i] = lba_[i] * row_inverse_norm_[i];
      row_ub_[i] = uba_[i] * row_inverse_norm_[i];
    } else {
      // A zero row constrains nothing but its own bounds.
      if (lba_[i] > tol * std::max(1.0, std::abs(lba_[i])) || uba_[i] < -tol * std::max(1.0, std::abs(uba_[i]))) {
        infeasible = true;
      }
      row_lb_[i] = -kInf;
      row_ub_[i] = kInf;
    }
  }
  return !infeasible;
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
const typename ActiveSetQp<kMaxN, kMaxM>::Result& ActiveSetQp<kMaxN, kMaxM>::solve() noexcept {
  begin_solve();
  if (!is_set_up()) {
    finish_not_set_up();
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
  } else {
    add_equalities();
    warm_start_dropped_ = add_warm_start_constraints();
    solve_on_working_set(true);
    if (restore_dual_feasibility()) iterate();
  }
  finish();
  return result_;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::begin_solve() noexcept {
  start_time_s_ = qp_detail::monotonic_seconds();
  iterations_ = 0;
  rows_scanned_ = 0;
  last_scan_current_ = false;
  scan_reference_valid_ = false;
  x_current_ = false;
  refinement_pending_ = false;
  warm_start_dropped_ = false;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::finish_not_set_up() noexcept {
  result_.status = QpStatus::kNotSetUp;
  result_.iterations = 0;
  result_.rows_scanned = 0;
  result_.x_feasible = false;
  result_.x_from_guess = false;
  result_.warm_start_dropped = false;
  result_.solve_time_s = qp_detail::monotonic_seconds() - start_time_s_;
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::iterate() noexcept {
  from_factors_ = true;
  for (;;) {
    update_x();
    if (!x_.allFinite()) {
      status_ = QpStatus::kNumericalFailure;
      return;
    }
    Scalar sign = 1.0;
    const int p = most_violated(&sign);
    if (p < 0) {
      if (from_factors_) {
        status_ = QpStatus::kOptimal;
        return;
      }
      // The steps' updates carry rounding: the optimum is confirmed on the
      // minimum recomputed from the factors (and refined).
      if (!resolve_from_factors()) return;
      continue;
    }
    if (limit_reached()) return;
    switch (bring_in(p, sign)) {
      case Entry::kAdded:
        if (!restore_dual_feasibility()) return;
        break;
      case Entry::kRecheck:
        if (!resolve_from_factors()) return;
        break;
      case Entry::kStopped: return;
    }
  }
}

template <int kMaxN, int kMaxM>
typename ActiveSetQp<kMaxN, kMaxM>::Entry ActiveSetQp<kMaxN, kMaxM>::bring_in(int p, Scalar sign) noexcept {
  transform_normal(p, sign);
  const Scalar norm_w = w_.norm();
  const Scalar rhs_p = signed_bound(p, sign);
  Scalar u_p = 0.0;
  for (;;) {
    const Scalar norm_w2 = orthogonalize(norm_w);
    const bool dependent = !(norm_w2 > settings_.dependency_tolerance * norm_w);
    int blocking = -1;
    const Scalar t_dual = dual_step_length(&blocking);
    const Scalar t_primal = dependent ? kInf : primal_step_length(rhs_p, norm_w2);
    if (blocking < 0 && !std::isfinite(t_primal)) {
      // Before p is declared unreachable, make sure that its violation
      // is not the updates' rounding.
      if (!from_factors_) return Entry::kRecheck;
      status_ = QpStatus::kInfeasible;
      return Entry::kStopped;
    }
    const Scalar t = std::min(t_dual, t_primal);
    take_step(t, dependent);
    u_p += t;
    if (t_primal <= t_dual) {
      append(p, sign, lower_of(p) == upper_of(p), u_p, norm_w2);
      return Entry::kAdded;
    }
    remove(blocking);
    if (limit_reached()) return Entry::kStopped;
  }
}

template <int kMaxN, int kMaxM>
typename ActiveSetQp<kMaxN, kMaxM>::Scalar ActiveSetQp<kMaxN, kMaxM>::dual_step_length(int* blocking) noexcept {
  const int size = working_set_size_;
  r_.head(size) = d_.head(size);
  basis_triangle_.topLeftCorner(size, size).template triangularView<Eigen::Upper>().solveInPlace(r_.head(size));
  const Scalar r_scale = size > 0 ? r_.head(size).cwiseAbs().maxCoeff() : 0.0;
  Scalar t_dual = kInf;
  *blocking = -1;
  for (int k = 0; k < size; ++k) {
    if (active_equality_[k] || !(r_[k] > qp_detail::kBlockingRatio * r_scale)) continue;
    const Scalar ratio = std::max(u_[k], 0.0) / r_[k];
    if (ratio < t_dual) {
      t_dual = ratio;
      *blocking = k;
    }
  }
  return t_dual;
}

template <int kMaxN, int kMaxM>
typename ActiveSetQp<kMaxN, kMaxM>::Scalar ActiveSetQp<kMaxN, kMaxM>::primal_step_length(
    Scalar rhs_p, Scalar norm_w2) const noexcept {
  // The iterate is kept as y = L'x, where p's slack is w'y (w = L^-1 sign
  // n_p), and moves by t w2 (x by t L^-T w2): w2 is orthogonal to the
  // working set's L^-1 n, and w'w2 = |w2|^2.
  const Scalar slack = w_.dot(y_) - rhs_p;
  return std::max(-slack, 0.0) / (norm_w2 * norm_w2);
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::take_step(Scalar t, bool dependent) noexcept {
  if (!dependent && t > 0.0) {
    y_.noalias() += t * w2_;
    x_current_ = false;
    last_scan_current_ = false;
  }
  u_.head(working_set_size_).noalias() -= t * r_.head(working_set_size_);
  ++iterations_;
  from_factors_ = false;
}

template <int kMaxN, int kMaxM>
bool ActiveSetQp<kMaxN, kMaxM>::resolve_from_factors() noexcept {
  solve_on_working_set(true);
  from_factors_ = true;
  return restore_dual_feasibility();
}

template <int kMaxN, int kMaxM>
void ActiveSetQp<kMaxN, kMaxM>::finish() noexcept {
  update_x();
  Result& res = result_;
  res.status = status_;
  res.iterations = iterations_;
  res.rows_scanned = rows_scanned_;
  res.active_count = working_set_size_;
  res.warm_start_dropped = warm_start_dropped_;
  res.x = x_;
  res.lambda_bounds.setZero(n_);
  res.lambda_rows.setZero(m_);
  res.working_set.clear(n_, m_);
  for (int k = 0; k < working_set_size_; ++k) {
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
    for (int k = 0; k < working_set_size_; ++k) {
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
