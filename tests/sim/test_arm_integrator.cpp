// The RK4 integrator: energy conservation of the unactuated arm, fourth-order
// convergence, zero-order hold with saturation, friction's energy balance,
// settings validation and allocation-free stepping.
#include <algorithm>
#include <cmath>

#include <catch2/catch.hpp>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/sim/arm_integrator.hpp"
#include "support/allocation_counter.hpp"

namespace {

using gpmpc::core::PlanarTwoLinkArm;
using gpmpc::core::SerialArm;
using gpmpc::sim::ArmIntegrator;
using gpmpc::sim::IntegratorSettings;

// Largest |E(t) − E(0)| over the run, relative to |E(0)| and to the largest
// kinetic energy reached (the energy actually exchanged, independent of
// where the potential energy's zero is).
struct EnergyDrift {
  double relative_to_initial;
  double relative_to_kinetic;
};

template <class Model>
EnergyDrift relative_energy_drift(const Model& model, const typename Model::JointVec& q0,
                                  const typename Model::JointVec& qd0, double duration_s) {
  IntegratorSettings<Model::kNq> settings;  // 1 kHz, 10 ms hold
  ArmIntegrator<Model> integrator(model, settings);
  integrator.reset(q0, qd0);
  const double initial = integrator.energy();
  double largest_drift = 0.0;
  double largest_kinetic = model.kinetic_energy(q0, qd0);
  const typename Model::JointVec no_torque = Model::JointVec::Zero();
  const int steps = static_cast<int>(std::lround(duration_s / settings.control_period_s));
  for (int k = 0; k < steps; ++k) {
    integrator.step(no_torque);
    largest_drift = std::max(largest_drift, std::abs(integrator.energy() - initial));
    largest_kinetic = std::max(largest_kinetic, model.kinetic_energy(integrator.q(), integrator.qd()));
  }
  CHECK(integrator.time_s() == Approx(duration_s).epsilon(1e-12));
  return {largest_drift / std::abs(initial), largest_drift / largest_kinetic};
}

}  // namespace

TEST_CASE("unactuated arms conserve energy to 1e-6 over 10 s at 1 kHz", "[sim]") {
  SECTION("planar arm") {
    const PlanarTwoLinkArm arm;
    const EnergyDrift drift =
        relative_energy_drift(arm, PlanarTwoLinkArm::JointVec(0.3, 1.2), PlanarTwoLinkArm::JointVec(1.5, -2.0), 10.0);
    CHECK(drift.relative_to_initial < 1e-6);
    CHECK(drift.relative_to_kinetic < 1e-6);
  }
  SECTION("WAM with rotor inertia") {
    gpmpc::core::Wam4Options options;
    options.rotor_inertia = gpmpc::core::Wam4RotorInertia::kReflectedDiagonal;
    const SerialArm<4> arm(gpmpc::core::wam4_parameters(options));
    const EnergyDrift drift = relative_energy_drift(arm, SerialArm<4>::JointVec(0.3, 0.8, -0.4, 1.2),
                                                    SerialArm<4>::JointVec(0.5, -0.7, 0.9, 1.1), 10.0);
    CHECK(drift.relative_to_initial < 1e-6);
    CHECK(drift.relative_to_kinetic < 1e-6);
  }
  SECTION("WAM, link inertia only") {
    // Without rotor inertia the falling arm spins the light J3 (M33 down to
    // ~0.005 kg·m²) at up to ~86 rad/s, 0.09 rad per step: the drift is
    // 5e-7 of the exchanged energy but 2.5e-6 of |E(0)| = 4.5 J (potential
    // zero at the shoulder), so only the offset-free measure is held to 1e-6.
    const SerialArm<4> arm(gpmpc::core::wam4_parameters());
    const EnergyDrift drift = relative_energy_drift(arm, SerialArm<4>::JointVec(0.3, 0.8, -0.4, 1.2),
                                                    SerialArm<4>::JointVec(0.5, -0.7, 0.9, 1.1), 10.0);
    CHECK(drift.relative_to_kinetic < 1e-6);
    CHECK(drift.relative_to_initial < 5e-6);
  }
}

TEST_CASE("RK4 converges with fourth order", "[sim]") {
  const PlanarTwoLinkArm arm;
  const PlanarTwoLinkArm::JointVec q0(0.3, 1.2), qd0(1.5, -2.0), tau(1.0, -2.0);
  const auto final_q = [&](double step_s) {
    IntegratorSettings<2> settings;
    settings.step_s = step_s;
    settings.control_period_s = 0.02;
    ArmIntegrator<PlanarTwoLinkArm> integrator(arm, settings);
    integrator.reset(q0, qd0);
    for (int k = 0; k < 50; ++k) integrator.step(tau);  // 1 s
    return PlanarTwoLinkArm::JointVec(integrator.q());
  };
  const auto reference = final_q(1e-4);
  const double error_1ms = (final_q(1e-3) - reference).norm();
  const double error_2ms = (final_q(2e-3) - reference).norm();
  CAPTURE(error_1ms, error_2ms);
  CHECK(error_1ms < 1e-8);
  CHECK(error_2ms / error_1ms == Approx(16.0).epsilon(0.2));
}

