// Template bodies of SerialArm<Nq>; included by serial_arm.hpp only.
//
// RNEA notation (all vectors of link i in link i's frame; JointChain):
//   R_i  = O_i · Rot(a_i, q_i), link i's axes in link i-1's frame
//   p_i  joint i's origin in link i-1's frame (fixed: O_i, p_i from the chain)
//   a_i  joint i's unit axis, c_i link i's COM
//   ω_i = R_iᵀ ω_{i-1} + q̇_i a_i
//   ω̇_i = R_iᵀ ω̇_{i-1} + q̈_i a_i + (R_iᵀ ω_{i-1}) × q̇_i a_i
//   v̇_i = R_iᵀ (v̇_{i-1} + ω̇_{i-1} × p_i + ω_{i-1} × (ω_{i-1} × p_i))  (origin i)
//   v̇_ci = v̇_i + ω̇_i × c_i + ω_i × (ω_i × c_i)                         (COM)
// then, from the tip inwards, the force f_i and the moment n_i (about
// origin i) that link i-1 exerts on link i:
//   f_i = R_{i+1} f_{i+1} + m_i v̇_ci
//   n_i = R_{i+1} n_{i+1} + p_{i+1} × R_{i+1} f_{i+1} + I_i ω̇_i + ω_i × I_i ω_i
//         + c_i × m_i v̇_ci
//   τ_i = a_i · n_i + rotor_i q̈_i.
#pragma once

#include <cmath>
#include <string>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {

template <int Nq>
SerialArm<Nq>::SerialArm(const Parameters& parameters) {
  const ParameterCheck check = check_parameters(parameters);
  if (!check.ok()) throw SetupError("SerialArm parameters: " + describe(check));
  initialise(joint_chain_from_dh(parameters, "dh"));
}

template <int Nq>
SerialArm<Nq>::SerialArm(const JointChain& chain) {
  if (chain.num_joints() != Nq)
    throw SetupError("SerialArm<" + std::to_string(Nq) + ">: the arm " + chain.source + " has " +
                     std::to_string(chain.num_joints()) + " joints");
  validate(chain);
  initialise(chain);
}

template <int Nq>
void SerialArm<Nq>::initialise(const JointChain& chain) {
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const ChainJoint& joint = chain.joints[i];
    origin_rotation_[i] = joint.origin_rotation;
    origin_m_[i] = joint.origin_position_m;
    axis_[i] = joint.axis;
    links_[i] = joint.link;
    rotor_inertia_kgm2_(static_cast<Eigen::Index>(i)) = joint.rotor_inertia_kgm2;
  }
  base_rotation_ = chain.base_rotation;
  base_position_m_ = chain.base_position_m;
  tool_point_m_ = chain.tool_point_m;
  gravity_mps2_ = chain.gravity_mps2;
  gravity_base_mps2_ = base_rotation_.transpose() * gravity_mps2_;
}

template <int Nq>
void SerialArm<Nq>::joint_rotations(const JointVec& q, Rotations& rotations) const noexcept {
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    // Rodrigues: Rot(a, θ) = I + sin θ [a]× + (1 − cos θ) [a]×².
    const Vector3& a = axis_[i];
    const Scalar theta = q(static_cast<Eigen::Index>(i));
    const Scalar s = std::sin(theta);
    const Scalar c = std::cos(theta);
    const Scalar v = 1.0 - c;
    Matrix3 turn;
    turn << c + a.x() * a.x() * v, a.x() * a.y() * v - a.z() * s, a.x() * a.z() * v + a.y() * s,  //
        a.y() * a.x() * v + a.z() * s, c + a.y() * a.y() * v, a.y() * a.z() * v - a.x() * s,      //
        a.z() * a.x() * v - a.y() * s, a.z() * a.y() * v + a.x() * s, c + a.z() * a.z() * v;
    rotations[i].noalias() = origin_rotation_[i] * turn;
  }
}

template <int Nq>
void SerialArm<Nq>::link_frames(const JointVec& q, LinkFrames& frames) const noexcept {
  Rotations rotations;
  joint_rotations(q, rotations);
  frames[0].linear() = base_rotation_;
  frames[0].translation() = base_position_m_;
  frames[0].makeAffine();
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const Matrix3& previous = frames[i].linear();
    frames[i + 1].translation() = frames[i].translation() + previous * origin_m_[i];
    frames[i + 1].linear() = previous * rotations[i];
    frames[i + 1].makeAffine();
  }
}

