// Template bodies of CondensedCost (condensed_cost.hpp).
#pragma once

namespace gpmpc::core {

template <int Nq, int N, int Ny>
void CondensedCost<Nq, N, Ny>::accumulate_time_matrices(const Square& w, const RunningSumPolynomial& pc,
                                                        const RunningSumPolynomial& pd, bool with_drift) noexcept {
  horizon_ops::right_multiply<N>(w, pc, scratch_, wa_c_);
  horizon_ops::left_multiply_transpose<N>(pc, wa_c_, scratch_, product_);
  psi_cc_ += product_;
  if (with_drift) {
    horizon_ops::right_multiply<N>(w, pd, scratch_, wa_d_);
    horizon_ops::left_multiply_transpose<N>(pc, wa_d_, scratch_, product_);
    psi_cd_ += product_;
    horizon_ops::left_multiply_transpose<N>(pd, wa_d_, scratch_, product_);
    psi_dd_ += product_;
  }
}

template <int Nq, int N, int Ny>
void CondensedCost<Nq, N, Ny>::form_time_matrices(const HorizonTargets<N, Ny>& targets, int output,
                                                  const EffortWeights<Nq>& weights, bool joint_space,
                                                  double* packed) noexcept {
  const auto idx = static_cast<std::size_t>(output);
  const bool with_drift = !joint_space;
  psi_cc_.setZero();
  psi_cd_.setZero();
  psi_dd_.setZero();
  // Position: ½ w_pos eᵀ Σ⁻¹ e.
  w_ = weights.position_weight * Eigen::Map<const Square>(targets.position_precision[idx]);
  accumulate_time_matrices(w_, polynomials_.position_from_u, polynomials_.position_from_drift, with_drift);
  // Velocity, with its per-step weight multipliers as D W D, D = diag(√s).
  const Horizon root_scale = targets.velocity_weight_scale.col(output).cwiseSqrt();
  w_ = weights.velocity_weight *
       (root_scale.asDiagonal() * Eigen::Map<const Square>(targets.velocity_precision[idx]) * root_scale.asDiagonal());
  accumulate_time_matrices(w_, polynomials_.velocity_from_u, polynomials_.velocity_from_drift, with_drift);

  double* to = packed;
  for (int m = 0; m < N; ++m) {
    for (int l = m; l < N; ++l) {
      if (joint_space) {
        *to++ = psi_cc_(l, m);
      } else {
        *to++ = psi_cc_(l, m);
        *to++ = psi_cd_(l, m);
        *to++ = psi_cd_(m, l);
        *to++ = psi_dd_(l, m);
      }
    }
  }
}

template <int Nq, int N, int Ny>
void CondensedCost<Nq, N, Ny>::add_tracking_block(const TrackedOutputs<Nq, Ny>& out,
                                                  const HorizonTargets<N, Ny>& targets, int pair,
                                                  JointMat& B) const noexcept {
  if (out.joint_space) {
    // J = I: output i is joint i, and only Ψ_cc is there.
    for (int i = 0; i < Ny; ++i) B(i, i) += targets.time_matrices[static_cast<std::size_t>(i)][pair];
    return;
  }
  // Ψ_cc c cᵀ + Ψ_cċ(l,m) c ċᵀ + Ψ_cċ(m,l) ċ cᵀ + Ψ_ċċ ċ ċᵀ = c sᵀ + ċ tᵀ.
  for (int i = 0; i < Ny; ++i) {
    const double* psi =
        targets.time_matrices[static_cast<std::size_t>(i)] + PackedTimeMatrices<N>::kTaskValuesPerPair * pair;
    const JointVec c = out.J.row(i).transpose();
    const JointVec d = out.Jdot.row(i).transpose();
    const JointVec s = psi[0] * c + psi[1] * d;
    const JointVec t = psi[2] * c + psi[3] * d;
    B.noalias() += c * s.transpose();
    B.noalias() += d * t.transpose();
  }
}

template <int Nq, int N, int Ny>
void CondensedCost<Nq, N, Ny>::build(const TrackedOutputs<Nq, Ny>& out, const HorizonTargets<N, Ny>& targets,
                                     const JointVec& qd, const JointMat& M, const JointVec& V,
                                     const EffortWeights<Nq>& weights) noexcept {
  c_ = 0.0;
  free_response(out, dt_, free_position_, free_velocity_);
  const bool with_drift = !out.joint_space;

  // Gradient parts and constant: ψ_c = Σ A_cᵀ W e, ψ_ċ = Σ A_ċᵀ W e over the
  // position and the velocity term, e the free response's error.
  for (int i = 0; i < Ny; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    Horizon e = free_position_.col(i) - Eigen::Map<const Horizon>(targets.position_mean[idx]);
    e.array() -= targets.position_offset[idx];
    we_.noalias() = weights.position_weight * (Eigen::Map<const Square>(targets.position_precision[idx]) * e);
    c_ += 0.5 * e.dot(we_);
    horizon_ops::left_multiply_transpose<N>(polynomials_.position_from_u, we_, tmp_);
    grad_c_.col(i) = tmp_;
    if (with_drift) {
      horizon_ops::left_multiply_transpose<N>(polynomials_.position_from_drift, we_, tmp_);
      grad_d_.col(i) = tmp_;
    }

    const Horizon root_scale = targets.velocity_weight_scale.col(i).cwiseSqrt();
    e = free_velocity_.col(i) - Eigen::Map<const Horizon>(targets.velocity_mean[idx]);
    const Horizon scaled_e = root_scale.cwiseProduct(e);
    we_.noalias() = Eigen::Map<const Square>(targets.velocity_precision[idx]) * scaled_e;
    we_ = weights.velocity_weight * root_scale.cwiseProduct(we_);
    c_ += 0.5 * e.dot(we_);
    horizon_ops::left_multiply_transpose<N>(polynomials_.velocity_from_u, we_, tmp_);
    grad_c_.col(i) += tmp_;
    if (with_drift) {
      horizon_ops::left_multiply_transpose<N>(polynomials_.velocity_from_drift, we_, tmp_);
      grad_d_.col(i) += tmp_;
    }
  }

  // Torque: Σ_k (M u_k + V)ᵀ R (M u_k + V).
  const JointMat mrm = 2.0 * M.transpose() * weights.torque_weight.asDiagonal() * M;
  const JointVec mrv = 2.0 * M.transpose() * weights.torque_weight.asDiagonal() * V;
  c_ += N * V.dot(weights.torque_weight.asDiagonal() * V);

  // Torque rate (the header's Δτ term): block tridiagonal in H; the first
  // step's difference from the last applied torque adds to g and c.
  const bool with_rate = (weights.torque_rate_weight.array() != 0.0).any();
  JointMat mdm = JointMat::Zero();
  JointVec first_rate_gradient = JointVec::Zero();
  if (with_rate) {
    mdm.noalias() = 2.0 * M.transpose() * weights.torque_rate_weight.asDiagonal() * M;
    if (out.has_previous_torque) {
      const JointVec offset = V - out.previous_torque;
      first_rate_gradient.noalias() = 2.0 * M.transpose() * weights.torque_rate_weight.asDiagonal() * offset;
      c_ += offset.dot(weights.torque_rate_weight.asDiagonal() * offset);
    }
  }

  // Joint-velocity damping: ½ w Σ_j |q̇_0 + Δt Σ_{i≤j} u_i|². Block (l, m)
  // gets w Δt² (N − max(l, m)) I; the free joint velocities are
  // q̇_0 + (j+1)Δt d, and gradient block l sums those of the steps j ≥ l.
  const double wd = weights.joint_velocity_damping;
  const double damping = wd * dt_ * dt_;
  JointVec tail_sum = JointVec::Zero();
  for (int l = N - 1; l >= 0; --l) {
    JointVec gl = mrv;
    if (with_drift) {
      for (int i = 0; i < Ny; ++i)
        gl += grad_c_(l, i) * out.J.row(i).transpose() + grad_d_(l, i) * out.Jdot.row(i).transpose();
    } else {
      for (int i = 0; i < Ny; ++i) gl(i) += grad_c_(l, i);
    }
    if (wd != 0.0) {
      const JointVec free_qd = qd + (l + 1) * dt_ * out.acceleration_offset;
      tail_sum += free_qd;
      gl += wd * dt_ * tail_sum;
      c_ += 0.5 * wd * free_qd.squaredNorm();
    }
    if (l == 0) gl += first_rate_gradient;
    g_.template segment<Nq>(l * Nq) = gl;
  }

  // H's lower block triangle, block by block in the packed order of the
  // time matrices (the blocks above it are never written).
  const double regularisation = weights.acceleration_regularisation;
  int pair = 0;
  for (int m = 0; m < N; ++m) {
    for (int l = m; l < N; ++l, ++pair) {
      JointMat B = JointMat::Zero();
      add_tracking_block(out, targets, pair, B);
      B.diagonal().array() += damping * (N - l);
      if (l == m) {
        B += mrm;
        B.diagonal().array() += regularisation;
        if (with_rate) {
          // u_l is in Δτ_l (for l = 0 only with a previous torque) and Δτ_{l+1}.
          const int terms = (l > 0 || out.has_previous_torque ? 1 : 0) + (l < N - 1 ? 1 : 0);
          B += terms * mdm;
        }
      } else if (with_rate && l == m + 1) {
        B -= mdm;
      }
      H_.template block<Nq, Nq>(l * Nq, m * Nq) = B;
    }
  }
}

}  // namespace gpmpc::core
