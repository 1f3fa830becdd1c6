// The dynamic-parameter vector θ and the regressor Y(q, q̇, q̈): Y θ is the
// arm's RNEA torque (plus friction) for random states and random physical
// parameters, θ round-trips through the link inertials, the projection
// restores physical consistency and leaves a consistent θ alone, and the
// per-step calls allocate nothing.
#include <cmath>
#include <random>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "gpmpc/core/model/inertial_parameters.hpp"
#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "model_checks.hpp"
#include "support/allocation_counter.hpp"

namespace {

namespace core = gpmpc::core;

// A physical link drawn at random: mass in [0.3, 5] kg, COM within 0.2 m,
// principal moments from a random second moment Σ ≥ 0 (so the triangle
// inequality holds), turned by a random rotation.
core::JointDynamicParameters random_joint(std::mt19937& generator) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> symmetric(-1.0, 1.0);
  core::JointDynamicParameters p;
  p.link.mass_kg = 0.3 + 4.7 * unit(generator);
  p.link.com_m = 0.2 * core::Vector3(symmetric(generator), symmetric(generator), symmetric(generator));
  const core::Vector3 second_moment(0.001 + 0.05 * unit(generator), 0.001 + 0.05 * unit(generator),
                                    0.001 + 0.05 * unit(generator));
  const core::Matrix3 sigma = second_moment.asDiagonal();
  const core::Matrix3 principal = sigma.trace() * core::Matrix3::Identity() - sigma;
  const core::Matrix3 turn =
      Eigen::AngleAxisd(3.0 * symmetric(generator),
                        core::Vector3(symmetric(generator), symmetric(generator), symmetric(generator)).normalized())
          .matrix();
  p.link.inertia_com_kgm2 = turn * principal * turn.transpose();
  p.rotor_inertia_kgm2 = 0.02 * unit(generator);
  p.viscous_friction_nms = 0.5 * unit(generator);
  p.coulomb_friction_nm = 0.3 * unit(generator);
  return p;
}

template <int Nq>
core::InertialParameters<Nq> random_parameters(unsigned seed) {
  std::mt19937 generator(seed);
  core::InertialParameters<Nq> theta;
  for (int i = 0; i < Nq; ++i)
    core::write_joint_parameters(random_joint(generator),
                                 theta.template segment<core::kParametersPerJoint>(core::kParametersPerJoint * i));
  return theta;
}

template <int Nq>
core::JointVector<Nq> friction_torque(const core::InertialParameters<Nq>& theta, const core::JointVector<Nq>& qd) {
  core::JointVector<Nq> tau;
  for (int i = 0; i < Nq; ++i) {
    const double sign = qd(i) > 0.0 ? 1.0 : (qd(i) < 0.0 ? -1.0 : 0.0);
    tau(i) = theta(core::kParametersPerJoint * i + core::kParameterViscousFriction) * qd(i) +
             theta(core::kParametersPerJoint * i + core::kParameterCoulombFriction) * sign;
  }
  return tau;
}

// Y θ against RNEA on the chain's kinematics with θ's links, for random θ
// and states; returns the largest difference relative to 1 + |τ|∞.
template <int Nq>
double worst_regressor_error(const core::JointChain& chain, unsigned seeds) {
  double worst = 0.0;
  core::InertialRegressor<Nq> regressor;
  for (unsigned seed = 1; seed <= seeds; ++seed) {
    core::SerialArm<Nq> arm(chain);
    const core::InertialParameters<Nq> theta = random_parameters<Nq>(seed);
    REQUIRE(arm.set_inertial_parameters(theta));
    for (unsigned state = 0; state < 5; ++state) {
      const auto s = gpmpc::test::random_state<Nq>(100 * seed + state);
      arm.inertial_regressor(s.q, s.qd, s.qdd, regressor);
      const core::JointVector<Nq> expected = arm.inverse_dynamics(s.q, s.qd, s.qdd) + friction_torque(theta, s.qd);
      const core::JointVector<Nq> predicted = regressor * theta;
      worst = std::max(worst, (predicted - expected).cwiseAbs().maxCoeff() / (1.0 + expected.cwiseAbs().maxCoeff()));
    }
  }
  return worst;
}

}  // namespace

TEST_CASE("Y theta is the RNEA torque plus friction for random states and parameters", "[model][adaptive]") {
  CHECK(worst_regressor_error<5>(gpmpc::test::skew_chain(), 20) < 1e-10);
  CHECK(worst_regressor_error<2>(core::planar_two_link_chain(core::PlanarTwoLinkParameters{}), 20) < 1e-10);
  CHECK(worst_regressor_error<4>(core::wam4_chain(), 20) < 1e-10);
  // The arm's own θ (with its rotors and no friction) through Y is its RNEA.
  const core::SerialArm<4> wam(core::wam4_chain());
  const auto s = gpmpc::test::random_state<4>(7);
  core::InertialRegressor<4> regressor;
  wam.inertial_regressor(s.q, s.qd, s.qdd, regressor);
  const core::JointVector<4> tau = wam.inverse_dynamics(s.q, s.qd, s.qdd);
  CHECK((regressor * wam.inertial_parameters() - tau).cwiseAbs().maxCoeff() <
        1e-10 * (1.0 + tau.cwiseAbs().maxCoeff()));
  // Link j moves joints 1..j only: Y is upper block triangular.
  for (int i = 1; i < 4; ++i) CHECK(regressor.block(i, 0, 1, core::kParametersPerJoint * i).isZero(0.0));
}