template <int Nq>
Vector3 SerialArm<Nq>::tool_position(const JointVec& q) const noexcept {
  LinkFrames frames;
  link_frames(q, frames);
  const Eigen::Isometry3d& last = frames[static_cast<std::size_t>(Nq)];
  return last.translation() + last.linear() * tool_point_m_;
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

  // In root coordinates, for joint i = 1..Nq: its axis, its origin, and the
  // angular velocity and origin velocity of link i-1 (which carries both).
  std::array<Vector3, Nq> axis;
  std::array<Vector3, Nq> origin_m;
  std::array<Vector3, Nq> frame_omega;
  std::array<Vector3, Nq> origin_velocity_mps;
  Matrix3 rotation_base = Matrix3::Identity();  // R(0, i)
  Vector3 origin = Vector3::Zero();
  Vector3 omega = Vector3::Zero();
  Vector3 velocity = Vector3::Zero();
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    const Vector3 step_m = rotation_base * origin_m_[i];
    velocity += omega.cross(step_m);
    origin += step_m;
    rotation_base = rotation_base * rotations[i];
    axis[i] = rotation_base * axis_[i];
    origin_m[i] = origin;
    frame_omega[i] = omega;
    origin_velocity_mps[i] = velocity;
    omega += qd(static_cast<Eigen::Index>(i)) * axis[i];
  }
  const Vector3 tool_m = origin + rotation_base * tool_point_m_;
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

  const Matrix3& world = base_rotation_;
  out.position_m = base_position_m_ + world * tool_m;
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
void SerialArm<Nq>::propagate_motion(std::size_t i, const Rotations& rotations, const JointVec& qd, const JointVec& qdd,
                                     Vector3& omega, Vector3& omega_dot, Vector3& accel) const noexcept {
  const Matrix3& r = rotations[i];
  const auto k = static_cast<Eigen::Index>(i);
  const Vector3& p = origin_m_[i];
  const Vector3& a = axis_[i];
  accel = r.transpose() * (accel + omega_dot.cross(p) + omega.cross(omega.cross(p)));
  const Vector3 omega_parent = r.transpose() * omega;
  omega = omega_parent + qd(k) * a;
  omega_dot = r.transpose() * omega_dot + qdd(k) * a + omega_parent.cross(qd(k) * a);
}

