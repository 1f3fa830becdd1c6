// Online estimate of an arm's dynamic parameters θ (model/inertial_parameters.hpp)
// from its measured joint states and applied torques, for a controller
// whose model should follow the arm rather than stay at the nominal guess.
//
// The data. No joint acceleration is measured, so each control period h
// gives one equation from two consecutive states and the torque held over
// the period (zero-order hold): the mean acceleration (q̇_k − q̇_{k−1}) / h
// at the midpoint state,
//   τ̄_k ≈ Y(q̄, q̄̇, (q̇_k − q̇_{k−1}) / h) θ,   q̄ = (q_k + q_{k−1}) / 2, …
// which is exact for constant M and V and second order in h otherwise (no
// filter, so no lag and no filter state to tune).
//
// The estimator: recursive least squares with exponential forgetting, in
// information form, regularised toward the nominal θ₀:
//   θ̂_k = argmin Σ_j λ^{k−j} |τ̄_j − Y_j θ|² / σ_τ²  +  Σ_i ((θ_i − θ₀_i) / s_i)²
// with A_k = λ A_{k−1} + YᵀY / σ_τ², b_k = λ b_{k−1} + Yᵀ(τ̄ − Y θ₀) / σ_τ²
// and θ̂ = θ₀ + (A_k + diag(s)⁻²)⁻¹ b_k (one fixed-size Cholesky per step).
// Why RLS rather than a composite adaptive law: a composite law is built
// around a computed-torque tracking controller (its tracking-error term),
// which this MPC is not; RLS needs only the measured data, converges in a
// few excitation periods, and its information matrix says how well each
// direction of θ is known. Why the prior that is never forgotten: most of
// θ is not identifiable from one skill's motion (a planar arm says nothing
// about inertia about its other axes), and plain forgetting would let the
// unexcited directions' covariance grow without bound (windup); here they
// stay at θ₀ and only the excited combinations move.
//
// Safeguards, each counted:
//   - no excitation, no update: while every joint speed is below
//     min_speed_radps the data carries little beyond gravity, so A and b
//     are left alone (nothing is forgotten either);
//   - bounded change: each entry moves at most max_step_fraction of its
//     prior scale s_i per update;
//   - physical consistency: each link's block is projected
//     (project_physical) after every update, mass at least
//     min_mass_fraction of the nominal;
//   - fallback: when the estimate predicts the measured torque worse than
//     the nominal θ₀ does (mean squared a-priori residuals, exponentially
//     weighted over about fallback_window_updates updates, ratio above
//     fallback_residual_ratio, after warm_up_updates), or anything turns
//     non-finite, parameters() returns θ₀ until the estimate's ratio is
//     back below the square root of that ratio. The window is short and the
//     band narrow on purpose: the residuals share a floor the parameters
//     cannot explain (the mean-acceleration equation's discretisation), so
//     with a small model error a brief transient can exceed the ratio, and
//     a slow evidence or a return only below 1 kept the nominal model for
//     seconds after the estimate was good again.
//
// Fixed sizes, no heap after construction: update() allocates nothing.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "gpmpc/core/model/inertial_parameters.hpp"
#include "gpmpc/core/model/serial_arm.hpp"

