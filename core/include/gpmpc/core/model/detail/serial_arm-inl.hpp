// Template bodies of SerialArm<Nq>; included by serial_arm.hpp only.
//
// RNEA notation (all vectors of link i in frame i):
//   r_i  origin of frame i relative to origin i-1, = (a, d sin α, d cos α)
//   z_i  the axis of joint i (z_{i-1}), = (0, sin α, cos α)
//   ω_i = R_iᵀ (ω_{i-1} + q̇_i ẑ)
//   ω̇_i = R_iᵀ (ω̇_{i-1} + q̈_i ẑ + q̇_i ω_{i-1} × ẑ)
//   a_i = R_iᵀ a_{i-1} + ω̇_i × r_i + ω_i × (ω_i × r_i)     (origin i)
//   a_ci = a_i + ω̇_i × c_i + ω_i × (ω_i × c_i)             (COM)
// then, from the tip inwards, the force f_i and the moment n_i (about
// origin i-1) that link i-1 exerts on link i:
//   f_i = R_{i+1} f_{i+1} + m_i a_ci
//   n_i = R_{i+1} n_{i+1} + r_i × R_{i+1} f_{i+1} + I_i ω̇_i + ω_i × I_i ω_i
//         + (r_i + c_i) × m_i a_ci
//   τ_i = z_i · n_i + rotor_i q̈_i.
#pragma once

#include <cmath>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {

template <int Nq>
SerialArm<Nq>::SerialArm(const Parameters& parameters) : parameters_(parameters) {
  const ParameterCheck check = check_parameters(parameters_);
  if (!check.ok()) throw SetupError("SerialArm parameters: " + describe(check));
  gravity_base_mps2_ = parameters_.base_rotation.transpose() * parameters_.gravity_mps2;
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const DhJoint& j = parameters_.dh[i];
    const Scalar s = std::sin(j.alpha_rad);
    const Scalar c = std::cos(j.alpha_rad);
    origin_in_link_m_[i] = Vector3(j.a_m, j.d_m * s, j.d_m * c);
    joint_axis_in_link_[i] = Vector3(0.0, s, c);
  }
}

template <int Nq>
void SerialArm<Nq>::joint_rotations(const JointVec& q, Rotations& rotations) const noexcept {
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const DhJoint& j = parameters_.dh[i];
    const Scalar theta = q(static_cast<Eigen::Index>(i)) + j.theta_offset_rad;
    const Scalar ct = std::cos(theta);
    const Scalar st = std::sin(theta);
    const Scalar sa = joint_axis_in_link_[i](1);
    const Scalar ca = joint_axis_in_link_[i](2);
    rotations[i] << ct, -st * ca, st * sa,  //
        st, ct * ca, -ct * sa,              //
        0.0, sa, ca;
  }
}

template <int Nq>
void SerialArm<Nq>::link_frames(const JointVec& q, LinkFrames& frames) const noexcept {
  Rotations rotations;
  joint_rotations(q, rotations);
  frames[0].linear() = parameters_.base_rotation;
  frames[0].translation() = parameters_.base_position_m;
  frames[0].makeAffine();
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const Matrix3& previous = frames[i].linear();
    frames[i + 1].translation() = frames[i].translation() + previous * (rotations[i] * origin_in_link_m_[i]);
    frames[i + 1].linear() = previous * rotations[i];
    frames[i + 1].makeAffine();
  }
}

template <int Nq>
Vector3 SerialArm<Nq>::tool_position(const JointVec& q) const noexcept {
  LinkFrames frames;
  link_frames(q, frames);
  const Eigen::Isometry3d& last = frames[static_cast<std::size_t>(Nq)];
  return last.translation() + last.linear() * parameters_.tool_point_m;
}

template <int Nq>
Eigen::Matrix<Scalar, 3, Nq> SerialArm<Nq>::tool_jacobian(const JointVec& q) const noexcept {
  ToolKinematics<Nq> tool;
  tool_kinematics(q, JointVec::Zero(), tool);
  return tool.jacobian;
}

