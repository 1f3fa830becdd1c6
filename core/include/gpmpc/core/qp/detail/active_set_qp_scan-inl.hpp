// Violation-scan phase of ActiveSetQp (active_set_qp.hpp): the search for
// the most violated constraint, which skips the rows that cannot be
// violated, and the plain largest violation of a point.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "gpmpc/core/qp/active_set_qp.hpp"
#include "gpmpc/core/qp/detail/kernels.hpp"

namespace gpmpc::core {

namespace qp_detail {

// Rows skipped by a violation scan keep this relative margin (times
// 1 + |x|) for the rounding of their dot products.
constexpr double kScanRoundingMargin = 1e-12;

}  // namespace qp_detail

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
    Scalar moved = kInf;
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
    // point, without which the margins wear down; row by row pays while
    // at most half the rows are left (README.md, Method).
    rows_scanned_ += to_evaluate;
    if (2 * to_evaluate > m_) {
      rows_scanned_ += m_ - to_evaluate;
      multiply_rows(x_, row_values_);
      for (int i = 0; i < m_; ++i) {
        consider(n_ + i, row_values_[i], row_lb_[i], row_ub_[i]);
        row_margin_[i] = distance_to_bounds(row_values_[i], row_lb_[i], row_ub_[i]);
      }
      x_scan_ = x_;
      x_scan_norm_ = x_.norm();
      scan_reference_valid_ = true;
    } else {
      qp_detail::dot_rows(a_storage_.data(), n_, row_begin_.data(), row_end_.data(), scan_rows_.data(), to_evaluate,
                          x_.data(), row_values_.data());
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
typename ActiveSetQp<kMaxN, kMaxM>::Scalar ActiveSetQp<kMaxN, kMaxM>::max_scaled_violation(const VectorN& x) noexcept {
  Scalar worst = 0.0;
  const auto consider = [&worst](Scalar value, Scalar lower, Scalar upper) {
    if (lower - value > 0.0) worst = std::max(worst, (lower - value) / std::max(1.0, std::abs(lower)));
    if (value - upper > 0.0) worst = std::max(worst, (value - upper) / std::max(1.0, std::abs(upper)));
  };
  for (int j = 0; j < n_; ++j) consider(x[j], lb_[j], ub_[j]);
  if (m_ > 0) {
    multiply_rows(x, row_values_);
    for (int i = 0; i < m_; ++i) consider(row_values_[i], row_lb_[i], row_ub_[i]);
  }
  return worst;
}

}  // namespace gpmpc::core