namespace gpmpc::core {

struct ParameterEstimatorSettings {
  Scalar period_s = 0.01;                // control period h
  Scalar forgetting = 0.995;             // λ: data half-life ln 2 / (1 − λ) ≈ 138 updates
  Scalar torque_noise_nm = 0.05;         // σ_τ: the torque equation's noise (model error, rounding)
  Scalar prior_relative = 0.5;           // s_i = prior_relative |θ₀_i| + the floor of its kind
  Scalar prior_floor_mass_kg = 0.05;     // floors, for entries whose nominal is 0
  Scalar prior_floor_moment_kgm = 0.01;  // first moments
  Scalar prior_floor_inertia_kgm2 = 0.005;
  Scalar prior_floor_friction = 0.05;    // viscous N·m·s/rad, Coulomb N·m
  bool estimate_rotor = true;            // rotor inertia entries move
  bool estimate_friction = false;        // viscous and Coulomb entries move (else held at θ₀)
  Scalar min_speed_radps = 0.05;         // excitation threshold (largest joint speed)
  Scalar max_step_fraction = 0.02;       // bounded change per update, in units of s_i
  Scalar min_mass_fraction = 0.1;        // projection: mass ≥ this times the nominal
  Scalar min_second_moment_kgm2 = 1e-7;  // projection: Σ's eigenvalues ≥ this
  Scalar fallback_residual_ratio = 2.0;  // estimate worse than this times nominal: fall back
  int fallback_window_updates = 50;      // the residuals' averaging window, updates
  int warm_up_updates = 50;              // no fallback decision before this many updates
};

// What the estimator did; the controller's status reports these.
struct ParameterEstimatorCounters {
  std::int64_t updates = 0;  // data equations taken in
  std::int64_t skipped_no_excitation = 0;
  std::int64_t steps_bounded = 0;  // updates whose change was clipped
  std::int64_t projections = 0;    // updates that a link's projection changed
  std::int64_t fallbacks = 0;      // times the nominal model was taken back
  std::int64_t resets = 0;         // non-finite or failed factorisations
};

// Throws SetupError naming the first setting out of range.
inline void validate(const ParameterEstimatorSettings& settings);

template <int Nq>
class ParameterEstimator {
 public:
  static constexpr int kNp = kParametersPerJoint * Nq;
  using Parameters = InertialParameters<Nq>;
  using JointVec = JointVector<Nq>;

  // `arm` gives the kinematics and gravity (its own θ is not used);
  // `nominal` is θ₀, which must be physical. Throws SetupError otherwise.
  ParameterEstimator(const SerialArm<Nq>& arm, const Parameters& nominal, const ParameterEstimatorSettings& settings);

  // One period's data: the state at its start and at its end, and the
  // torque applied over it. Returns true if the estimate changed.
  bool update(const JointVec& q_start, const JointVec& qd_start, const JointVec& q_end, const JointVec& qd_end,
              const JointVec& tau_applied) noexcept;

  // Back to θ₀ with no data (a new skill, a new arm session).
  void reset() noexcept;

  // What the controller should use: the estimate, or θ₀ while fallen back.
  const Parameters& parameters() const noexcept { return fallen_back_ ? nominal_ : estimate_; }
  const Parameters& estimate() const noexcept { return estimate_; }
  const Parameters& nominal() const noexcept { return nominal_; }
  bool fallen_back() const noexcept { return fallen_back_; }
  const ParameterEstimatorCounters& counters() const noexcept { return counters_; }
  // Exponentially weighted mean squared torque residuals, N²·m², of the
  // estimate (a priori, before each update) and of θ₀, over about
  // fallback_window_updates updates.
  Scalar estimate_residual() const noexcept { return estimate_residual_; }
  Scalar nominal_residual() const noexcept { return nominal_residual_; }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  using Matrix = Eigen::Matrix<Scalar, kNp, kNp>;

  SerialArm<Nq> arm_;
  ParameterEstimatorSettings settings_;
  Parameters nominal_;
  Parameters prior_scale_;      // s_i
  Parameters prior_precision_;  // s_i⁻², or 0 for a held entry (see free_)
  Eigen::Matrix<bool, kNp, 1> free_;
  Parameters estimate_;
  Matrix information_;   // A
  Parameters gradient_;  // b
  Matrix system_;        // A + diag(s)⁻², with held entries pinned
  Eigen::LLT<Matrix> cholesky_;
  InertialRegressor<Nq> regressor_;
  Scalar estimate_residual_ = 0.0;
  Scalar nominal_residual_ = 0.0;
  std::int64_t data_count_ = 0;  // updates since the last reset
  bool fallen_back_ = false;
  ParameterEstimatorCounters counters_;
};

}  // namespace gpmpc::core

#include "gpmpc/core/model/detail/parameter_estimator-inl.hpp"