template <int Nq>
typename SerialArm<Nq>::JointVec SerialArm<Nq>::rnea(const Rotations& rotations, const JointVec& qd,
                                                     const JointVec& qdd, bool include_gravity) const noexcept {
  std::array<Vector3, Nq> force_n;    // m_i v̇_ci
  std::array<Vector3, Nq> moment_nm;  // I_i ω̇_i + ω_i × I_i ω_i

  Vector3 omega = Vector3::Zero();
  Vector3 omega_dot = Vector3::Zero();
  Vector3 accel = include_gravity ? Vector3(-gravity_base_mps2_) : Vector3(Vector3::Zero());
  for (std::size_t i = 0; i < static_cast<std::size_t>(Nq); ++i) {
    propagate_motion(i, rotations, qd, qdd, omega, omega_dot, accel);
    const LinkInertial& body = links_[i];
    const Vector3 com_accel = accel + omega_dot.cross(body.com_m) + omega.cross(omega.cross(body.com_m));
    force_n[i] = body.mass_kg * com_accel;
    moment_nm[i] = body.inertia_com_kgm2 * omega_dot + omega.cross(body.inertia_com_kgm2 * omega);
  }

  JointVec tau;
  Vector3 force = Vector3::Zero();   // f_{i+1}, in frame i after rotation
  Vector3 moment = Vector3::Zero();  // n_{i+1}, in frame i after rotation
  for (std::size_t i = static_cast<std::size_t>(Nq); i-- > 0;) {
    if (i + 1 < static_cast<std::size_t>(Nq)) {
      force = rotations[i + 1] * force;
      moment = rotations[i + 1] * moment + origin_m_[i + 1].cross(force);
    }
    moment += moment_nm[i] + links_[i].com_m.cross(force_n[i]);
    force += force_n[i];
    const auto k = static_cast<Eigen::Index>(i);
    tau(k) = axis_[i].dot(moment) + rotor_inertia_kgm2_(k) * qdd(k);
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
InertialParameters<Nq> SerialArm<Nq>::inertial_parameters() const noexcept {
  InertialParameters<Nq> theta;
  for (int i = 0; i < Nq; ++i) {
    JointDynamicParameters joint;
    joint.link = links_[static_cast<std::size_t>(i)];
    joint.rotor_inertia_kgm2 = rotor_inertia_kgm2_(i);
    write_joint_parameters(joint, theta.template segment<kParametersPerJoint>(kParametersPerJoint * i));
  }
  return theta;
}

template <int Nq>
bool SerialArm<Nq>::set_inertial_parameters(const InertialParameters<Nq>& theta) noexcept {
  if (!theta.allFinite()) return false;
  for (int i = 0; i < Nq; ++i) {
    const Scalar* block = theta.data() + kParametersPerJoint * i;
    if (!(block[kParameterMass] > 0.0) || !(block[kParameterRotorInertia] >= 0.0)) return false;
  }
  for (int i = 0; i < Nq; ++i) {
    const JointDynamicParameters joint =
        read_joint_parameters(theta.template segment<kParametersPerJoint>(kParametersPerJoint * i));
    links_[static_cast<std::size_t>(i)] = joint.link;
    rotor_inertia_kgm2_(i) = joint.rotor_inertia_kgm2;
  }
  return true;
}

namespace detail {

inline Matrix3 cross_matrix(const Vector3& v) noexcept {
  Matrix3 m;
  m << 0.0, -v.z(), v.y(),  //
      v.z(), 0.0, -v.x(),   //
      -v.y(), v.x(), 0.0;
  return m;
}

// L(w) with I w = L(w) (Ixx, Ixy, Ixz, Iyy, Iyz, Izz) for a symmetric I.
inline Eigen::Matrix<Scalar, 3, 6> inertia_product_matrix(const Vector3& w) noexcept {
  Eigen::Matrix<Scalar, 3, 6> m;
  m << w.x(), w.y(), w.z(), 0.0, 0.0, 0.0,  //
      0.0, w.x(), 0.0, w.y(), w.z(), 0.0,   //
      0.0, 0.0, w.x(), 0.0, w.y(), w.z();
  return m;
}

}  // namespace detail

// The forward pass is RNEA's (link i's ω, ω̇ and origin acceleration, the
// base accelerated by −gravity). Link j's wrench about its origin is
// linear in its first ten parameters (m, m c, I_o):
//   f = m v̇ + ([ω̇]× + [ω]×²) m c
//   n = I_o ω̇ + ω × I_o ω + m c × v̇
// and reaches joint i ≤ j through the backward pass's fixed transforms
// (f' = R f, n' = R n + p × f'), where its axis picks τ_i = a_i · n.
template <int Nq>
void SerialArm<Nq>::inertial_regressor(const JointVec& q, const JointVec& qd, const JointVec& qdd,
                                       InertialRegressor<Nq>& out) const noexcept {
  Rotations rotations;
  joint_rotations(q, rotations);
  out.setZero();
  Vector3 omega = Vector3::Zero();
  Vector3 omega_dot = Vector3::Zero();
  Vector3 accel = -gravity_base_mps2_;
  for (std::size_t j = 0; j < static_cast<std::size_t>(Nq); ++j) {
    const auto k = static_cast<Eigen::Index>(j);
    propagate_motion(j, rotations, qd, qdd, omega, omega_dot, accel);

    const Matrix3 omega_cross = detail::cross_matrix(omega);
    Eigen::Matrix<Scalar, 3, 10> force = Eigen::Matrix<Scalar, 3, 10>::Zero();
    Eigen::Matrix<Scalar, 3, 10> moment = Eigen::Matrix<Scalar, 3, 10>::Zero();
    force.col(kParameterMass) = accel;
    force.template block<3, 3>(0, kParameterFirstMoment) = detail::cross_matrix(omega_dot) + omega_cross * omega_cross;
    moment.template block<3, 3>(0, kParameterFirstMoment) = -detail::cross_matrix(accel);
    moment.template block<3, 6>(0, kParameterOriginInertia) =
        detail::inertia_product_matrix(omega_dot) + omega_cross * detail::inertia_product_matrix(omega);

    const Eigen::Index column = kParametersPerJoint * k;
    for (std::size_t i = j;; --i) {
      out.template block<1, 10>(static_cast<Eigen::Index>(i), column).noalias() = axis_[i].transpose() * moment;
      if (i == 0) break;
      force = rotations[i] * force;
      moment = rotations[i] * moment + detail::cross_matrix(origin_m_[i]) * force;
    }
    out(k, column + kParameterRotorInertia) = qdd(k);
    out(k, column + kParameterViscousFriction) = qd(k);
    out(k, column + kParameterCoulombFriction) = qd(k) > 0.0 ? 1.0 : (qd(k) < 0.0 ? -1.0 : 0.0);
  }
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
    const LinkInertial& body = links_[i];
    const Vector3 com_world = frames[i + 1] * body.com_m;
    energy -= body.mass_kg * gravity_mps2_.dot(com_world);
  }
  return energy;
}

template <class F>
decltype(auto) with_serial_arm(const JointChain& chain, F&& f) {
  static_assert(kMinChainJoints == 2 && kMaxChainJoints == 7, "with_serial_arm lists 2 to 7 joints");
  switch (chain.num_joints()) {
    case 2: return f(SerialArm<2>(chain));
    case 3: return f(SerialArm<3>(chain));
    case 4: return f(SerialArm<4>(chain));
    case 5: return f(SerialArm<5>(chain));
    case 6: return f(SerialArm<6>(chain));
    case 7: return f(SerialArm<7>(chain));
    default: break;
  }
  validate(chain);  // names the count and the range
  throw SetupError("with_serial_arm: unsupported joint count");
}

}  // namespace gpmpc::core
