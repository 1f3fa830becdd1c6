// Fixed-size types shared by the arm models, and the task-space kinematics
// record the controller reads every step.
//
// Units: m, rad, kg, kg·m², N·m, s. All vectors of the task space are in the
// world frame of the model (see SerialArmParameters for how the arm's base
// sits in it).
#pragma once

#include <array>
#include <cassert>

#include <Eigen/Core>

namespace gpmpc::core {

// Redeclaring this alias to the same type elsewhere in gpmpc::core is legal.
using Scalar = double;

using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;

template <int Nq>
using JointVector = Eigen::Matrix<Scalar, Nq, 1>;  // Nq
template <int Nq>
using JointMatrix = Eigen::Matrix<Scalar, Nq, Nq>;  // Nq x Nq

// Position, velocity and first-order terms of a task point (the tool point,
// or Nx chosen coordinates of it) at one joint state (q, q̇):
//   x, ẋ = J q̇, J = ∂x/∂q, J̇ = dJ/dt = Σ_k ∂J/∂q_k q̇_k,
//   J̇ q̇ = ẍ − J q̈ (the acceleration at q̈ = 0).
// The MPC predicts with a_k = J̇ q̇_k + J q̈_k, J and J̇ frozen at the
// current state (mpc/horizon_prediction.hpp).
template <int Nq, int Nx>
struct TaskKinematics {
  Eigen::Matrix<Scalar, Nx, 1> position_m;            // Nx
  Eigen::Matrix<Scalar, Nx, 1> velocity_mps;          // Nx
  Eigen::Matrix<Scalar, Nx, Nq> jacobian;             // Nx x Nq, m/rad
  Eigen::Matrix<Scalar, Nx, Nq> jacobian_dot;         // Nx x Nq, m/(rad·s)
  Eigen::Matrix<Scalar, Nx, 1> jacobian_dot_qd_mps2;  // Nx

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

template <int Nq>
using ToolKinematics = TaskKinematics<Nq, 3>;

// Which world coordinates (0 = x, 1 = y, 2 = z) of the tool point form the
// task space, in order. The planar arm uses {1, 2}: (y, z).
template <int Nx>
struct TaskRows {
  std::array<int, Nx> rows;
};

inline constexpr TaskRows<3> kAllTaskRows{{0, 1, 2}};

// Copies the chosen rows of the 3-D tool kinematics into a task record.
template <int Nq, int Nx>
void select_task_rows(const ToolKinematics<Nq>& tool, const TaskRows<Nx>& rows, TaskKinematics<Nq, Nx>& task) noexcept {
  for (int r = 0; r < Nx; ++r) {
    const int row = rows.rows[static_cast<std::size_t>(r)];
    assert(row >= 0 && row < 3);
    task.position_m(r) = tool.position_m(row);
    task.velocity_mps(r) = tool.velocity_mps(row);
    task.jacobian.row(r) = tool.jacobian.row(row);
    task.jacobian_dot.row(r) = tool.jacobian_dot.row(row);
    task.jacobian_dot_qd_mps2(r) = tool.jacobian_dot_qd_mps2(row);
  }
}

}  // namespace gpmpc::core
