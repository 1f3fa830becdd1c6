// The condensed GP-MPC objective ½ UᵀHU + gᵀU + c over U = [q̈_0; …; q̈_{N-1}].
//
//   J(U) = Σ_i ½ w_pos (Y_i − x̄_i)ᵀ Σ_i⁻¹ (Y_i − x̄_i)        GP position NLL
//        + Σ_i ½ w_vel (Ẏ_i − ẋ̄_i)ᵀ Σ'_i⁻¹ (Ẏ_i − ẋ̄_i)     GP velocity NLL
//        + Σ_k τ_kᵀ R_τ τ_k,   τ_k = M u_k + V                  torque
//        + Σ_k Δτ_kᵀ R_Δ Δτ_k, Δτ_k = τ_k − τ_{k−1}            torque rate
//        + Σ_k ½ w_qd |q̇_{k+1}|²                                joint-velocity damping
//        + ½ ε |U|²                                             regularisation
//
// where the plant accelerates by u_k + d (d = TrackedOutputs::
// acceleration_offset, zero unless a disturbance is estimated): the
// predictions see u_k + d, the torque only the commanded u_k.
//
// (As written above, the torque term carries no ½, so it enters H as
// 2 MᵀR_τM while the GP terms enter as SᵀΣ⁻¹S; so does the rate term.)
// With M and V frozen, Δτ_k = M (u_k − u_{k−1}) for k ≥ 1, and Δτ_0 =
// M u_0 + V − τ_{−1} from the torque applied over the last period
// (TrackedOutputs::previous_torque; without one, the k = 0 term is left
// out): H gains the block tridiagonal 2 MᵀR_ΔM ⊗ DᵀD of the difference
// matrix D, the problem keeps its size. Y_i, Ẏ_i are the
// predicted tracked output i over the horizon (horizon_prediction.hpp),
// x̄_i, ẋ̄_i and Σ⁻¹ the GP schedule's window for this step. M and V are
// frozen at the current state.
//
// The damping term matters for redundant arms: with fewer tracked
// coordinates than joints the tracking terms do not see the null space, the
// arm drifts along it, and with zero torque cost H is singular without it
// (or ε).
//
// Structure. Each tracked output i adds to H the Kronecker sum
//   Σ_{p,q ∈ {c,ċ}} Ψ_i,pq ⊗ r_p r_qᵀ,   Ψ_i,pq = Σ_{pos,vel} A_pᵀ W A_q,
// with r_c, r_ċ its rows of J and J̇, and A the prediction's Toeplitz
// matrices (horizon_prediction.hpp). The N×N time matrices Ψ depend on the
// GP window and the weights alone, not on the state: form_time_matrices()
// makes them once per schedule step (GpMpc does it at construction, with
// the running-sum structure, O(N²) each), and build() only combines them
// with this state's joint factors, block by block, in one pass over H:
// O(N² Nq² Ny). The gradient needs W e for this state's free-response
// error e: O(N²) per output. No heap allocation after construction.
#pragma once

#include <array>

#include <Eigen/Core>

#include "gpmpc/core/memory/prefault.hpp"
#include "gpmpc/core/mpc/horizon_prediction.hpp"

