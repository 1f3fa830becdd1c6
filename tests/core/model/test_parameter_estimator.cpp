// The online parameter estimate: on a simulated arm whose nominal model is
// 20 % off, the estimate predicts the arm's torque far better than the
// nominal after a few seconds of motion; its safeguards (no excitation, a
// bounded step, the projection, the fallback) each act and are counted; and
// an update allocates nothing.
#include <cmath>
#include <memory>

#include <catch2/catch.hpp>

#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/model_error.hpp"
#include "gpmpc/core/model/parameter_estimator.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "model_checks.hpp"
#include "support/allocation_counter.hpp"

namespace {

namespace core = gpmpc::core;

constexpr double kPeriod = 0.01;
constexpr int kSubsteps = 10;

// The true arm driven by torque held over each period: RK4 at 1 ms.
template <int Nq>
struct Plant {
  core::SerialArm<Nq> arm;
  core::JointVector<Nq> q = core::JointVector<Nq>::Zero();
  core::JointVector<Nq> qd = core::JointVector<Nq>::Zero();

  void advance(const core::JointVector<Nq>& tau) {
    const double h = kPeriod / kSubsteps;
    const auto accel = [&](const core::JointVector<Nq>& qq, const core::JointVector<Nq>& vv) {
      return arm.forward_dynamics(qq, vv, tau);
    };
    for (int k = 0; k < kSubsteps; ++k) {
      const core::JointVector<Nq> a1 = accel(q, qd);
      const core::JointVector<Nq> a2 = accel(q + 0.5 * h * qd, qd + 0.5 * h * a1);
      const core::JointVector<Nq> a3 = accel(q + 0.5 * h * (qd + 0.5 * h * a1), qd + 0.5 * h * a2);
      const core::JointVector<Nq> a4 = accel(q + h * (qd + 0.5 * h * a2), qd + h * a3);
      q += h * qd + h * h / 6.0 * (a1 + a2 + a3);
      qd += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    }
  }
};

// A smooth multi-sine reference and the torque that follows it: the
// nominal model's inverse dynamics plus PD on the error (so the data are
// what a controller with the wrong model would produce).
template <int Nq>
core::JointVector<Nq> excitation_torque(const core::SerialArm<Nq>& model, const Plant<Nq>& plant, double t) {
  core::JointVector<Nq> q_ref, qd_ref, qdd_ref;
  for (int i = 0; i < Nq; ++i) {
    const double w1 = 1.1 + 0.37 * i;
    const double w2 = 2.3 + 0.51 * i;
    q_ref(i) = 0.6 * std::sin(w1 * t + i) + 0.3 * std::sin(w2 * t);
    qd_ref(i) = 0.6 * w1 * std::cos(w1 * t + i) + 0.3 * w2 * std::cos(w2 * t);
    qdd_ref(i) = -0.6 * w1 * w1 * std::sin(w1 * t + i) - 0.3 * w2 * w2 * std::sin(w2 * t);
  }
  const core::JointVector<Nq> qdd_command = qdd_ref + 100.0 * (q_ref - plant.q) + 20.0 * (qd_ref - plant.qd);
  return model.inverse_dynamics(plant.q, plant.qd, qdd_command);
}

struct Run {
  double nominal_rms_nm = 0.0;   // the nominal θ's torque prediction error over the last seconds
  double estimate_rms_nm = 0.0;  // the estimate's
};

// Runs the plant for `seconds`, updating the estimator every period, and
// measures both models' torque prediction (inverse dynamics at the true
// state and acceleration) over the last quarter.
template <int Nq>
Run run_estimation(const core::JointChain& truth, core::ParameterEstimator<Nq>& estimator, double seconds) {
  Plant<Nq> plant{core::SerialArm<Nq>(truth)};
  core::SerialArm<Nq> nominal_model(truth);
  REQUIRE(nominal_model.set_inertial_parameters(estimator.nominal()));
  core::SerialArm<Nq> estimated_model = nominal_model;
  const int steps = static_cast<int>(seconds / kPeriod);
  double nominal_sum = 0.0;
  double estimate_sum = 0.0;
  int measured = 0;
  for (int k = 0; k < steps; ++k) {
    const core::JointVector<Nq> tau = excitation_torque(nominal_model, plant, k * kPeriod);
    const core::JointVector<Nq> q0 = plant.q;
    const core::JointVector<Nq> qd0 = plant.qd;
    const core::JointVector<Nq> qdd0 = plant.arm.forward_dynamics(q0, qd0, tau);
    if (k >= 3 * steps / 4) {
      REQUIRE(estimated_model.set_inertial_parameters(estimator.parameters()));
      nominal_sum += (nominal_model.inverse_dynamics(q0, qd0, qdd0) - tau).squaredNorm();
      estimate_sum += (estimated_model.inverse_dynamics(q0, qd0, qdd0) - tau).squaredNorm();
      ++measured;
    }
    plant.advance(tau);
    estimator.update(q0, qd0, plant.q, plant.qd, tau);
  }
  return {std::sqrt(nominal_sum / (measured * Nq)), std::sqrt(estimate_sum / (measured * Nq))};
}

template <int Nq>
core::InertialParameters<Nq> nominal_of(const core::JointChain& truth, double error) {
  const core::JointChain model = core::controller_model_chain(truth, {error, core::ModelErrorPattern::kAlternating});
  return core::SerialArm<Nq>(model).inertial_parameters();
}

}  // namespace