template <int Nq>
void SerialArm<Nq>::tool_kinematics(const JointVec& q, const JointVec& qd, ToolKinematics<Nq>& out) const noexcept {
  Rotations rotations;
  joint_rotations(q, rotations);

  // In base coordinates: axis z_{i-1}, origin o_{i-1}, the angular velocity
  // of frame i-1 and the velocity of its origin, for joint i = 1..Nq.
  std::array<Vector3, Nq> axis;
  std::array<Vector3, Nq> origin_m;
  std::array<Vector3, Nq> frame_omega;
  std::array<Vector3, Nq> origin_velocity_mps;
  Matrix3 rotation_base = Matrix3::Identity();  // R(0, i)
  Vector3 origin = Vector3::Zero();
  Vector3 omega = Vector3::Zero();
  Vector3 velocity = Vector3::Zero();
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    axis[i] = rotation_base.col(2);
    origin_m[i] = origin;
    frame_omega[i] = omega;
    origin_velocity_mps[i] = velocity;
    const Vector3 step_m = rotation_base * (rotations[i] * origin_in_link_m_[i]);
    omega += qd(static_cast<Eigen::Index>(i)) * axis[i];
    velocity += omega.cross(step_m);
    origin += step_m;
    rotation_base = rotation_base * rotations[i];
  }
  const Vector3 tool_m = origin + rotation_base * parameters_.tool_point_m;
  const Vector3 tool_velocity = velocity + omega.cross(tool_m - origin);

  // Column j of J is z × (p − o); its rate is ż × (p − o) + z × (ṗ − ȯ)
  // with ż = ω × z.
  Eigen::Matrix<Scalar, 3, Nq> jacobian;
  Eigen::Matrix<Scalar, 3, Nq> jacobian_dot;
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const auto column = static_cast<Eigen::Index>(i);
    const Vector3 lever = tool_m - origin_m[i];
    jacobian.col(column) = axis[i].cross(lever);
    jacobian_dot.col(column) =
        frame_omega[i].cross(axis[i]).cross(lever) + axis[i].cross(tool_velocity - origin_velocity_mps[i]);
  }

  const Matrix3& world = parameters_.base_rotation;
  out.position_m = parameters_.base_position_m + world * tool_m;
  out.jacobian.noalias() = world * jacobian;
  out.jacobian_dot.noalias() = world * jacobian_dot;
  out.velocity_mps.noalias() = out.jacobian * qd;
  out.jacobian_dot_qd_mps2.noalias() = out.jacobian_dot * qd;
}

template <int Nq>
template <int Nx>
void SerialArm<Nq>::task_kinematics(const JointVec& q, const JointVec& qd, const TaskRows<Nx>& rows,
                                    TaskKinematics<Nq, Nx>& out) const noexcept {
  ToolKinematics<Nq> tool;
  tool_kinematics(q, qd, tool);
  select_task_rows(tool, rows, out);
}

template <int Nq>
typename SerialArm<Nq>::JointVec SerialArm<Nq>::rnea(const Rotations& rotations, const JointVec& qd,
                                                     const JointVec& qdd, bool include_gravity) const noexcept {
  const Vector3 ez = Vector3::UnitZ();
  std::array<Vector3, Nq> force_n;    // m_i a_ci
  std::array<Vector3, Nq> moment_nm;  // I_i ω̇_i + ω_i × I_i ω_i

  Vector3 omega = Vector3::Zero();
  Vector3 omega_dot = Vector3::Zero();
  Vector3 accel = include_gravity ? Vector3(-gravity_base_mps2_) : Vector3(Vector3::Zero());
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const Matrix3& r = rotations[i];
    const auto k = static_cast<Eigen::Index>(i);
    const Vector3 omega_dot_parent = omega_dot + qdd(k) * ez + qd(k) * omega.cross(ez);
    omega = r.transpose() * (omega + qd(k) * ez);
    omega_dot = r.transpose() * omega_dot_parent;
    const Vector3& link = origin_in_link_m_[i];
    accel = r.transpose() * accel + omega_dot.cross(link) + omega.cross(omega.cross(link));

    const LinkInertial& body = parameters_.links[i];
    const Vector3 com_accel = accel + omega_dot.cross(body.com_m) + omega.cross(omega.cross(body.com_m));
    force_n[i] = body.mass_kg * com_accel;
    moment_nm[i] = body.inertia_com_kgm2 * omega_dot + omega.cross(body.inertia_com_kgm2 * omega);
  }

  JointVec tau;
  Vector3 force = Vector3::Zero();   // f_{i+1}, in frame i after rotation
  Vector3 moment = Vector3::Zero();  // n_{i+1}, in frame i after rotation
  for (std::size_t i = static_cast<std::size_t>(Nq); i-- > 0;) {
    const Vector3& link = origin_in_link_m_[i];
    const Vector3& com = parameters_.links[i].com_m;
    if (i + 1 < static_cast<std::size_t>(Nq)) {
      force = rotations[i + 1] * force;
      moment = rotations[i + 1] * moment;
    }
    moment += link.cross(force) + moment_nm[i] + (link + com).cross(force_n[i]);
    force += force_n[i];
    const auto k = static_cast<Eigen::Index>(i);
    tau(k) = joint_axis_in_link_[i].dot(moment) + parameters_.rotor_inertia_kgm2(k) * qdd(k);
  }
  return tau;
}

