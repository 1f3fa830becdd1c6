// The ODE plant (sim/ode_arm.hpp) against the RK4 plant on the project's
// own model: unactuated, from a state that is neither at rest nor at q = 0,
// the two agree over 1 s within the tolerances below, and each conserves
// energy within its bound; reset() places the arm where asked; continuous
// joints keep counting past ±π; a finite joint limit holds as a stop; the
// hold keeps an arm at rest still; rotor inertia is refused; two runs are
// bit-identical; and the per-period calls allocate nothing, ODE's C heap
// included (support/c_heap_counter.cpp).
//
// Tolerances, from measurement (sim/README.md, "ODE plant"; 10 ODE steps
// of 0.1 ms per 1 ms sim step): ODE integrates with a first-order
// semi-implicit Euler, RK4 is fourth order (its own error here is ~1e-8
// rad), so the difference is ODE's error, and it falls linearly with ODE's
// step. Measured over 1 s, max |q_ode − q_rk4|: planar 9.8e-4 rad (tool
// 0.54 mm), WAM 8.7e-3 rad on J3, the light upper-arm roll that the fall
// spins up (tool 1.5 mm); bounds 3e-3 rad and 3 mm, 2.5e-2 rad and 5 mm.
// Energy drift over 1 s, max |E(t) − E(0)| over the largest kinetic
// energy: RK4 1.5e-10 and 8e-11, ODE 2.3e-4 and 6.2e-4; bounds 1e-7 (RK4)
// and 2e-3 (ODE).
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include <catch2/catch.hpp>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/world.hpp"
#include "gpmpc/sim/ode_arm.hpp"
#include "gpmpc/sim/simulated_arm.hpp"
#include "support/allocation_counter.hpp"

namespace {

namespace core = gpmpc::core;
namespace sim = gpmpc::sim;
using sim::JointArray;

constexpr double kPeriodS = 0.01;

core::World world_with(core::ArmKind arm, core::PlantEngine plant) {
  core::World world = core::paper_world(arm);
  world.plant = plant;
  return world;
}

JointArray array(std::initializer_list<double> values) {
  JointArray a{};
  std::size_t i = 0;
  for (double v : values) a[i++] = v;
  return a;
}

// The total energy of a plant's state on the project's model of the arm.
template <class Model>
double energy(const Model& model, const sim::SimulatedArm& arm) {
  typename Model::JointVec q, qd;
  for (int i = 0; i < Model::kNq; ++i) {
    q(i) = arm.q_rad()[static_cast<std::size_t>(i)];
    qd(i) = arm.qd_radps()[static_cast<std::size_t>(i)];
  }
  return model.kinetic_energy(q, qd) + model.potential_energy(q);
}

template <class Model>
double kinetic(const Model& model, const sim::SimulatedArm& arm) {
  typename Model::JointVec q, qd;
  for (int i = 0; i < Model::kNq; ++i) {
    q(i) = arm.q_rad()[static_cast<std::size_t>(i)];
    qd(i) = arm.qd_radps()[static_cast<std::size_t>(i)];
  }
  return model.kinetic_energy(q, qd);
}

struct Comparison {
  double max_dq_rad = 0.0;   // max over time and joints of |q_ode − q_rk4|
  double max_dtool_m = 0.0;  // max over time of |tool_ode − tool_rk4|
  double drift_rk4 = 0.0;    // max |E(t) − E(0)| / max kinetic energy
  double drift_ode = 0.0;
  double end_drift_rk4 = 0.0;  // (E(1 s) − E(0)) / max kinetic energy, signed
  double end_drift_ode = 0.0;
};

// Both plants, unactuated for 1 s from (q0, qd0).
template <class Model>
Comparison compare_unactuated(core::ArmKind kind, const Model& model, const JointArray& q0, const JointArray& qd0) {
  const auto rk4 = sim::make_simulated_arm(world_with(kind, core::PlantEngine::kRk4), kPeriodS);
  const auto ode = sim::make_simulated_arm(world_with(kind, core::PlantEngine::kOde), kPeriodS);
  rk4->reset(q0, qd0);
  ode->reset(q0, qd0);
  const double e0_rk4 = energy(model, *rk4), e0_ode = energy(model, *ode);
  double max_kinetic = std::max(kinetic(model, *rk4), 1e-12);
  double drift_rk4 = 0.0, drift_ode = 0.0;
  Comparison c;
  const JointArray zero{};
  for (int k = 0; k < 100; ++k) {
    rk4->step(zero);
    ode->step(zero);
    for (int i = 0; i < Model::kNq; ++i)
      c.max_dq_rad = std::max(c.max_dq_rad, std::abs(ode->q_rad()[static_cast<std::size_t>(i)] -
                                                     rk4->q_rad()[static_cast<std::size_t>(i)]));
    c.max_dtool_m = std::max(c.max_dtool_m, (ode->tool_position() - rk4->tool_position()).norm());
    max_kinetic = std::max(max_kinetic, kinetic(model, *rk4));
    drift_rk4 = std::max(drift_rk4, std::abs(energy(model, *rk4) - e0_rk4));
    drift_ode = std::max(drift_ode, std::abs(energy(model, *ode) - e0_ode));
  }
  c.drift_rk4 = drift_rk4 / max_kinetic;
  c.drift_ode = drift_ode / max_kinetic;
  c.end_drift_rk4 = (energy(model, *rk4) - e0_rk4) / max_kinetic;
  c.end_drift_ode = (energy(model, *ode) - e0_ode) / max_kinetic;
  return c;
}

void report(const char* arm, const Comparison& c) {
  WARN(arm << ", unactuated 1 s: max |q_ode - q_rk4| " << c.max_dq_rad << " rad, max tool distance " << c.max_dtool_m
           << " m; energy drift / max kinetic energy: rk4 " << c.drift_rk4 << " (at 1 s " << c.end_drift_rk4
           << "), ode " << c.drift_ode << " (at 1 s " << c.end_drift_ode << ")");
}

}  // namespace