namespace gpmpc::core {

// The tracked outputs at the current state, linearised for the horizon.
template <int Nq, int Ny>
struct TrackedOutputs {
  Eigen::Matrix<double, Ny, 1> y;        // y_0 (rad or m)
  Eigen::Matrix<double, Ny, 1> ydot;     // ẏ_0 = J q̇_0
  Eigen::Matrix<double, Ny, Nq> J;       // ∂y/∂q
  Eigen::Matrix<double, Ny, Nq> Jdot;    // dJ/dt at the current state
  Eigen::Matrix<double, Ny, 1> Jdot_qd;  // J̇ q̇_0 (m/s² or rad/s²)
  // A constant joint acceleration added to every planned u_k by the plant
  // (the disturbance estimate of offset-free MPC); zero for the plain method.
  Eigen::Matrix<double, Nq, 1> acceleration_offset = Eigen::Matrix<double, Nq, 1>::Zero();
  // The torque applied over the last period, τ_{−1} of the torque-rate term.
  Eigen::Matrix<double, Nq, 1> previous_torque = Eigen::Matrix<double, Nq, 1>::Zero();
  bool has_previous_torque = false;
  // y = q (joint-space tracking): J = I, J̇ = 0. Takes a cheaper path.
  bool joint_space = false;

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

// Pointers into the GP schedule's window of this step, per tracked output.
template <int N, int Ny>
struct HorizonTargets {
  std::array<const double*, Ny> position_mean{};       // N
  std::array<const double*, Ny> position_precision{};  // N×N, column-major
  std::array<const double*, Ny> velocity_mean{};       // N
  std::array<const double*, Ny> velocity_precision{};  // N×N
  // Added to the position mean (e.g. 2π multiples for a continuous joint).
  std::array<double, Ny> position_offset{};
  // Per horizon step and output, a multiplier of the velocity weight (the
  // paper's ×100 where the mean leaves a task-space limit); 1 otherwise.
  Eigen::Matrix<double, N, Ny> velocity_weight_scale = Eigen::Matrix<double, N, Ny>::Ones();
  // The packed time matrices of these precisions, scales and weights
  // (CondensedCost::form_time_matrices), per output.
  std::array<const double*, Ny> time_matrices{};
};

// The layout of one output's time matrices: the pairs l ≥ m of horizon
// steps in column order (m = 0 … N−1, then l = m … N−1), each pair
// [Ψ_cc(l,m), Ψ_cċ(l,m), Ψ_cċ(m,l), Ψ_ċċ(l,m)] in task space and Ψ_cc(l,m)
// alone in joint space (J = I, J̇ = 0). The order is the order in which
// build() fills H's lower block triangle, so it reads them as one stream.
template <int N>
struct PackedTimeMatrices {
  static constexpr int kPairs = N * (N + 1) / 2;
  static constexpr int kTaskValuesPerPair = 4;
  static constexpr int size(bool joint_space) noexcept { return joint_space ? kPairs : kTaskValuesPerPair * kPairs; }
};

template <int Nq>
struct EffortWeights {
  double position_weight = 1.0;                                                            // w_pos
  double velocity_weight = 1.0;                                                            // w_vel
  Eigen::Matrix<double, Nq, 1> torque_weight = Eigen::Matrix<double, Nq, 1>::Zero();       // diag R_τ, 1/(N·m)²
  Eigen::Matrix<double, Nq, 1> torque_rate_weight = Eigen::Matrix<double, Nq, 1>::Zero();  // diag R_Δ, 1/(N·m)²
  double joint_velocity_damping = 0.0;                                                     // w_qd, 1/(rad/s)²
  double acceleration_regularisation = 0.0;                                                // ε, 1/(rad/s²)²
};

template <int Nq, int N, int Ny>
class CondensedCost {
 public:
  static constexpr int kNu = Nq * N;
  using HMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;  // kNu × kNu, sized once
  using UVector = Eigen::Matrix<double, Eigen::Dynamic, 1>;               // kNu, sized once
  using Horizon = Eigen::Matrix<double, N, 1>;
  using Square = Eigen::Matrix<double, N, N>;
  using JointVec = Eigen::Matrix<double, Nq, 1>;
  using JointMat = Eigen::Matrix<double, Nq, Nq>;

  explicit CondensedCost(double dt) : dt_(dt), polynomials_(dt), H_(kNu, kNu), g_(kNu) {
    // Built on every step: its pages mapped now (memory/prefault.hpp).
    H_.setZero();
    g_.setZero();
    prefault(H_);
    prefault(g_);
  }

  // Forms H, g and c for the current state from targets, whose
  // time_matrices must be those of its precisions, scales and weights.
  // Allocation-free.
  void build(const TrackedOutputs<Nq, Ny>& out, const HorizonTargets<N, Ny>& targets, const JointVec& qd,
             const JointMat& M, const JointVec& V, const EffortWeights<Nq>& w) noexcept;

  // Output `output`'s time matrices of targets (its precisions and velocity
  // weight scales, w's position and velocity weights) into packed,
  // PackedTimeMatrices<N>::size(joint_space) values. Allocation-free.
  void form_time_matrices(const HorizonTargets<N, Ny>& targets, int output, const EffortWeights<Nq>& w,
                          bool joint_space, double* packed) noexcept;

