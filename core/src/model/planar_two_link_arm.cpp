#include "gpmpc/core/model/planar_two_link_arm.hpp"

#include <cmath>
#include <string>

#include <Eigen/Cholesky>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {
namespace {

void require_positive(Scalar value, const char* name) {
  if (!(std::isfinite(value) && value > 0.0))
    throw SetupError(std::string("PlanarTwoLinkParameters.") + name + " must be finite and > 0, got " +
                     std::to_string(value));
}

void require_on_link(Scalar com, Scalar length, const char* name) {
  if (!(com >= 0.0 && com <= length))
    throw SetupError(std::string("PlanarTwoLinkParameters.") + name + " must lie on the link, in [0, length], got " +
                     std::to_string(com));
}

}  // namespace

SerialArmParameters<2> planar_two_link_serial_parameters(const PlanarTwoLinkParameters& p) {
  SerialArmParameters<2> serial;
  serial.dh[0] = DhJoint{p.link1_length_m, 0.0, 0.0, 0.0};
  serial.dh[1] = DhJoint{p.link2_length_m, 0.0, 0.0, 0.0};
  const Scalar lengths[2] = {p.link1_length_m, p.link2_length_m};
  const Scalar masses[2] = {p.link1_mass_kg, p.link2_mass_kg};
  const Scalar coms[2] = {p.link1_com_m, p.link2_com_m};
  const Scalar inertias[2] = {p.link1_inertia_kgm2, p.link2_inertia_kgm2};
  for (std::size_t i = 0; i < 2; ++i) {
    serial.links[i].mass_kg = masses[i];
    serial.links[i].com_m = Vector3(coms[i] - lengths[i], 0.0, 0.0);
    serial.links[i].inertia_com_kgm2 = Vector3(0.0, inertias[i], inertias[i]).asDiagonal();
  }
  // Columns: frame-0 axes in world coordinates (x0 = y, y0 = z, z0 = x).
  serial.base_rotation << 0.0, 0.0, 1.0,  //
      1.0, 0.0, 0.0,                      //
      0.0, 1.0, 0.0;
  serial.gravity_mps2 = Vector3(0.0, 0.0, -p.gravity_mps2);
  return serial;
}

PlanarTwoLinkArm::PlanarTwoLinkArm(const PlanarTwoLinkParameters& parameters) : parameters_(parameters) {
  const PlanarTwoLinkParameters& p = parameters_;
  require_positive(p.link1_length_m, "link1_length_m");
  require_positive(p.link2_length_m, "link2_length_m");
  require_positive(p.link1_mass_kg, "link1_mass_kg");
  require_positive(p.link2_mass_kg, "link2_mass_kg");
  require_positive(p.link1_inertia_kgm2, "link1_inertia_kgm2");
  require_positive(p.link2_inertia_kgm2, "link2_inertia_kgm2");
  require_on_link(p.link1_com_m, p.link1_length_m, "link1_com_m");
  require_on_link(p.link2_com_m, p.link2_length_m, "link2_com_m");
  if (!(std::isfinite(p.gravity_mps2) && p.gravity_mps2 >= 0.0))
    throw SetupError("PlanarTwoLinkParameters.gravity_mps2 must be finite and >= 0, got " +
                     std::to_string(p.gravity_mps2));

  const Scalar l1 = p.link1_length_m;
  const Scalar lc1 = p.link1_com_m;
  const Scalar lc2 = p.link2_com_m;
  const Scalar m1 = p.link1_mass_kg;
  const Scalar m2 = p.link2_mass_kg;
  m11_constant_ = m1 * lc1 * lc1 + p.link1_inertia_kgm2 + m2 * (l1 * l1 + lc2 * lc2) + p.link2_inertia_kgm2;
  m12_constant_ = m2 * lc2 * lc2 + p.link2_inertia_kgm2;
  coupling_ = m2 * l1 * lc2;
  gravity1_ = (m1 * lc1 + m2 * l1) * p.gravity_mps2;
  gravity2_ = m2 * lc2 * p.gravity_mps2;
}

PlanarTwoLinkArm::JointMat PlanarTwoLinkArm::mass_matrix(const JointVec& q) const noexcept {
  const Scalar c2 = std::cos(q(1));
  JointMat mass;
  mass(0, 0) = m11_constant_ + 2.0 * coupling_ * c2;
  mass(0, 1) = m12_constant_ + coupling_ * c2;
  mass(1, 0) = mass(0, 1);
  mass(1, 1) = m12_constant_;
  return mass;
}