TEST_CASE("theta round-trips through the link inertials, and a refused theta leaves the arm as it was",
          "[model][adaptive]") {
  std::mt19937 generator(5);
  for (int k = 0; k < 20; ++k) {
    const core::JointDynamicParameters p = random_joint(generator);
    Eigen::Matrix<double, core::kParametersPerJoint, 1> block;
    core::write_joint_parameters(p, block);
    const core::JointDynamicParameters back = core::read_joint_parameters(block);
    CHECK(std::abs(back.link.mass_kg - p.link.mass_kg) < 1e-14);
    CHECK((back.link.com_m - p.link.com_m).cwiseAbs().maxCoeff() < 1e-14);
    CHECK((back.link.inertia_com_kgm2 - p.link.inertia_com_kgm2).cwiseAbs().maxCoeff() < 1e-14);
    CHECK(back.rotor_inertia_kgm2 == p.rotor_inertia_kgm2);
    CHECK(back.viscous_friction_nms == p.viscous_friction_nms);
    CHECK(back.coulomb_friction_nm == p.coulomb_friction_nm);
  }
  core::SerialArm<5> arm(gpmpc::test::skew_chain());
  const core::InertialParameters<5> original = arm.inertial_parameters();
  const auto s = gpmpc::test::random_state<5>(3);
  const core::JointVector<5> tau = arm.inverse_dynamics(s.q, s.qd, s.qdd);
  core::InertialParameters<5> bad = random_parameters<5>(9);
  bad(core::kParametersPerJoint * 2 + core::kParameterMass) = 0.0;
  CHECK_FALSE(arm.set_inertial_parameters(bad));
  bad = random_parameters<5>(9);
  bad(core::kParametersPerJoint * 4 + core::kParameterOriginInertia + 1) = std::nan("");
  CHECK_FALSE(arm.set_inertial_parameters(bad));
  bad = random_parameters<5>(9);
  bad(core::kParametersPerJoint * 1 + core::kParameterRotorInertia) = -0.1;
  CHECK_FALSE(arm.set_inertial_parameters(bad));
  CHECK(arm.inertial_parameters() == original);
  CHECK(arm.inverse_dynamics(s.q, s.qd, s.qdd) == tau);
  // Setting the arm's own θ back changes its dynamics by rounding only.
  REQUIRE(arm.set_inertial_parameters(original));
  CHECK((arm.inverse_dynamics(s.q, s.qd, s.qdd) - tau).cwiseAbs().maxCoeff() <
        1e-12 * (1.0 + tau.cwiseAbs().maxCoeff()));
}

TEST_CASE("the projection leaves a physical block alone and makes any other one physical", "[model][adaptive]") {
  std::mt19937 generator(21);
  std::normal_distribution<double> noise(0.0, 1.0);
  int moved = 0;
  for (int k = 0; k < 200; ++k) {
    Eigen::Matrix<double, core::kParametersPerJoint, 1> block;
    core::write_joint_parameters(random_joint(generator), block);
    const auto physical = block;
    CHECK_FALSE(core::project_physical(block, 1e-3, 0.0).changed());
    CHECK(block == physical);  // bit for bit
    // Perturb everything, often far enough to break the mass, the
    // inertia's triangle inequality, the rotor or the friction.
    for (int e = 0; e < core::kParametersPerJoint; ++e) block(e) += (k % 2 == 0 ? 0.05 : 2.0) * noise(generator);
    const core::ProjectionOutcome outcome = core::project_physical(block, 1e-3, 1e-6);
    moved += outcome.changed() ? 1 : 0;
    const core::JointDynamicParameters p = core::read_joint_parameters(block);
    core::SerialArmParameters<1> one;
    one.links[0] = p.link;
    one.rotor_inertia_kgm2(0) = p.rotor_inertia_kgm2;
    const core::ParameterCheck check = core::check_parameters(one);
    INFO("case " << k << ": " << core::describe(check));
    CHECK(check.ok());
    CHECK(p.link.mass_kg >= 1e-3);
    CHECK(p.viscous_friction_nms >= 0.0);
    CHECK(p.coulomb_friction_nm >= 0.0);
    // Idempotent up to rounding: a projected block is consistent, so it
    // stays (a floored eigenvalue recomputed may land a few ulps below).
    const auto projected = block;
    core::project_physical(block, 1e-3, 1e-6);
    CHECK((block - projected).cwiseAbs().maxCoeff() <= 1e-12 * (1.0 + projected.cwiseAbs().maxCoeff()));
  }
  CHECK(moved > 100);  // the perturbations did test the projection
}

TEST_CASE("the regressor and a parameter update allocate nothing", "[model][adaptive][alloc]") {
  core::SerialArm<4> arm(core::wam4_chain());
  const core::InertialParameters<4> theta = random_parameters<4>(2);
  const auto s = gpmpc::test::random_state<4>(4);
  core::InertialRegressor<4> regressor;
  Eigen::Matrix<double, core::kParametersPerJoint, 1> block = theta.head<core::kParametersPerJoint>();
  gpmpc::test::NoAllocationGuard guard;
  arm.inertial_regressor(s.q, s.qd, s.qdd, regressor);
  const bool set = arm.set_inertial_parameters(theta);
  core::project_physical(block, 1e-3, 1e-6);
  const auto allocations = guard.stop();
  CHECK(allocations == 0);
  CHECK(set);
  CHECK(std::isfinite(regressor.sum() + block.sum()));
}