  // H is symmetric and only its lower triangle is kept (what ActiveSetQp
  // reads): read it as H().selfadjointView<Eigen::Lower>(). Above the
  // diagonal blocks it holds zeros, inside them their upper halves.
  const HMatrix& H() const noexcept { return H_; }
  const UVector& g() const noexcept { return g_; }
  double c() const noexcept { return c_; }
  double dt() const noexcept { return dt_; }
  // The outputs' free response of the last build(), N × Ny (the limit rows'
  // bounds need it too).
  const Eigen::Matrix<double, N, Ny>& free_position() const noexcept { return free_position_; }
  const HorizonPolynomials& polynomials() const noexcept { return polynomials_; }

  // Free responses of the outputs (U = 0, the plant still accelerating by
  // d) over the horizon, N × Ny. With d constant, Σ_{r≤j} α_r = ½t²,
  // Σ β_r = Δt³ j(j+1)(2j+1)/12, Σ γ_r = t, Σ δ_r = Δt² j(j+1)/2, t = (j+1)Δt.
  static void free_response(const TrackedOutputs<Nq, Ny>& out, double dt, Eigen::Matrix<double, N, Ny>& position,
                            Eigen::Matrix<double, N, Ny>& velocity) noexcept {
    const Eigen::Matrix<double, Ny, 1> jd = out.J * out.acceleration_offset;
    const Eigen::Matrix<double, Ny, 1> jdot_d = out.Jdot * out.acceleration_offset;
    for (int j = 0; j < N; ++j) {
      const double t = (j + 1) * dt;
      const double jj = j;
      position.row(j) = (out.y + t * out.ydot + 0.5 * t * t * (out.Jdot_qd + jd) +
                         dt * dt * dt * jj * (jj + 1) * (2 * jj + 1) / 12.0 * jdot_d)
                            .transpose();
      velocity.row(j) = (out.ydot + t * (out.Jdot_qd + jd) + dt * dt * jj * (jj + 1) / 2.0 * jdot_d).transpose();
    }
  }

  // The outputs predicted for plan U (kNu), N × Ny: the free response plus
  // Σ_{i≤j} (α c + β ċ) u_i, and the same for the velocities.
  static void predict(const TrackedOutputs<Nq, Ny>& out, const Eigen::Ref<const Eigen::VectorXd>& U, double dt,
                      Eigen::Matrix<double, N, Ny>& position, Eigen::Matrix<double, N, Ny>& velocity) noexcept {
    free_response(out, dt, position, velocity);
    const HorizonPolynomials p(dt);
    Horizon along_c, along_d, from_c, from_d;
    for (int i = 0; i < Ny; ++i) {
      for (int l = 0; l < N; ++l) {
        along_c(l) = out.J.row(i).dot(U.template segment<Nq>(l * Nq));
        along_d(l) = out.Jdot.row(i).dot(U.template segment<Nq>(l * Nq));
      }
      horizon_ops::multiply<N>(p.position_from_u, along_c, from_c);
      horizon_ops::multiply<N>(p.position_from_drift, along_d, from_d);
      position.col(i) += from_c + from_d;
      horizon_ops::multiply<N>(p.velocity_from_u, along_c, from_c);
      horizon_ops::multiply<N>(p.velocity_from_drift, along_d, from_d);
      velocity.col(i) += from_c + from_d;
    }
  }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  // Accumulates Aᵀ_p W A_q for (p, q) in {c, d}².
  void accumulate_time_matrices(const Square& w, const RunningSumPolynomial& pc, const RunningSumPolynomial& pd,
                                bool with_drift) noexcept;
  // Adds block (l, m) of the Kronecker sums, l >= m, to B; pair is (l, m)'s
  // index in the packed layout.
  void add_tracking_block(const TrackedOutputs<Nq, Ny>& out, const HorizonTargets<N, Ny>& targets, int pair,
                          JointMat& B) const noexcept;

  double dt_;
  HorizonPolynomials polynomials_;
  HMatrix H_;
  UVector g_;
  double c_ = 0.0;

  // Scratch of form_time_matrices().
  Square w_, wa_c_, wa_d_, scratch_, product_;
  Square psi_cc_, psi_cd_, psi_dd_;
  // Scratch of build(): per output, the gradient's parts along c and ċ.
  Eigen::Matrix<double, N, Ny> grad_c_, grad_d_;
  Horizon we_, tmp_;
  Eigen::Matrix<double, N, Ny> free_position_, free_velocity_;
};

}  // namespace gpmpc::core

#include "gpmpc/core/mpc/detail/condensed_cost-inl.hpp"