PlanarTwoLinkArm::JointMat PlanarTwoLinkArm::coriolis_matrix(const JointVec& q, const JointVec& qd) const noexcept {
  const Scalar h = coupling_ * std::sin(q(1));
  JointMat coriolis;
  coriolis << -h * qd(1), -h * (qd(0) + qd(1)),  //
      h * qd(0), 0.0;
  return coriolis;
}

PlanarTwoLinkArm::JointVec PlanarTwoLinkArm::gravity_torques(const JointVec& q) const noexcept {
  const Scalar c12 = std::cos(q(0) + q(1));
  return JointVec(gravity1_ * std::cos(q(0)) + gravity2_ * c12, gravity2_ * c12);
}

PlanarTwoLinkArm::JointVec PlanarTwoLinkArm::bias_forces(const JointVec& q, const JointVec& qd) const noexcept {
  const Scalar h = coupling_ * std::sin(q(1));
  const JointVec coriolis(-h * (2.0 * qd(0) * qd(1) + qd(1) * qd(1)), h * qd(0) * qd(0));
  return coriolis + gravity_torques(q);
}

PlanarTwoLinkArm::JointVec PlanarTwoLinkArm::inverse_dynamics(const JointVec& q, const JointVec& qd,
                                                              const JointVec& qdd) const noexcept {
  return mass_matrix(q) * qdd + bias_forces(q, qd);
}

PlanarTwoLinkArm::JointVec PlanarTwoLinkArm::forward_dynamics(const JointVec& q, const JointVec& qd,
                                                              const JointVec& tau) const noexcept {
  const Eigen::LLT<JointMat> cholesky(mass_matrix(q));
  return cholesky.solve(tau - bias_forces(q, qd));
}

void PlanarTwoLinkArm::task_kinematics(const JointVec& q, const JointVec& qd,
                                       TaskKinematics<2, 2>& out) const noexcept {
  const Scalar l1 = parameters_.link1_length_m;
  const Scalar l2 = parameters_.link2_length_m;
  const Scalar s1 = std::sin(q(0));
  const Scalar c1 = std::cos(q(0));
  const Scalar s12 = std::sin(q(0) + q(1));
  const Scalar c12 = std::cos(q(0) + q(1));
  const Scalar rate1 = qd(0);
  const Scalar rate12 = qd(0) + qd(1);
  out.position_m << l1 * c1 + l2 * c12, l1 * s1 + l2 * s12;
  out.jacobian << -l1 * s1 - l2 * s12, -l2 * s12,  //
      l1 * c1 + l2 * c12, l2 * c12;
  out.jacobian_dot << -l1 * c1 * rate1 - l2 * c12 * rate12, -l2 * c12 * rate12,  //
      -l1 * s1 * rate1 - l2 * s12 * rate12, -l2 * s12 * rate12;
  out.velocity_mps.noalias() = out.jacobian * qd;
  out.jacobian_dot_qd_mps2 << -l1 * c1 * rate1 * rate1 - l2 * c12 * rate12 * rate12,
      -l1 * s1 * rate1 * rate1 - l2 * s12 * rate12 * rate12;
}

void PlanarTwoLinkArm::tool_kinematics(const JointVec& q, const JointVec& qd, ToolKinematics<2>& out) const noexcept {
  TaskKinematics<2, 2> plane;
  task_kinematics(q, qd, plane);
  out.position_m << 0.0, plane.position_m;
  out.velocity_mps << 0.0, plane.velocity_mps;
  out.jacobian.row(0).setZero();
  out.jacobian.bottomRows<2>() = plane.jacobian;
  out.jacobian_dot.row(0).setZero();
  out.jacobian_dot.bottomRows<2>() = plane.jacobian_dot;
  out.jacobian_dot_qd_mps2 << 0.0, plane.jacobian_dot_qd_mps2;
}

Vector3 PlanarTwoLinkArm::tool_position(const JointVec& q) const noexcept {
  ToolKinematics<2> tool;
  tool_kinematics(q, JointVec::Zero(), tool);
  return tool.position_m;
}

Scalar PlanarTwoLinkArm::kinetic_energy(const JointVec& q, const JointVec& qd) const noexcept {
  return 0.5 * qd.dot(mass_matrix(q) * qd);
}

Scalar PlanarTwoLinkArm::potential_energy(const JointVec& q) const noexcept {
  return gravity1_ * std::sin(q(0)) + gravity2_ * std::sin(q(0) + q(1));
}

}  // namespace gpmpc::core