template <int Nq>
typename SerialArm<Nq>::JointVec SerialArm<Nq>::inverse_dynamics(const JointVec& q, const JointVec& qd,
                                                                 const JointVec& qdd) const noexcept {
  Rotations rotations;
  joint_rotations(q, rotations);
  return rnea(rotations, qd, qdd, true);
}

template <int Nq>
typename SerialArm<Nq>::JointMat SerialArm<Nq>::mass_matrix(const Rotations& rotations) const noexcept {
  JointMat mass;
  const JointVec zero = JointVec::Zero();
  for (Eigen::Index j = 0; j < Nq; ++j) mass.col(j) = rnea(rotations, zero, JointVec::Unit(j), false);
  return mass;
}

template <int Nq>
typename SerialArm<Nq>::JointMat SerialArm<Nq>::mass_matrix(const JointVec& q) const noexcept {
  Rotations rotations;
  joint_rotations(q, rotations);
  return mass_matrix(rotations);
}

template <int Nq>
typename SerialArm<Nq>::JointVec SerialArm<Nq>::bias_forces(const JointVec& q, const JointVec& qd) const noexcept {
  Rotations rotations;
  joint_rotations(q, rotations);
  return rnea(rotations, qd, JointVec::Zero(), true);
}

template <int Nq>
typename SerialArm<Nq>::JointVec SerialArm<Nq>::gravity_torques(const JointVec& q) const noexcept {
  Rotations rotations;
  joint_rotations(q, rotations);
  return rnea(rotations, JointVec::Zero(), JointVec::Zero(), true);
}

template <int Nq>
typename SerialArm<Nq>::JointVec SerialArm<Nq>::forward_dynamics(const JointVec& q, const JointVec& qd,
                                                                 const JointVec& tau) const noexcept {
  Rotations rotations;
  joint_rotations(q, rotations);
  const JointMat mass = mass_matrix(rotations);
  const JointVec bias = rnea(rotations, qd, JointVec::Zero(), true);
  const Eigen::LLT<JointMat> cholesky(mass);
  return cholesky.solve(tau - bias);
}

template <int Nq>
typename SerialArm<Nq>::JointMat SerialArm<Nq>::coriolis_matrix(const JointVec& q, const JointVec& qd) const noexcept {
  constexpr Scalar kStep = 1e-3;
  std::array<JointMat, Nq> dmass;  // ∂M/∂q_k
  for (Eigen::Index k = 0; k < Nq; ++k) {
    const JointVec dq = kStep * JointVec::Unit(k);
    dmass[static_cast<std::size_t>(k)] = (mass_matrix(JointVec(q - 2.0 * dq)) - 8.0 * mass_matrix(JointVec(q - dq)) +
                                          8.0 * mass_matrix(JointVec(q + dq)) - mass_matrix(JointVec(q + 2.0 * dq))) /
                                         (12.0 * kStep);
  }
  JointMat coriolis = JointMat::Zero();
  for (Eigen::Index i = 0; i < Nq; ++i)
    for (Eigen::Index j = 0; j < Nq; ++j)
      for (Eigen::Index k = 0; k < Nq; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        const auto uj = static_cast<std::size_t>(j);
        const auto ui = static_cast<std::size_t>(i);
        coriolis(i, j) += 0.5 * (dmass[uk](i, j) + dmass[uj](i, k) - dmass[ui](j, k)) * qd(k);
      }
  return coriolis;
}

template <int Nq>
Scalar SerialArm<Nq>::kinetic_energy(const JointVec& q, const JointVec& qd) const noexcept {
  return 0.5 * qd.dot(mass_matrix(q) * qd);
}

template <int Nq>
Scalar SerialArm<Nq>::potential_energy(const JointVec& q) const noexcept {
  LinkFrames frames;
  link_frames(q, frames);
  Scalar energy = 0.0;
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const LinkInertial& body = parameters_.links[i];
    const Vector3 com_world = frames[i + 1] * body.com_m;
    energy -= body.mass_kg * parameters_.gravity_mps2.dot(com_world);
  }
  return energy;
}

}  // namespace gpmpc::core