TEST_CASE("ode_arm agrees with rk4 on the unactuated planar arm", "[sim][ode]") {
  const core::PlanarTwoLinkArm model(core::paper_world(core::ArmKind::kPlanar2).planar);
  const Comparison c = compare_unactuated(core::ArmKind::kPlanar2, model, array({0.6, -0.9}), array({1.0, -0.5}));
  report("planar", c);
  CHECK(c.max_dq_rad < 3e-3);
  CHECK(c.max_dtool_m < 3e-3);
  CHECK(c.drift_rk4 < 1e-7);
  CHECK(c.drift_ode < 2e-3);
}

TEST_CASE("ode_arm agrees with rk4 on the unactuated WAM", "[sim][ode]") {
  const core::SerialArm<core::kWam4Joints> model(core::wam4_parameters(core::paper_world(core::ArmKind::kWam4).wam4));
  const Comparison c =
      compare_unactuated(core::ArmKind::kWam4, model, array({0.3, 2.4, -0.4, 0.8}), array({0.5, -0.3, 0.8, -0.6}));
  report("wam4", c);
  CHECK(c.max_dq_rad < 2.5e-2);
  CHECK(c.max_dtool_m < 5e-3);
  CHECK(c.drift_rk4 < 1e-7);
  CHECK(c.drift_ode < 2e-3);
}

TEST_CASE("ode_arm error falls with its step", "[sim][ode]") {
  // Twice the ODE steps per sim step: about half the difference (first
  // order); a plant that is wrong, not just coarse, would not converge.
  const core::World world = world_with(core::ArmKind::kPlanar2, core::PlantEngine::kOde);
  const auto rk4 = sim::make_simulated_arm(world_with(core::ArmKind::kPlanar2, core::PlantEngine::kRk4), kPeriodS);
  sim::OdeArmSettings coarse, fine;
  coarse.steps_per_sim_step = 5;
  fine.steps_per_sim_step = 20;
  const auto ode_coarse = sim::make_ode_arm(world, kPeriodS, coarse);
  const auto ode_fine = sim::make_ode_arm(world, kPeriodS, fine);
  const JointArray q0 = array({0.6, -0.9}), qd0 = array({1.0, -0.5}), zero{};
  rk4->reset(q0, qd0);
  ode_coarse->reset(q0, qd0);
  ode_fine->reset(q0, qd0);
  for (int k = 0; k < 50; ++k) {
    rk4->step(zero);
    ode_coarse->step(zero);
    ode_fine->step(zero);
  }
  const double e_coarse = std::abs(ode_coarse->q_rad()[1] - rk4->q_rad()[1]);
  const double e_fine = std::abs(ode_fine->q_rad()[1] - rk4->q_rad()[1]);
  CAPTURE(e_coarse, e_fine);
  CHECK(e_fine < 0.35 * e_coarse);
  CHECK(e_fine > 0.15 * e_coarse);
}

TEST_CASE("ode_arm with viscous friction agrees with rk4", "[sim][ode]") {
  core::World rk4_world = world_with(core::ArmKind::kPlanar2, core::PlantEngine::kRk4);
  rk4_world.viscous_friction_nms = {0.5, 0.3};
  core::World ode_world = rk4_world;
  ode_world.plant = core::PlantEngine::kOde;
  const auto rk4 = sim::make_simulated_arm(rk4_world, kPeriodS);
  const auto ode = sim::make_simulated_arm(ode_world, kPeriodS);
  const JointArray q0 = array({0.6, -0.9}), qd0 = array({1.0, -0.5}), tau = array({2.0, -1.0});
  rk4->reset(q0, qd0);
  ode->reset(q0, qd0);
  double max_dq = 0.0;
  for (int k = 0; k < 100; ++k) {
    rk4->step(tau);
    ode->step(tau);
    for (std::size_t i = 0; i < 2; ++i) max_dq = std::max(max_dq, std::abs(ode->q_rad()[i] - rk4->q_rad()[i]));
  }
  CAPTURE(max_dq);
  CHECK(max_dq < 3e-3);
}

