// The dynamic parameters of a serial arm as one vector θ, in which inverse
// dynamics is linear:
//
//   τ = Y(q, q̇, q̈) θ        (SerialArm<Nq>::inertial_regressor)
//
// Per joint i (0-based), kParametersPerJoint entries starting at
// kParametersPerJoint · i, all in link i's frame (JointChain):
//   0       m              mass, kg
//   1..3    m c            first moment (mass times COM), kg·m
//   4..9    I_o            inertia about link i's origin (not the COM),
//                          Ixx, Ixy, Ixz, Iyy, Iyz, Izz, kg·m²
//   10      rotor          reflected rotor inertia, kg·m²
//   11      viscous        viscous friction b, N·m·s/rad:  τ_i += b q̇_i
//   12      Coulomb        Coulomb friction c, N·m:        τ_i += c sign(q̇_i)
// The first moment and the inertia about the origin, rather than the COM
// and the inertia about it, are what make τ linear in θ (Khalil &
// Dombre, *Modeling, Identification and Control of Robots*, 2002, §9.3):
//   I_o = I_c + m (cᵀc 1 − c cᵀ).
//
// Physical consistency (what project_physical() restores): m > 0, and the
// rotational inertia about the COM is that of some mass distribution,
// i.e. its principal moments obey the triangle inequality. That holds
// exactly when the second moment of the distribution,
//   Σ = ½ tr(I_c) 1 − I_c,
// is positive semidefinite (Wensing, Kim & Slotine, "Linear matrix
// inequalities for physically consistent inertial parameter
// identification", IEEE RA-L 2018); rotor inertia and friction are ≥ 0.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "gpmpc/core/model/arm_types.hpp"
#include "gpmpc/core/model/serial_arm_parameters.hpp"