TEST_CASE("the estimate predicts the arm's torque far better than a 20 % wrong nominal", "[model][adaptive]") {
  SECTION("WAM") {
    const core::JointChain truth = core::wam4_chain();
    auto estimator = std::make_unique<core::ParameterEstimator<4>>(core::SerialArm<4>(truth), nominal_of<4>(truth, 0.2),
                                                                   core::ParameterEstimatorSettings{});
    const Run run = run_estimation(truth, *estimator, 20.0);
    INFO("nominal " << run.nominal_rms_nm << " N m, estimate " << run.estimate_rms_nm << " N m");
    CHECK(run.nominal_rms_nm > 0.1);
    CHECK(run.estimate_rms_nm < 0.1 * run.nominal_rms_nm);
    CHECK(estimator->counters().updates > 1500);
    CHECK_FALSE(estimator->fallen_back());
    CHECK(estimator->counters().fallbacks == 0);
    CHECK(estimator->counters().resets == 0);
  }
  SECTION("planar arm") {
    const core::JointChain truth = core::planar_two_link_chain(core::PlanarTwoLinkParameters{});
    auto estimator = std::make_unique<core::ParameterEstimator<2>>(core::SerialArm<2>(truth), nominal_of<2>(truth, 0.2),
                                                                   core::ParameterEstimatorSettings{});
    const Run run = run_estimation(truth, *estimator, 20.0);
    INFO("nominal " << run.nominal_rms_nm << " N m, estimate " << run.estimate_rms_nm << " N m");
    CHECK(run.nominal_rms_nm > 0.1);
    CHECK(run.estimate_rms_nm < 0.1 * run.nominal_rms_nm);
    CHECK_FALSE(estimator->fallen_back());
  }
}

