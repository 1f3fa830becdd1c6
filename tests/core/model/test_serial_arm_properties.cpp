// Structural properties every rigid-body model must have, checked on the
// general RNEA model for the WAM (each parameter choice) and the planar arm,
// and on the planar closed form.
#include <cmath>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "model_checks.hpp"

namespace {

using gpmpc::core::SerialArm;

template <class Model>
void check_mass_matrix(const Model& model, const typename Model::JointVec& q) {
  const auto mass = model.mass_matrix(q);
  const double scale = mass.cwiseAbs().maxCoeff();
  CHECK((mass - mass.transpose()).cwiseAbs().maxCoeff() < 1e-14 * scale);
  const Eigen::SelfAdjointEigenSolver<typename Model::JointMat> eigen(mass);
  CHECK(eigen.eigenvalues().minCoeff() > 1e-4);
}

template <class Model>
void check_velocity_terms(const Model& model, const typename Model::JointVec& q, const typename Model::JointVec& qd) {
  using JointMat = typename Model::JointMat;
  const JointMat coriolis = model.coriolis_matrix(q, qd);
  const JointMat n = gpmpc::test::mass_matrix_rate(model, q, qd) - 2.0 * coriolis;
  const double scale = std::max(1.0, coriolis.cwiseAbs().maxCoeff());
  CHECK((n + n.transpose()).cwiseAbs().maxCoeff() < 1e-8 * scale);
  // The Christoffel C agrees with the RNEA's velocity terms: C q̇ = V − g.
  const typename Model::JointVec rnea_velocity_terms = model.bias_forces(q, qd) - model.gravity_torques(q);
  CHECK((coriolis * qd - rnea_velocity_terms).cwiseAbs().maxCoeff() < 1e-9 * scale);
}

template <class Model>
void check_kinematics(const Model& model, const typename Model::JointVec& q, const typename Model::JointVec& qd) {
  gpmpc::core::ToolKinematics<Model::kNq> tool;
  model.tool_kinematics(q, qd, tool);
  CHECK((tool.position_m - model.tool_position(q)).norm() < 1e-15);
  CHECK((tool.jacobian - gpmpc::test::tool_jacobian_by_differences(model, q)).cwiseAbs().maxCoeff() < 1e-8);
  CHECK((tool.velocity_mps - tool.jacobian * qd).norm() < 1e-14);
  CHECK((tool.jacobian_dot - gpmpc::test::jacobian_dot_by_differences(model, q, qd)).cwiseAbs().maxCoeff() < 1e-7);
  CHECK((tool.jacobian_dot_qd_mps2 - gpmpc::test::jacobian_dot_qd_by_differences(model, q, qd)).norm() < 1e-7);
}

template <class Model>
void check_dynamics(const Model& model, const gpmpc::test::JointState<Model::kNq>& s) {
  using JointVec = typename Model::JointVec;
  const JointVec tau = model.inverse_dynamics(s.q, s.qd, s.qdd);
  CHECK((tau - (model.mass_matrix(s.q) * s.qdd + model.bias_forces(s.q, s.qd))).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((model.forward_dynamics(s.q, s.qd, tau) - s.qdd).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((model.gravity_torques(s.q) - gpmpc::test::gravity_by_differences(model, s.q)).cwiseAbs().maxCoeff() < 1e-7);
}

template <class Model>
void check_all(const Model& model, unsigned seed) {
  const auto s = gpmpc::test::random_state<Model::kNq>(seed);
  CAPTURE(seed, s.q.transpose(), s.qd.transpose());
  check_mass_matrix(model, s.q);
  check_velocity_terms(model, s.q, s.qd);
  check_kinematics(model, s.q, s.qd);
  check_dynamics(model, s);
}

}  // namespace

TEST_CASE("WAM model: M symmetric positive definite, Mdot - 2C skew, J and g match differences", "[model][wam]") {
  using gpmpc::core::Wam4Options;
  using gpmpc::core::Wam4ProductsOfInertia;
  using gpmpc::core::Wam4RotorInertia;
  using gpmpc::core::Wam4Tool;
  Wam4Options options;
  SECTION("recommended") {}
  SECTION("libbarrett products of inertia") {
    options.products_of_inertia = Wam4ProductsOfInertia::kAsPrintedLibbarrett;
  }
  SECTION("rotor inertia, 0.36 m tool") {
    options.rotor_inertia = Wam4RotorInertia::kReflectedDiagonal;
    options.tool = Wam4Tool::kLibbarrettToolplate;
  }
  const SerialArm<4> arm(gpmpc::core::wam4_parameters(options));
  const auto seed = GENERATE(range(1u, 16u));
  check_all(arm, seed);
  // The RNEA mass matrix equals the Jacobian-sum one built in the world frame.
  const auto s = gpmpc::test::random_state<4>(seed);
  CHECK((arm.mass_matrix(s.q) - gpmpc::test::mass_matrix_by_jacobians(arm, s.q)).cwiseAbs().maxCoeff() < 1e-13);
}

TEST_CASE("planar models: M symmetric positive definite, Mdot - 2C skew, J and g match differences",
          "[model][planar]") {
  const gpmpc::core::PlanarTwoLinkParameters parameters;
  const auto seed = GENERATE(range(1u, 16u));
  SECTION("closed form") { check_all(gpmpc::core::PlanarTwoLinkArm(parameters), seed); }
  SECTION("DH form") { check_all(SerialArm<2>(gpmpc::core::planar_two_link_serial_parameters(parameters)), seed); }
}

TEST_CASE("serial arm parameters are checked at set-up", "[model]") {
  auto parameters = gpmpc::core::wam4_parameters();
  CHECK(gpmpc::core::check_parameters(parameters).ok());

  SECTION("mass") {
    parameters.links[2].mass_kg = 0.0;
    const auto check = gpmpc::core::check_parameters(parameters);
    CHECK(check.error == gpmpc::core::ParameterError::kNonPositiveMass);
    CHECK(check.link == 3);
  }
  SECTION("triangle inequality") {
    parameters.links[0].inertia_com_kgm2(2, 2) = 1.0;  // > Ixx + Iyy
    CHECK(gpmpc::core::check_parameters(parameters).error ==
          gpmpc::core::ParameterError::kInertiaViolatesTriangleInequality);
  }
  SECTION("not finite") {
    parameters.dh[1].d_m = std::nan("");
    CHECK(gpmpc::core::check_parameters(parameters).error == gpmpc::core::ParameterError::kNonFinite);
  }
  SECTION("base rotation") {
    parameters.base_rotation(0, 0) = -1.0;  // a reflection
    CHECK(gpmpc::core::check_parameters(parameters).error == gpmpc::core::ParameterError::kBaseRotationNotProper);
  }
  CHECK_THROWS_AS(SerialArm<4>(parameters), gpmpc::core::SetupError);
}
