// Rigid-body model of a serial arm with Nq revolute joints, over standard
// DH parameters (SerialArmParameters): forward kinematics, the tool-point
// Jacobian, its rate J̇ and J̇q̇, and the dynamics
//
//   τ = M(q) q̈ + V(q, q̇),   V(q, q̇) = C(q, q̇) q̇ + g(q).
//
// Method: recursive Newton-Euler (RNEA) in the link frames, with the base
// accelerated by −gravity. M(q) is built column by column from RNEA at zero
// velocity and gravity with q̈ = e_j (Nq passes sharing one set of joint
// rotations), which is exact; V and g are one RNEA pass each. Rotor inertia
// adds to diag(M) only.
//
// Every evaluation is noexcept, works on fixed-size Eigen types on the
// stack and allocates nothing. The object holds only parameters and
// derived constants, so it is cheap to copy and safe to share between
// threads for reading.
//
// The model concept the integrator and controller rely on (PlanarTwoLinkArm
// offers the same members):
//   kNq, JointVec, JointMat, mass_matrix, bias_forces, gravity_torques,
//   inverse_dynamics, forward_dynamics, coriolis_matrix, tool_kinematics,
//   kinetic_energy, potential_energy.
#pragma once

#include <array>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "gpmpc/core/model/arm_types.hpp"
#include "gpmpc/core/model/serial_arm_parameters.hpp"

namespace gpmpc::core {

template <int Nq>
class SerialArm {
 public:
  static constexpr int kNq = Nq;
  using JointVec = JointVector<Nq>;
  using JointMat = JointMatrix<Nq>;
  using Parameters = SerialArmParameters<Nq>;
  // World poses of DH frames 0..Nq (index i is frame i).
  using LinkFrames = std::array<Eigen::Isometry3d, Nq + 1>;

  // Throws SetupError when check_parameters() rejects the parameters.
  explicit SerialArm(const Parameters& parameters);

  const Parameters& parameters() const noexcept { return parameters_; }

  // --- Kinematics (world frame) --------------------------------------------
  void link_frames(const JointVec& q, LinkFrames& frames) const noexcept;
  Vector3 tool_position(const JointVec& q) const noexcept;
  // Linear (position) part of the tool-point Jacobian, 3 x Nq.
  Eigen::Matrix<Scalar, 3, Nq> tool_jacobian(const JointVec& q) const noexcept;
  // Position, velocity, J, J̇ and J̇q̇ of the tool point in one pass.
  void tool_kinematics(const JointVec& q, const JointVec& qd, ToolKinematics<Nq>& out) const noexcept;
  // The same, restricted to the chosen world coordinates (e.g. the planar
  // arm's (y, z): kPlanarTaskRows).
  template <int Nx>
  void task_kinematics(const JointVec& q, const JointVec& qd, const TaskRows<Nx>& rows,
                       TaskKinematics<Nq, Nx>& out) const noexcept;

  // --- Dynamics ---------------------------------------------------------------
  // τ = M q̈ + C q̇ + g (RNEA), in N·m.
  JointVec inverse_dynamics(const JointVec& q, const JointVec& qd, const JointVec& qdd) const noexcept;
  JointMat mass_matrix(const JointVec& q) const noexcept;
  // V = C(q, q̇) q̇ + g(q).
  JointVec bias_forces(const JointVec& q, const JointVec& qd) const noexcept;
  JointVec gravity_torques(const JointVec& q) const noexcept;
  // q̈ = M⁻¹ (τ − V), with a fixed-size Cholesky factorisation of M.
  JointVec forward_dynamics(const JointVec& q, const JointVec& qd, const JointVec& tau) const noexcept;
  // The Christoffel-symbol Coriolis matrix,
  //   C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k,
  // so that Ṁ − 2C is skew-symmetric and C q̇ = V − g. The partial
  // derivatives of M come from a five-point central difference (step
  // 1e-3 rad, truncation error ~1e-13 relative): 4·Nq mass matrices per call.
  // Meant for analysis and tests; the controller needs only V.
  JointMat coriolis_matrix(const JointVec& q, const JointVec& qd) const noexcept;

  // --- Energy -----------------------------------------------------------------
  Scalar kinetic_energy(const JointVec& q, const JointVec& qd) const noexcept;
  // −Σ m_i gravity·p_ci, zero with every COM at the world origin's height
  // (for gravity along −z).
  Scalar potential_energy(const JointVec& q) const noexcept;

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  using Rotations = std::array<Matrix3, Nq>;  // R(i-1, i), i = 1..Nq

  void joint_rotations(const JointVec& q, Rotations& rotations) const noexcept;
  // RNEA over precomputed rotations; include_gravity selects whether the
  // base is accelerated by −gravity. Rotor inertia is included.
  JointVec rnea(const Rotations& rotations, const JointVec& qd, const JointVec& qdd,
                bool include_gravity) const noexcept;
  JointMat mass_matrix(const Rotations& rotations) const noexcept;

  Parameters parameters_;
  Vector3 gravity_base_mps2_;                   // gravity in frame 0
  std::array<Vector3, Nq> origin_in_link_m_;    // origin i from origin i-1, frame i
  std::array<Vector3, Nq> joint_axis_in_link_;  // z_{i-1} in frame i
};

}  // namespace gpmpc::core

#include "gpmpc/core/model/detail/serial_arm-inl.hpp"