TEST_CASE("ode_arm reset puts the arm where asked", "[sim][ode]") {
  const core::World world = world_with(core::ArmKind::kWam4, core::PlantEngine::kOde);
  const core::SerialArm<core::kWam4Joints> model(core::wam4_parameters(world.wam4));
  const auto arm = sim::make_ode_arm(world, kPeriodS);
  REQUIRE(arm->num_joints() == 4);
  CHECK(arm->substeps_per_period() == 10);
  for (int i = 0; i < 4; ++i) CHECK(arm->q_rad()[static_cast<std::size_t>(i)] == 0.0);  // made at rest at q = 0

  // Past ±π on joint 1, so that the unwrapped angle is what is read back.
  const JointArray q = array({4.0, 0.7, -2.0, 1.1}), qd = array({0.4, -0.2, 1.5, 0.3});
  const JointArray zero{};
  arm->step(zero);
  arm->reset(q, qd);
  CHECK(arm->substeps() == 0);
  core::SerialArm<4>::JointVec qv;
  for (int i = 0; i < 4; ++i) {
    const auto j = static_cast<std::size_t>(i);
    CHECK(arm->q_rad()[j] == Approx(q[j]).margin(1e-12));
    CHECK(arm->qd_radps()[j] == Approx(qd[j]).margin(1e-12));
    qv(i) = q[j];
  }
  CHECK((arm->tool_position() - model.tool_position(qv)).norm() < 1e-12);
  arm->step(zero);
  CHECK(arm->substeps() == 10);
}

TEST_CASE("ode_arm continuous joints keep counting past a turn", "[sim][ode]") {
  // The planar arm driven round by a large torque on joint 1: several turns
  // in 1 s, read the same as RK4 reads them.
  const auto rk4 = sim::make_simulated_arm(world_with(core::ArmKind::kPlanar2, core::PlantEngine::kRk4), kPeriodS);
  const auto ode = sim::make_simulated_arm(world_with(core::ArmKind::kPlanar2, core::PlantEngine::kOde), kPeriodS);
  const JointArray tau = array({60.0, 0.0}), zero{};
  rk4->reset(zero, zero);
  ode->reset(zero, zero);
  double max_dq = 0.0;
  for (int k = 0; k < 100; ++k) {
    rk4->step(tau);
    ode->step(tau);
    for (std::size_t i = 0; i < 2; ++i) max_dq = std::max(max_dq, std::abs(ode->q_rad()[i] - rk4->q_rad()[i]));
  }
  CAPTURE(rk4->q_rad()[0], ode->q_rad()[0], max_dq);
  CHECK(rk4->q_rad()[0] > 4.0 * 3.14159265358979);
  CHECK(max_dq < 0.05);
}

TEST_CASE("ode_arm finite joint limits hold as stops", "[sim][ode]") {
  core::World world = world_with(core::ArmKind::kPlanar2, core::PlantEngine::kOde);
  world.arm = core::ArmKind::kChain;
  world.chain = core::true_arm_chain(core::paper_world(core::ArmKind::kPlanar2));
  world.chain.joints[0].position_min_rad = -0.4;
  world.chain.joints[0].position_max_rad = 0.5;
  world.chain.joints[1].position_min_rad = -2.5;  // one-sided
  const auto arm = sim::make_ode_arm(world, kPeriodS);
  const JointArray start = array({0.2, -1.0}), zero{};
  SECTION("pushed up") {
    arm->reset(start, zero);
    double max_q = -1e9;
    for (int k = 0; k < 100; ++k) {
      arm->step(array({80.0, 0.0}));
      max_q = std::max(max_q, arm->q_rad()[0]);
    }
    CAPTURE(max_q, arm->q_rad()[0]);
    CHECK(max_q < 0.5 + 0.02);
    CHECK(arm->q_rad()[0] == Approx(0.5).margin(0.01));  // resting on it
  }
  SECTION("pushed down") {
    arm->reset(start, zero);
    double min_q = 1e9;
    for (int k = 0; k < 100; ++k) {
      arm->step(array({-80.0, 0.0}));
      min_q = std::min(min_q, arm->q_rad()[0]);
    }
    CAPTURE(min_q);
    CHECK(min_q > -0.4 - 0.02);
    CHECK(arm->q_rad()[0] == Approx(-0.4).margin(0.01));
  }
  SECTION("the one-sided limit") {
    arm->reset(start, zero);
    double min_q = 1e9;
    for (int k = 0; k < 100; ++k) {
      arm->step(array({0.0, -40.0}));
      min_q = std::min(min_q, arm->q_rad()[1]);
    }
    CAPTURE(min_q);
    CHECK(min_q > -2.5 - 0.02);
  }
  SECTION("a range of a turn or more is refused") {
    world.chain.joints[0].position_min_rad = -3.2;
    world.chain.joints[0].position_max_rad = 3.2;
    CHECK_THROWS_AS(sim::make_ode_arm(world, kPeriodS), core::SetupError);
  }
}