TEST_CASE("the estimator does not update at rest, bounds each step and stays physical", "[model][adaptive]") {
  const core::JointChain truth = core::wam4_chain();
  core::ParameterEstimatorSettings settings;
  auto estimator =
      std::make_unique<core::ParameterEstimator<4>>(core::SerialArm<4>(truth), nominal_of<4>(truth, 0.3), settings);
  const core::SerialArm<4> arm(truth);
  const core::JointVector<4> q = gpmpc::test::random_state<4>(3).q;
  const core::JointVector<4> still = core::JointVector<4>::Zero();
  // At rest: counted, nothing learnt (though gravity's torque disagrees
  // with the nominal's by 30 %).
  for (int k = 0; k < 10; ++k) CHECK_FALSE(estimator->update(q, still, q, still, arm.gravity_torques(q)));
  CHECK(estimator->counters().skipped_no_excitation == 10);
  CHECK(estimator->counters().updates == 0);
  CHECK(estimator->estimate() == estimator->nominal());
  // One moving update: the step is within max_step_fraction of the prior
  // scale (0.5 |θ₀| + floor) in every entry, and it was clipped. (The
  // projection after it may move an inertia further, so only the masses
  // and first moments, which it leaves alone above the mass floor, show
  // the bound.)
  const auto s = gpmpc::test::random_state<4>(8);
  const core::JointVector<4> qd_end = s.qd + kPeriod * s.qdd;
  const core::JointVector<4> tau = 3.0 * arm.inverse_dynamics(s.q, s.qd, s.qdd);  // far from either model
  CHECK(estimator->update(s.q, s.qd, s.q + kPeriod * s.qd, qd_end, tau));
  const core::InertialParameters<4> change = estimator->estimate() - estimator->nominal();
  for (int i = 0; i < change.size(); ++i) {
    if (i % core::kParametersPerJoint >= core::kParameterOriginInertia) continue;
    const double scale = settings.prior_relative * std::abs(estimator->nominal()(i)) + 0.05;  // the largest floor
    CHECK(std::abs(change(i)) <= settings.max_step_fraction * scale * (1.0 + 1e-12));
  }
  CHECK(estimator->counters().steps_bounded == 1);
  // Friction is held by default: its entries stay at θ₀.
  for (int j = 0; j < 4; ++j) {
    CHECK(change(core::kParametersPerJoint * j + core::kParameterViscousFriction) == 0.0);
    CHECK(change(core::kParametersPerJoint * j + core::kParameterCoulombFriction) == 0.0);
  }
  // Many updates on torques no arm produces: the estimate stays physical.
  for (int k = 0; k < 300; ++k) {
    const auto r = gpmpc::test::random_state<4>(1000 + static_cast<unsigned>(k));
    estimator->update(r.q, r.qd, r.q + kPeriod * r.qd, r.qd + kPeriod * r.qdd, -20.0 * r.qdd);
  }
  core::SerialArm<4> estimated(truth);
  CHECK(estimated.set_inertial_parameters(estimator->estimate()));
  for (int j = 0; j < 4; ++j) {
    core::SerialArmParameters<1> one;
    one.links[0] = estimated.link_inertial(j);
    one.rotor_inertia_kgm2(0) = estimated.rotor_inertia_kgm2()(j);
    INFO("joint " << j + 1 << ": " << core::describe(core::check_parameters(one)) << ", mass " << one.links[0].mass_kg
                  << ", com " << one.links[0].com_m.transpose() << ", inertia\n"
                  << one.links[0].inertia_com_kgm2);
    CHECK(core::check_parameters(one).ok());
    CHECK(one.links[0].mass_kg >=
          settings.min_mass_fraction * estimator->nominal()(core::kParametersPerJoint * j) * (1.0 - 1e-12));
  }
}