TEST_CASE("torque is saturated and held over the control period", "[sim]") {
  const SerialArm<4> arm(gpmpc::core::wam4_parameters());
  IntegratorSettings<4> settings;
  settings.torque_limit_nm << 5.0, 3.0, 2.0, 1.0;
  ArmIntegrator<SerialArm<4>> saturated(arm, settings);
  ArmIntegrator<SerialArm<4>> unlimited(arm, IntegratorSettings<4>{});
  const SerialArm<4>::JointVec q0(0.1, -0.5, 0.2, 1.0);
  saturated.reset(q0, SerialArm<4>::JointVec::Zero());
  unlimited.reset(q0, SerialArm<4>::JointVec::Zero());

  saturated.step(SerialArm<4>::JointVec(100.0, -100.0, 0.5, -0.5));
  unlimited.step(SerialArm<4>::JointVec(5.0, -3.0, 0.5, -0.5));
  CHECK(saturated.applied_torque() == SerialArm<4>::JointVec(5.0, -3.0, 0.5, -0.5));
  CHECK(saturated.q() == unlimited.q());
  CHECK(saturated.qd() == unlimited.qd());
  CHECK(saturated.substeps_per_period() == 10);
  CHECK(saturated.time_s() == Approx(0.01).epsilon(1e-12));

  SECTION("gravity torque holds the arm still") {
    const SerialArm<4>::JointVec home(0.0, -2.0, 0.0, 3.13);
    ArmIntegrator<SerialArm<4>> held(arm, IntegratorSettings<4>{});
    held.reset(home, SerialArm<4>::JointVec::Zero());
    for (int k = 0; k < 100; ++k) held.step(arm.gravity_torques(home));
    CHECK((held.q() - home).cwiseAbs().maxCoeff() < 1e-10);
  }
}

TEST_CASE("viscous friction dissipates the energy it should", "[sim]") {
  const PlanarTwoLinkArm arm;
  IntegratorSettings<2> settings;
  settings.viscous_friction_nms << 0.4, 0.2;
  ArmIntegrator<PlanarTwoLinkArm> integrator(arm, settings);
  integrator.reset(PlanarTwoLinkArm::JointVec(0.3, 1.2), PlanarTwoLinkArm::JointVec(1.5, -2.0));
  const PlanarTwoLinkArm::JointVec no_torque = PlanarTwoLinkArm::JointVec::Zero();

  // E(t) − E(0) = −∫ q̇ᵀ B q̇ dt, the integral by the trapezoid rule per substep.
  const auto dissipation_rate = [&] {
    return integrator.qd().dot(settings.viscous_friction_nms.cwiseProduct(integrator.qd()));
  };
  const double initial = integrator.energy();
  double dissipated = 0.0;
  double previous_energy = initial;
  bool monotone = true;
  for (int n = 0; n < 3000; ++n) {  // 3 s
    const double rate_before = dissipation_rate();
    integrator.integrate(no_torque, 1);
    dissipated += 0.5 * settings.step_s * (rate_before + dissipation_rate());
    monotone = monotone && integrator.energy() <= previous_energy + 1e-12;
    previous_energy = integrator.energy();
  }
  CHECK(monotone);
  CHECK(dissipated > 0.1 * std::abs(initial));
  CHECK(initial - integrator.energy() == Approx(dissipated).epsilon(1e-5));
}

TEST_CASE("integrator settings are validated at set-up", "[sim]") {
  const PlanarTwoLinkArm arm;
  IntegratorSettings<2> settings;
  SECTION("step") { settings.step_s = 0.0; }
  SECTION("period not a whole number of steps") { settings.control_period_s = 0.0105; }
  SECTION("negative friction") { settings.viscous_friction_nms(1) = -0.1; }
  SECTION("torque limit") { settings.torque_limit_nm(0) = 0.0; }
  CHECK_THROWS_AS(ArmIntegrator<PlanarTwoLinkArm>(arm, settings), gpmpc::core::SetupError);
}

TEST_CASE("DoesNotAllocate: integrator step", "[sim][alloc]") {
  const SerialArm<4> arm(gpmpc::core::wam4_parameters());
  IntegratorSettings<4> settings;
  settings.viscous_friction_nms.setConstant(0.1);
  settings.torque_limit_nm.setConstant(10.0);
  ArmIntegrator<SerialArm<4>> integrator(arm, settings);
  integrator.reset(SerialArm<4>::JointVec(0.3, 0.8, -0.4, 1.2), SerialArm<4>::JointVec::Zero());
  const SerialArm<4>::JointVec tau(1.0, -12.0, 0.5, 0.2);

  gpmpc::test::NoAllocationGuard guard;
  integrator.step(tau);
  const auto allocations = guard.stop();
  CHECK(allocations == 0);
  CHECK(integrator.q().allFinite());
}
