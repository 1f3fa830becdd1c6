// Rigid-body model of a serial arm with Nq revolute joints, built from a
// joint chain in URDF form (JointChain: a fixed origin and an axis per
// joint, each link's inertial in its own frame) or from standard DH
// parameters (SerialArmParameters, through joint_chain_from_dh): forward
// kinematics, the tool-point Jacobian, its rate J̇ and J̇q̇, and the dynamics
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
#include "gpmpc/core/model/inertial_parameters.hpp"
#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/serial_arm_parameters.hpp"

namespace gpmpc::core {

template <int Nq>
class SerialArm {
 public:
  static constexpr int kNq = Nq;
  using JointVec = JointVector<Nq>;
  using JointMat = JointMatrix<Nq>;
  using Parameters = SerialArmParameters<Nq>;
  // World poses of the link frames 0..Nq: index 0 is the root (the base),
  // index i link i (joint i's frame turned by q_i, JointChain).
  using LinkFrames = std::array<Eigen::Isometry3d, Nq + 1>;

  // Throws SetupError when check_parameters() rejects the parameters.
  explicit SerialArm(const Parameters& parameters);
  // Throws SetupError unless the chain has Nq joints and validate() accepts it.
  explicit SerialArm(const JointChain& chain);

  // Link i's inertial (0-based), in link i's frame.
  const LinkInertial& link_inertial(int i) const noexcept { return links_[static_cast<std::size_t>(i)]; }
  // Joint i's unit axis (0-based), in link i's frame.
  const Vector3& joint_axis(int i) const noexcept { return axis_[static_cast<std::size_t>(i)]; }
  const JointVec& rotor_inertia_kgm2() const noexcept { return rotor_inertia_kgm2_; }
  const Vector3& gravity_mps2() const noexcept { return gravity_mps2_; }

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

  // --- Dynamic parameters (model/inertial_parameters.hpp) -----------------------
  // θ of this arm: its links and rotors; the friction entries are 0 (the
  // model has none).
  InertialParameters<Nq> inertial_parameters() const noexcept;
  // Replaces the links' inertials and the rotor inertias by θ's (its
  // friction entries are the caller's: the model has none). Refused, the
  // arm unchanged, unless every entry is finite, every mass > 0 and every
  // rotor inertia ≥ 0; θ need not be otherwise physical (project first).
  // Allocates nothing.
  bool set_inertial_parameters(const InertialParameters<Nq>& theta) noexcept;
  // Y(q, q̇, q̈) with Y θ = inverse_dynamics(q, q̇, q̈) + b q̇ + c sign(q̇) for
  // any θ (this arm's kinematics and gravity, θ's masses, inertias, rotors
  // and friction). Column block i is joint i's parameters; Y is upper block
  // triangular (link j moves joints 1..j only).
  void inertial_regressor(const JointVec& q, const JointVec& qd, const JointVec& qdd,
                          InertialRegressor<Nq>& out) const noexcept;

  // --- Energy -----------------------------------------------------------------
  Scalar kinetic_energy(const JointVec& q, const JointVec& qd) const noexcept;
  // −Σ m_i gravity·p_ci, zero with every COM at the world origin's height
  // (for gravity along −z).
  Scalar potential_energy(const JointVec& q) const noexcept;

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  using Rotations = std::array<Matrix3, Nq>;  // R(i-1, i), i = 1..Nq

  void initialise(const JointChain& chain);
  void joint_rotations(const JointVec& q, Rotations& rotations) const noexcept;
  // One link of RNEA's forward pass (the recurrences of the -inl.hpp
  // header): link i-1's ω, ω̇ and origin acceleration, in its frame, become
  // link i's.
  void propagate_motion(std::size_t i, const Rotations& rotations, const JointVec& qd, const JointVec& qdd,
                        Vector3& omega, Vector3& omega_dot, Vector3& accel) const noexcept;
  // RNEA over precomputed rotations; include_gravity selects whether the
  // base is accelerated by −gravity. Rotor inertia is included.
  JointVec rnea(const Rotations& rotations, const JointVec& qd, const JointVec& qdd,
                bool include_gravity) const noexcept;
  JointMat mass_matrix(const Rotations& rotations) const noexcept;

  std::array<Matrix3, Nq> origin_rotation_;  // joint i's frame in link i-1's
  std::array<Vector3, Nq> origin_m_;         // joint i's origin in link i-1's frame
  std::array<Vector3, Nq> axis_;             // joint i's axis in link i's frame
  std::array<LinkInertial, Nq> links_;       // link i's inertial in its frame
  JointVec rotor_inertia_kgm2_;
  Matrix3 base_rotation_;      // world_R_root
  Vector3 base_position_m_;    // the root's origin in the world
  Vector3 tool_point_m_;       // in link Nq's frame
  Vector3 gravity_mps2_;       // in the world
  Vector3 gravity_base_mps2_;  // in the root frame
};

// Calls f(SerialArm<N>(chain)) with N = chain.num_joints(), for code whose
// joint count is known only at run time (set-up, the simulator's plant,
// experiment records): every N from kMinChainJoints to kMaxChainJoints is
// instantiated. Throws SetupError for another count or a chain that
// validate() refuses.
template <class F>
decltype(auto) with_serial_arm(const JointChain& chain, F&& f);

}  // namespace gpmpc::core

#include "gpmpc/core/model/detail/serial_arm-inl.hpp"
