// Parameters of a serial chain of Nq revolute joints in standard (distal)
// Denavit-Hartenberg form, as in Spong, Hutchinson and Vidyasagar, *Robot
// Modeling and Control* (2006):
//
//   T(i-1, i) = Rz(q_i + theta_offset_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i)
//
// Joint i turns about z_{i-1}; link i is rigid with DH frame i (the frame
// after the i-th transform). Its centre of mass is given in frame i and its
// inertia tensor about that centre of mass on frame-i axes. The tool point
// is a fixed point of frame Nq.
//
// Frame 0 (the base) sits in the world at base_position_m with orientation
// base_rotation (columns: the base axes in world coordinates). Gravity and
// every position, Jacobian and J̇q̇ the model reports are in the world frame.
// This lets the planar arm keep its own world axes (y horizontal, z up,
// joint axes along x) while its DH frame 0 has z0 along the joint axis.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "gpmpc/core/model/arm_types.hpp"

namespace gpmpc::core {

struct DhJoint {
  Scalar a_m = 0.0;
  Scalar alpha_rad = 0.0;
  Scalar d_m = 0.0;
  Scalar theta_offset_rad = 0.0;  // theta_i = q_i + theta_offset_rad
};

struct LinkInertial {
  Scalar mass_kg = 0.0;
  Vector3 com_m = Vector3::Zero();             // in DH frame i
  Matrix3 inertia_com_kgm2 = Matrix3::Zero();  // about the COM, frame-i axes
};

template <int Nq>
struct SerialArmParameters {
  static_assert(Nq >= 1, "a serial arm has at least one joint");

  std::array<DhJoint, Nq> dh{};
  std::array<LinkInertial, Nq> links{};
  // Reflected rotor (armature) inertia per joint, added to diag(M). It is
  // the usual simplified model: the rotors' gyroscopic coupling is ignored.
  JointVector<Nq> rotor_inertia_kgm2 = JointVector<Nq>::Zero();
  Vector3 tool_point_m = Vector3::Zero();       // in DH frame Nq
  Matrix3 base_rotation = Matrix3::Identity();  // world_R_frame0
  Vector3 base_position_m = Vector3::Zero();    // frame-0 origin in world
  Vector3 gravity_mps2{0.0, 0.0, -9.81};        // in world

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

enum class ParameterError {
  kNone,
  kNonFinite,
  kNonPositiveMass,
  kInertiaNotSymmetric,
  kInertiaNotPositiveSemidefinite,
  kInertiaViolatesTriangleInequality,
  kNegativeRotorInertia,
  kBaseRotationNotProper,
};

const char* to_string(ParameterError error) noexcept;

// A parameter error and the 1-based link (or joint) it concerns; link 0
// means the whole arm (base, gravity, tool).
struct ParameterCheck {
  ParameterError error = ParameterError::kNone;
  int link = 0;
  bool ok() const noexcept { return error == ParameterError::kNone; }
};

// Checks that the parameters describe a physical arm: finite numbers, mass
// > 0, a symmetric inertia tensor with eigenvalues ≥ 0 that obey the
// triangle inequality (each principal moment ≤ the sum of the other two),
// rotor inertia ≥ 0 and a proper rotation for the base.
template <int Nq>
ParameterCheck check_parameters(const SerialArmParameters<Nq>& p) noexcept {
  constexpr Scalar kTolerance = 1e-12;
  const auto finite3 = [](const Vector3& v) { return v.allFinite(); };
  if (!finite3(p.tool_point_m) || !finite3(p.base_position_m) || !finite3(p.gravity_mps2) ||
      !p.base_rotation.allFinite())
    return {ParameterError::kNonFinite, 0};
  const Matrix3 orthogonality = p.base_rotation.transpose() * p.base_rotation - Matrix3::Identity();
  if (orthogonality.cwiseAbs().maxCoeff() > 1e-9 || p.base_rotation.determinant() < 0.0)
    return {ParameterError::kBaseRotationNotProper, 0};
  for (int i = 0; i < Nq; ++i) {
    const auto index = static_cast<std::size_t>(i);
    const DhJoint& j = p.dh[index];
    const LinkInertial& link = p.links[index];
    if (!std::isfinite(j.a_m) || !std::isfinite(j.alpha_rad) || !std::isfinite(j.d_m) ||
        !std::isfinite(j.theta_offset_rad) || !std::isfinite(link.mass_kg) || !finite3(link.com_m) ||
        !link.inertia_com_kgm2.allFinite() || !std::isfinite(p.rotor_inertia_kgm2(i)))
      return {ParameterError::kNonFinite, i + 1};
    if (!(link.mass_kg > 0.0)) return {ParameterError::kNonPositiveMass, i + 1};
    const Matrix3& inertia = link.inertia_com_kgm2;
    const Scalar scale = std::max(inertia.cwiseAbs().maxCoeff(), kTolerance);
    if ((inertia - inertia.transpose()).cwiseAbs().maxCoeff() > kTolerance * scale)
      return {ParameterError::kInertiaNotSymmetric, i + 1};
    const Eigen::SelfAdjointEigenSolver<Matrix3> eigen(inertia, Eigen::EigenvaluesOnly);
    const Vector3 moments = eigen.eigenvalues();
    if (moments.minCoeff() < -kTolerance * scale) return {ParameterError::kInertiaNotPositiveSemidefinite, i + 1};
    if (moments(2) > moments(0) + moments(1) + kTolerance * scale)
      return {ParameterError::kInertiaViolatesTriangleInequality, i + 1};
    if (p.rotor_inertia_kgm2(i) < 0.0) return {ParameterError::kNegativeRotorInertia, i + 1};
  }
  return {};
}

// "link 3: mass must be > 0" and the like, for set-up error messages.
std::string describe(const ParameterCheck& check);

}  // namespace gpmpc::core
