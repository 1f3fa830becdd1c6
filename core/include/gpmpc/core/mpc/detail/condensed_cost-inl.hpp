// Template bodies of CondensedCost (condensed_cost.hpp).
#pragma once

namespace gpmpc::core {

template <int Nq, int N, int Ny>
void CondensedCost<Nq, N, Ny>::accumulate(const Square& w, const Horizon& e, const RunningSumPolynomial& pc,
                                          const RunningSumPolynomial& pd, bool with_drift) noexcept {
  horizon_ops::right_multiply<N>(w, pc, scratch_, wa_c_);
  horizon_ops::left_multiply_transpose<N>(pc, wa_c_, scratch_, product_);
  psi_cc_ += product_;
  we_.noalias() = w * e;
  horizon_ops::left_multiply_transpose<N>(pc, we_, tmp_);
  grad_c_ += tmp_;
  c_ += 0.5 * e.dot(we_);
  if (with_drift) {
    horizon_ops::right_multiply<N>(w, pd, scratch_, wa_d_);
    horizon_ops::left_multiply_transpose<N>(pc, wa_d_, scratch_, product_);
    psi_cd_ += product_;
    horizon_ops::left_multiply_transpose<N>(pd, wa_d_, scratch_, product_);
    psi_dd_ += product_;
    horizon_ops::left_multiply_transpose<N>(pd, we_, tmp_);
    grad_d_ += tmp_;
  }
}

template <int Nq, int N, int Ny>
void CondensedCost<Nq, N, Ny>::build(const TrackedOutputs<Nq, Ny>& out, const HorizonTargets<N, Ny>& targets,
                                     const JointVec& qd, const JointMat& M, const JointVec& V,
                                     const EffortWeights<Nq>& weights) noexcept {
  H_.setZero();
  g_.setZero();
  c_ = 0.0;
  free_response(out, dt_, free_position_, free_velocity_);
  const bool with_drift = !out.joint_space;

  for (int i = 0; i < Ny; ++i) {
    psi_cc_.setZero();
    psi_cd_.setZero();
    psi_dd_.setZero();
    grad_c_.setZero();
    grad_d_.setZero();
    const auto idx = static_cast<std::size_t>(i);

    // Position: ½ w_pos eᵀ Σ⁻¹ e with e = Y_free − x̄.
    w_ = weights.position_weight * Eigen::Map<const Square>(targets.position_precision[idx]);
    Horizon e = free_position_.col(i) - Eigen::Map<const Horizon>(targets.position_mean[idx]);
    e.array() -= targets.position_offset[idx];
    accumulate(w_, e, polynomials_.position_from_u, polynomials_.position_from_drift, with_drift);

    // Velocity, with its per-step weight multipliers as D W D, D = diag(√s).
    const Horizon root_scale = targets.velocity_weight_scale.col(i).cwiseSqrt();
    w_ =
        weights.velocity_weight *
        (root_scale.asDiagonal() * Eigen::Map<const Square>(targets.velocity_precision[idx]) * root_scale.asDiagonal());
    e = free_velocity_.col(i) - Eigen::Map<const Horizon>(targets.velocity_mean[idx]);
    accumulate(w_, e, polynomials_.velocity_from_u, polynomials_.velocity_from_drift, with_drift);

    // Scatter: block (l, m) += Ψ_cc cᵀc + Ψ_cd cᵀċ + Ψ_cdᵀ ċᵀc + Ψ_dd ċᵀċ,
    // gradient block l += ψ_c cᵀ + ψ_d ċᵀ (c, ċ: row i of J, J̇).
    if (out.joint_space) {
      for (int m = 0; m < N; ++m)
        for (int l = 0; l <= m; ++l) H_(l * Nq + i, m * Nq + i) += psi_cc_(l, m);
      for (int l = 0; l < N; ++l) g_(l * Nq + i) += grad_c_(l);
    } else {
      const JointVec row_c = out.J.row(i).transpose();
      const JointVec row_d = out.Jdot.row(i).transpose();
      const JointMat cc = row_c * row_c.transpose();
      const JointMat cd = row_c * row_d.transpose();
      const JointMat dd = row_d * row_d.transpose();
      for (int m = 0; m < N; ++m) {
        for (int l = 0; l <= m; ++l) {
          H_.template block<Nq, Nq>(l * Nq, m * Nq) +=
              psi_cc_(l, m) * cc + psi_cd_(l, m) * cd + psi_cd_(m, l) * cd.transpose() + psi_dd_(l, m) * dd;
        }
      }
      for (int l = 0; l < N; ++l) g_.template segment<Nq>(l * Nq) += grad_c_(l) * row_c + grad_d_(l) * row_d;
    }
  }

  // Torque: Σ_k (M u_k + V)ᵀ R (M u_k + V).
  const JointMat mrm = 2.0 * M.transpose() * weights.torque_weight.asDiagonal() * M;
  const JointVec mrv = 2.0 * M.transpose() * weights.torque_weight.asDiagonal() * V;
  for (int l = 0; l < N; ++l) {
    H_.template block<Nq, Nq>(l * Nq, l * Nq) += mrm;
    g_.template segment<Nq>(l * Nq) += mrv;
  }
  c_ += N * V.dot(weights.torque_weight.asDiagonal() * V);

  // Joint-velocity damping: ½ w Σ_j |q̇_0 + Δt Σ_{i≤j} u_i|².
  const double wd = weights.joint_velocity_damping;
  if (wd != 0.0) {
    for (int m = 0; m < N; ++m) {
      const double hlm = wd * dt_ * dt_;
      for (int l = 0; l <= m; ++l)
        for (int k = 0; k < Nq; ++k) H_(l * Nq + k, m * Nq + k) += hlm * (N - m);
    }
    // Free joint velocities q̇_0 + (j+1)Δt d; gradient block l sums those of
    // the steps j ≥ l.
    JointVec tail_sum = JointVec::Zero();
    for (int l = N - 1; l >= 0; --l) {
      const JointVec free_qd = qd + (l + 1) * dt_ * out.acceleration_offset;
      tail_sum += free_qd;
      g_.template segment<Nq>(l * Nq) += wd * dt_ * tail_sum;
      c_ += 0.5 * wd * free_qd.squaredNorm();
    }
  }
  H_.diagonal().array() += weights.acceleration_regularisation;

  // Only the upper triangle was accumulated off the block diagonal: mirror.
  for (int col = 0; col < kNu; ++col)
    for (int row = col + 1; row < kNu; ++row) H_(row, col) = H_(col, row);
}

}  // namespace gpmpc::core