namespace gpmpc::core {

inline constexpr int kParametersPerJoint = 13;

// Offsets inside one joint's block.
enum InertialParameterIndex : int {
  kParameterMass = 0,
  kParameterFirstMoment = 1,    // 3 entries
  kParameterOriginInertia = 4,  // 6 entries: xx, xy, xz, yy, yz, zz
  kParameterRotorInertia = 10,
  kParameterViscousFriction = 11,
  kParameterCoulombFriction = 12,
};

template <int Nq>
using InertialParameters = Eigen::Matrix<Scalar, kParametersPerJoint * Nq, 1>;
template <int Nq>
using InertialRegressor = Eigen::Matrix<Scalar, Nq, kParametersPerJoint * Nq>;

// One joint's share of θ in the units of LinkInertial.
struct JointDynamicParameters {
  LinkInertial link;
  Scalar rotor_inertia_kgm2 = 0.0;
  Scalar viscous_friction_nms = 0.0;
  Scalar coulomb_friction_nm = 0.0;
};

// The symmetric 3 x 3 tensor of its six entries xx, xy, xz, yy, yz, zz.
template <class Six>
Matrix3 symmetric_from_entries(const Six& e) noexcept {
  Matrix3 m;
  m << e(0), e(1), e(2),  //
      e(1), e(3), e(4),   //
      e(2), e(4), e(5);
  return m;
}

// The six entries xx, xy, xz, yy, yz, zz of a symmetric tensor.
template <class Six>
void write_symmetric_entries(const Matrix3& m, Six&& e) noexcept {
  e(0) = m(0, 0);
  e(1) = m(0, 1);
  e(2) = m(0, 2);
  e(3) = m(1, 1);
  e(4) = m(1, 2);
  e(5) = m(2, 2);
}

// Writes one joint's block of θ (13 entries) from its parameters.
template <class Block>
void write_joint_parameters(const JointDynamicParameters& p, Block&& block) noexcept {
  const Scalar m = p.link.mass_kg;
  const Vector3& c = p.link.com_m;
  const Matrix3 origin = p.link.inertia_com_kgm2 + m * (c.squaredNorm() * Matrix3::Identity() - c * c.transpose());
  block(kParameterMass) = m;
  block.template segment<3>(kParameterFirstMoment) = m * c;
  write_symmetric_entries(origin, block.template segment<6>(kParameterOriginInertia));
  block(kParameterRotorInertia) = p.rotor_inertia_kgm2;
  block(kParameterViscousFriction) = p.viscous_friction_nms;
  block(kParameterCoulombFriction) = p.coulomb_friction_nm;
}

// The parameters of one joint's block of θ. The mass must be > 0 (project
// first when it may not be).
template <class Block>
JointDynamicParameters read_joint_parameters(const Block& block) noexcept {
  JointDynamicParameters p;
  const Scalar m = block(kParameterMass);
  const Vector3 c = block.template segment<3>(kParameterFirstMoment) / m;
  const Matrix3 origin = symmetric_from_entries(block.template segment<6>(kParameterOriginInertia));
  p.link.mass_kg = m;
  p.link.com_m = c;
  p.link.inertia_com_kgm2 = origin - m * (c.squaredNorm() * Matrix3::Identity() - c * c.transpose());
  p.rotor_inertia_kgm2 = block(kParameterRotorInertia);
  p.viscous_friction_nms = block(kParameterViscousFriction);
  p.coulomb_friction_nm = block(kParameterCoulombFriction);
  return p;
}

// How far project_physical() had to move a block, for the caller's counters.
struct ProjectionOutcome {
  bool mass_raised = false;    // the mass was below the floor
  bool inertia_moved = false;  // Σ had a negative eigenvalue (or one below the floor)
  bool other_clamped = false;  // a negative rotor inertia or friction was set to 0
  bool changed() const noexcept { return mass_raised || inertia_moved || other_clamped; }
};

// Moves one joint's block of θ to the nearest physically consistent one, in
// this sense: the mass to at least min_mass_kg (the first moment kept), Σ's
// eigenvalues to at least min_second_moment_kgm2 (each eigenvector kept:
// the Frobenius-nearest Σ above the floor), rotor inertia and friction to
// at least 0. A consistent block is returned unchanged, bit for bit.
template <class Block>
ProjectionOutcome project_physical(Block&& block, Scalar min_mass_kg, Scalar min_second_moment_kgm2) noexcept {
  ProjectionOutcome outcome;
  Scalar m = block(kParameterMass);
  if (!(m >= min_mass_kg)) {
    // The first moment is kept (it is what gravity's torque identifies);
    // keeping the COM instead would blow it up when the mass is near 0.
    m = min_mass_kg;
    block(kParameterMass) = m;
    outcome.mass_raised = true;
  }
  const Vector3 c = block.template segment<3>(kParameterFirstMoment) / m;
  const Matrix3 parallel = m * (c.squaredNorm() * Matrix3::Identity() - c * c.transpose());
  const Matrix3 com_inertia = symmetric_from_entries(block.template segment<6>(kParameterOriginInertia)) - parallel;
  const Matrix3 second_moment = 0.5 * com_inertia.trace() * Matrix3::Identity() - com_inertia;
  const Eigen::SelfAdjointEigenSolver<Matrix3> eigen(second_moment);
  if (eigen.eigenvalues().minCoeff() < min_second_moment_kgm2) {
    const Vector3 floored = eigen.eigenvalues().cwiseMax(min_second_moment_kgm2);
    const Matrix3 sigma = eigen.eigenvectors() * floored.asDiagonal() * eigen.eigenvectors().transpose();
    // I_c = tr(Σ) 1 − Σ inverts Σ = ½ tr(I_c) 1 − I_c.
    const Matrix3 origin = sigma.trace() * Matrix3::Identity() - sigma + parallel;
    write_symmetric_entries(origin, block.template segment<6>(kParameterOriginInertia));
    outcome.inertia_moved = true;
  }
  for (const int index : {kParameterRotorInertia, kParameterViscousFriction, kParameterCoulombFriction}) {
    if (!(block(index) >= 0.0)) {
      block(index) = 0.0;
      outcome.other_clamped = true;
    }
  }
  return outcome;
}

}  // namespace gpmpc::core
