// The paper's first test system: a two-link arm in a vertical plane, in
// closed form (shared/reference/planar2.md).
//
// Conventions (planar2.md §2):
//   - World frame: y horizontal, z vertical (up); the arm moves in the y-z
//     plane, both joint axes along +x, joint 1 at the origin.
//   - q1 is the angle of link 1 from the +y axis, positive from +y toward +z
//     (right-hand about +x): q1 = 0 is horizontal along +y, q1 = π/2 is
//     straight up. q2 is link 2 relative to link 1, same sense; q2 = 0 is
//     the straight arm. Torques are about +x, positive with q.
//   - Gravity along −z; potential energy zero at joint-1 height.
//   - The task space is the tip's (y, z), TaskKinematics<2, 2> with rows
//     (y, z); tool_kinematics gives the 3-D point (0, y, z) for code that
//     works on the 3-D tool point (select kPlanarTaskRows from it).
//
// planar_two_link_serial_parameters() expresses the same arm as standard DH
// parameters for SerialArm<2>; the tests show the two agree to ~1e-12.
#pragma once

#include "gpmpc/core/model/arm_types.hpp"
#include "gpmpc/core/model/serial_arm_parameters.hpp"

namespace gpmpc::core {

struct PlanarTwoLinkParameters {
  Scalar link1_length_m = 0.5;
  Scalar link2_length_m = 0.5;
  Scalar link1_mass_kg = 3.0;
  Scalar link2_mass_kg = 2.0;
  Scalar link1_com_m = 0.25;           // from joint 1 along link 1
  Scalar link2_com_m = 0.25;           // from joint 2 along link 2
  Scalar link1_inertia_kgm2 = 0.0625;  // about the COM, normal to the plane (m l²/12)
  Scalar link2_inertia_kgm2 = 2.0 * 0.25 / 12.0;
  Scalar gravity_mps2 = 9.81;  // magnitude, acting along −z
};

// The world rows (y, z) of the 3-D tool point: the planar task space.
inline constexpr TaskRows<2> kPlanarTaskRows{{1, 2}};

// The same arm for SerialArm<2>: DH frame 0 has x0 = world +y (q1 = 0 along
// +y), y0 = world +z, z0 = world +x (the joint axes); a_i = l_i, alpha_i =
// d_i = theta_offset_i = 0; link i's COM is at (lc_i − l_i, 0, 0) in frame i
// (frame i sits at the link's distal end); each link is a thin rod,
// inertia diag(0, I_i, I_i) (only the out-of-plane I_i matters in the
// plane); the tool point is the origin of frame 2 (the tip).
SerialArmParameters<2> planar_two_link_serial_parameters(const PlanarTwoLinkParameters& p);

class PlanarTwoLinkArm {
 public:
  static constexpr int kNq = 2;
  using JointVec = JointVector<2>;
  using JointMat = JointMatrix<2>;
  using Parameters = PlanarTwoLinkParameters;

  // Throws SetupError unless lengths, masses and inertias are positive and
  // the COMs lie on the links.
  explicit PlanarTwoLinkArm(const PlanarTwoLinkParameters& parameters = {});

  const PlanarTwoLinkParameters& parameters() const noexcept { return parameters_; }

  JointMat mass_matrix(const JointVec& q) const noexcept;
  // Christoffel form: Ṁ − 2C is skew-symmetric.
  JointMat coriolis_matrix(const JointVec& q, const JointVec& qd) const noexcept;
  JointVec gravity_torques(const JointVec& q) const noexcept;
  JointVec bias_forces(const JointVec& q, const JointVec& qd) const noexcept;
  JointVec inverse_dynamics(const JointVec& q, const JointVec& qd, const JointVec& qdd) const noexcept;
  JointVec forward_dynamics(const JointVec& q, const JointVec& qd, const JointVec& tau) const noexcept;

  // Tip (y, z) and its first-order terms.
  void task_kinematics(const JointVec& q, const JointVec& qd, TaskKinematics<2, 2>& out) const noexcept;
  // The tip as a 3-D world point (0, y, z).
  void tool_kinematics(const JointVec& q, const JointVec& qd, ToolKinematics<2>& out) const noexcept;
  Vector3 tool_position(const JointVec& q) const noexcept;

  Scalar kinetic_energy(const JointVec& q, const JointVec& qd) const noexcept;
  Scalar potential_energy(const JointVec& q) const noexcept;

 private:
  PlanarTwoLinkParameters parameters_;
  // Constants of the closed form (planar2.md §4).
  Scalar m11_constant_;  // m1 lc1² + I1 + m2 (l1² + lc2²) + I2
  Scalar m12_constant_;  // m2 lc2² + I2
  Scalar coupling_;      // m2 l1 lc2
  Scalar gravity1_;      // (m1 lc1 + m2 l1) g
  Scalar gravity2_;      // m2 lc2 g
};

}  // namespace gpmpc::core
