// Finite-difference and independent reference computations shared by the
// model tests.
#pragma once

#include <random>
#include <string>

#include <Eigen/Core>

#include "gpmpc/core/model/arm_types.hpp"
#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/serial_arm.hpp"

namespace gpmpc::test {

template <int Nq>
struct JointState {
  core::JointVector<Nq> q, qd, qdd;
};

// Five joints, nothing lined up: each origin turned about a skew axis, each
// joint axis skew, COMs off the axes, full inertia tensors.
inline core::JointChain skew_chain() {
  core::JointChain chain;
  chain.name = "skew";
  chain.source = "test:skew";
  for (int i = 0; i < 5; ++i) {
    core::ChainJoint j;
    j.name = "j" + std::to_string(i + 1);
    j.link_name = "l" + std::to_string(i + 1);
    j.origin_rotation = Eigen::AngleAxisd(0.3 + 0.2 * i, core::Vector3(1.0, 2.0, -0.5 + i).normalized()).matrix();
    j.origin_position_m = core::Vector3(0.05 * i, 0.2 + 0.01 * i, -0.03);
    j.axis = core::Vector3(0.2 * i - 0.3, 1.0, 0.5).normalized();
    j.link.mass_kg = 3.0 - 0.4 * i;
    j.link.com_m = core::Vector3(0.01, 0.1 + 0.02 * i, -0.02);
    j.link.inertia_com_kgm2 << 0.05, 0.004, -0.002,  //
        0.004, 0.04, 0.003,                          //
        -0.002, 0.003, 0.03;
    j.rotor_inertia_kgm2 = 0.01 * i;
    chain.joints.push_back(j);
  }
  chain.tool_point_m = core::Vector3(0.0, 0.15, 0.02);
  chain.base_rotation = Eigen::AngleAxisd(0.4, core::Vector3::UnitY()).matrix();
  chain.base_position_m = core::Vector3(0.1, -0.2, 0.3);
  return chain;
}

// Reproducible states: q in [-π, π], q̇ in [-2, 2] rad/s, q̈ in [-3, 3] rad/s².
template <int Nq>
JointState<Nq> random_state(unsigned seed) {
  std::mt19937 generator(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  JointState<Nq> s;
  for (int i = 0; i < Nq; ++i) {
    s.q(i) = 3.141592653589793 * unit(generator);
    s.qd(i) = 2.0 * unit(generator);
    s.qdd(i) = 3.0 * unit(generator);
  }
  return s;
}

// Ṁ along q(t) = q + t q̇ by central differences of M.
template <class Model>
typename Model::JointMat mass_matrix_rate(const Model& model, const typename Model::JointVec& q,
                                          const typename Model::JointVec& qd) {
  constexpr double kStep = 1e-5;
  using JointVec = typename Model::JointVec;
  return (model.mass_matrix(JointVec(q + kStep * qd)) - model.mass_matrix(JointVec(q - kStep * qd))) / (2.0 * kStep);
}

// ∂p/∂q of the tool point by central differences.
template <class Model>
Eigen::Matrix<double, 3, Model::kNq> tool_jacobian_by_differences(const Model& model,
                                                                  const typename Model::JointVec& q) {
  constexpr double kStep = 1e-6;
  using JointVec = typename Model::JointVec;
  Eigen::Matrix<double, 3, Model::kNq> jacobian;
  for (int j = 0; j < Model::kNq; ++j) {
    const JointVec dq = kStep * JointVec::Unit(j);
    jacobian.col(j) = (model.tool_position(JointVec(q + dq)) - model.tool_position(JointVec(q - dq))) / (2.0 * kStep);
  }
  return jacobian;
}

// J̇ = d/dt J(q + t q̇) by central differences.
template <class Model>
Eigen::Matrix<double, 3, Model::kNq> jacobian_dot_by_differences(const Model& model, const typename Model::JointVec& q,
                                                                 const typename Model::JointVec& qd) {
  constexpr double kStep = 1e-5;
  using JointVec = typename Model::JointVec;
  core::ToolKinematics<Model::kNq> ahead, behind;
  model.tool_kinematics(JointVec(q + kStep * qd), qd, ahead);
  model.tool_kinematics(JointVec(q - kStep * qd), qd, behind);
  return (ahead.jacobian - behind.jacobian) / (2.0 * kStep);
}

// d/dt (J q̇) at q̈ = 0, i.e. J̇ q̇, by central differences along q + t q̇.
template <class Model>
core::Vector3 jacobian_dot_qd_by_differences(const Model& model, const typename Model::JointVec& q,
                                             const typename Model::JointVec& qd) {
  constexpr double kStep = 1e-5;
  using JointVec = typename Model::JointVec;
  core::ToolKinematics<Model::kNq> ahead, behind;
  model.tool_kinematics(JointVec(q + kStep * qd), qd, ahead);
  model.tool_kinematics(JointVec(q - kStep * qd), qd, behind);
  return (ahead.velocity_mps - behind.velocity_mps) / (2.0 * kStep);
}

// g(q) = ∂(potential energy)/∂q by central differences.
template <class Model>
typename Model::JointVec gravity_by_differences(const Model& model, const typename Model::JointVec& q) {
  constexpr double kStep = 1e-6;
  using JointVec = typename Model::JointVec;
  JointVec gravity;
  for (int j = 0; j < Model::kNq; ++j) {
    const JointVec dq = kStep * JointVec::Unit(j);
    gravity(j) = (model.potential_energy(JointVec(q + dq)) - model.potential_energy(JointVec(q - dq))) / (2.0 * kStep);
  }
  return gravity;
}

// M(q) = Σ m_i Jv_iᵀ Jv_i + Jw_iᵀ (R_i I_i R_iᵀ) Jw_i + diag(rotor), built in
// the world frame from the link frames (link i's frame, in which joint i's
// axis and link i's inertial are given): independent of the RNEA.
template <int Nq>
core::JointMatrix<Nq> mass_matrix_by_jacobians(const core::SerialArm<Nq>& arm, const core::JointVector<Nq>& q) {
  typename core::SerialArm<Nq>::LinkFrames frames;
  arm.link_frames(q, frames);
  core::JointMatrix<Nq> mass = arm.rotor_inertia_kgm2().asDiagonal();
  for (int i = 0; i < Nq; ++i) {
    const auto& link = arm.link_inertial(i);
    const auto& frame = frames[static_cast<std::size_t>(i + 1)];
    const core::Vector3 com = frame * link.com_m;
    Eigen::Matrix<double, 3, Nq> jv = Eigen::Matrix<double, 3, Nq>::Zero();
    Eigen::Matrix<double, 3, Nq> jw = Eigen::Matrix<double, 3, Nq>::Zero();
    for (int j = 0; j <= i; ++j) {
      // Joint j turns link j about its axis through link j's origin.
      const auto& joint_frame = frames[static_cast<std::size_t>(j + 1)];
      const core::Vector3 axis = joint_frame.linear() * arm.joint_axis(j);
      jw.col(j) = axis;
      jv.col(j) = axis.cross(com - joint_frame.translation());
    }
    const core::Matrix3 inertia_world = frame.linear() * link.inertia_com_kgm2 * frame.linear().transpose();
    mass += link.mass_kg * jv.transpose() * jv + jw.transpose() * inertia_world * jw;
  }
  return mass;
}

}  // namespace gpmpc::test