TEST_CASE("ode_arm hold keeps an arm at rest still", "[sim][ode]") {
  // g(q) from the ODE bodies balances ODE's gravity.
  const auto arm = sim::make_simulated_arm(world_with(core::ArmKind::kWam4, core::PlantEngine::kOde), kPeriodS);
  const JointArray q0 = array({0.3, 1.1, -0.4, 0.9}), zero{};
  arm->reset(q0, zero);
  sim::TorqueLimits limits;
  limits.min_nm.fill(-1e9);
  limits.max_nm.fill(1e9);
  JointArray tau{};
  for (int k = 0; k < 1000; ++k) arm->hold_substep(2.0, limits, tau);
  double max_dq = 0.0;
  for (std::size_t i = 0; i < 4; ++i) max_dq = std::max(max_dq, std::abs(arm->q_rad()[i] - q0[i]));
  CAPTURE(max_dq, tau[1]);
  CHECK(max_dq < 1e-6);
  CHECK(std::abs(tau[1]) > 1.0);  // it did hold against gravity
}

TEST_CASE("ode_arm refuses what it cannot represent", "[sim][ode]") {
  core::World world = world_with(core::ArmKind::kWam4, core::PlantEngine::kOde);
  world.wam4.rotor_inertia = core::Wam4RotorInertia::kReflectedDiagonal;
  CHECK_THROWS_WITH(sim::make_simulated_arm(world, kPeriodS),
                    Catch::Contains("joint 1 (joint1)") && Catch::Contains("rotor inertia"));
  world.wam4.rotor_inertia = core::Wam4RotorInertia::kNone;
  CHECK_THROWS_AS(sim::make_ode_arm(world, 0.0105), core::SetupError);  // not a whole number of sim steps
  sim::OdeArmSettings bad;
  bad.steps_per_sim_step = 0;
  CHECK_THROWS_AS(sim::make_ode_arm(world, kPeriodS, bad), core::SetupError);
}

TEST_CASE("ode_arm two runs are bit-identical", "[sim][ode]") {
  const core::World world = world_with(core::ArmKind::kWam4, core::PlantEngine::kOde);
  const auto a = sim::make_ode_arm(world, kPeriodS);
  const auto b = sim::make_ode_arm(world, kPeriodS);
  const JointArray q0 = array({0.3, 1.1, -0.4, 0.9}), qd0 = array({0.1, 0.2, -0.3, 0.4});
  a->reset(q0, qd0);
  b->reset(q0, qd0);
  for (int k = 0; k < 100; ++k) {
    const JointArray tau = array({std::sin(0.1 * k), 2.0, -1.0, 0.5 * std::cos(0.05 * k)});
    a->step(tau);
    b->step(tau);
  }
  for (std::size_t i = 0; i < 4; ++i) {
    CHECK(a->q_rad()[i] == b->q_rad()[i]);
    CHECK(a->qd_radps()[i] == b->qd_radps()[i]);
  }
}

TEST_CASE("ode_arm per-period calls allocate nothing", "[sim][ode][alloc]") {
  const auto arm = sim::make_simulated_arm(world_with(core::ArmKind::kWam4, core::PlantEngine::kOde), kPeriodS);
  const JointArray q0 = array({0.3, 1.1, -0.4, 0.9}), qd0 = array({0.1, 0.2, -0.3, 0.4}), tau = array({1, 2, 3, 4});
  sim::TorqueLimits limits;
  limits.min_nm.fill(-50.0);
  limits.max_nm.fill(50.0);
  JointArray held{};
  double sum = 0.0;
  gpmpc::test::NoAllocationGuard guard;
  arm->reset(q0, qd0);
  for (int k = 0; k < 50; ++k) {
    arm->step(tau);
    arm->substep(tau);
    arm->hold_substep(2.0, limits, held);
    sum += arm->tool_position().norm() + arm->q_rad()[0] + arm->qd_radps()[0];
  }
  const std::int64_t allocations = guard.stop();
  CHECK(std::isfinite(sum));
  CHECK(allocations == 0);
}