TEST_CASE("the estimator falls back to the nominal model while the estimate explains the torque worse",
          "[model][adaptive]") {
  const core::JointChain truth = core::wam4_chain();
  // A short memory and a slow step, so that the residuals turn before the
  // estimate has relearnt.
  core::ParameterEstimatorSettings settings;
  settings.forgetting = 0.98;
  settings.max_step_fraction = 0.005;
  auto estimator =
      std::make_unique<core::ParameterEstimator<4>>(core::SerialArm<4>(truth), nominal_of<4>(truth, 0.1), settings);
  // Learn an arm 60 % heavier than the nominal...
  const core::JointChain heavy = core::controller_model_chain(truth, {0.6, core::ModelErrorPattern::kUniform});
  run_estimation(heavy, *estimator, 10.0);
  CHECK_FALSE(estimator->fallen_back());
  // ...then drive the nominal arm itself: the estimate is now far worse
  // than θ₀, and the estimator hands θ₀ back until it has relearnt.
  core::JointChain nominal_arm = truth;
  {
    const core::SerialArm<4> nominal_model = [&] {
      core::SerialArm<4> a(truth);
      REQUIRE(a.set_inertial_parameters(estimator->nominal()));
      return a;
    }();
    for (int j = 0; j < 4; ++j) {
      nominal_arm.joints[static_cast<std::size_t>(j)].link = nominal_model.link_inertial(j);
      nominal_arm.joints[static_cast<std::size_t>(j)].rotor_inertia_kgm2 = nominal_model.rotor_inertia_kgm2()(j);
    }
  }
  Plant<4> plant{core::SerialArm<4>(nominal_arm)};
  core::SerialArm<4> nominal_model(truth);
  REQUIRE(nominal_model.set_inertial_parameters(estimator->nominal()));
  bool fell_back = false;
  for (int k = 0; k < 1000 && !fell_back; ++k) {
    const core::JointVector<4> tau = excitation_torque(nominal_model, plant, k * kPeriod);
    const core::JointVector<4> q0 = plant.q;
    const core::JointVector<4> qd0 = plant.qd;
    plant.advance(tau);
    estimator->update(q0, qd0, plant.q, plant.qd, tau);
    fell_back = estimator->fallen_back();
  }
  CHECK(fell_back);
  CHECK(estimator->counters().fallbacks == 1);
  CHECK(estimator->parameters() == estimator->nominal());
  CHECK(estimator->estimate() != estimator->nominal());
  estimator->reset();
  CHECK_FALSE(estimator->fallen_back());
  CHECK(estimator->parameters() == estimator->nominal());
}

TEST_CASE("estimator settings and nominal parameters are checked at set-up", "[model][adaptive]") {
  const core::JointChain truth = core::wam4_chain();
  const core::SerialArm<4> arm(truth);
  core::ParameterEstimatorSettings settings;
  settings.forgetting = 1.5;
  CHECK_THROWS_AS(core::ParameterEstimator<4>(arm, arm.inertial_parameters(), settings), core::SetupError);
  settings = {};
  settings.torque_noise_nm = 0.0;
  CHECK_THROWS_AS(core::ParameterEstimator<4>(arm, arm.inertial_parameters(), settings), core::SetupError);
  core::InertialParameters<4> unphysical = arm.inertial_parameters();
  unphysical(core::kParametersPerJoint + core::kParameterOriginInertia) = -1.0;  // Ixx < 0 about the origin
  CHECK_THROWS_WITH(core::ParameterEstimator<4>(arm, unphysical, {}), Catch::Matchers::Contains("joint 2"));
}

TEST_CASE("an estimator update allocates nothing", "[model][adaptive][alloc]") {
  const core::JointChain truth = core::wam4_chain();
  const core::SerialArm<4> arm(truth);
  auto estimator =
      std::make_unique<core::ParameterEstimator<4>>(arm, nominal_of<4>(truth, 0.2), core::ParameterEstimatorSettings{});
  const auto s = gpmpc::test::random_state<4>(6);
  const core::JointVector<4> tau = arm.inverse_dynamics(s.q, s.qd, s.qdd);
  const core::JointVector<4> q_end = s.q + kPeriod * s.qd;
  const core::JointVector<4> qd_end = s.qd + kPeriod * s.qdd;
  gpmpc::test::NoAllocationGuard guard;
  const bool changed = estimator->update(s.q, s.qd, q_end, qd_end, tau);
  const auto allocations = guard.stop();
  CHECK(allocations == 0);
  CHECK(changed);
}
