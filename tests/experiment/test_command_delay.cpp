// The in-process closed loop's command delay (ClosedLoopOptions::
// command_delay_substeps), against the simulated arm stepped by hand with
// the torques the run recorded: d = 0 holds each command over its whole
// period, as before the option existed; d = 1 keeps the previous period's
// torque for the first substep.
#include <catch2/catch.hpp>

#include <memory>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"
#include "gpmpc/sim/simulated_arm.hpp"

namespace ex = gpmpc::experiment;
namespace sim = gpmpc::sim;

namespace {

ex::Experiment short_planar_joint() {
  ex::Experiment e = ex::planar_joint_experiment(false);
  e.spec.duration_s = 0.3;  // 31 steps: enough for the torques to change every period
  return e;
}

ex::ClosedLoopRun run_with_delay(const ex::Experiment& e, int delay) {
  ex::ClosedLoopOptions options;
  options.command_delay_substeps = delay;
  return ex::run_closed_loop(e, options);
}

// Replays the recorded torques on a fresh arm with the delay model and
// checks every recorded state against it, exactly.
void check_against_hand_stepped(const ex::Experiment& e, const ex::RecordTable& table, int delay) {
  const int nq = 2;
  const std::unique_ptr<sim::SimulatedArm> arm = sim::make_simulated_arm(e.world, e.spec.period_s);
  const sim::TorqueLimits limits = sim::torque_limits(e.spec);
  arm->reset(sim::joint_array(e.spec.q0_rad, nq, 0.0, "q0"), sim::joint_array(e.spec.qd0_radps, nq, 0.0, "qd0"));
  sim::JointArray tau{}, applied{}, previous{};
  for (std::size_t k = 0; k < table.rows.size(); ++k) {
    const ex::StepRecord& r = table.rows[k];
    CAPTURE(delay, k);
    for (int j = 0; j < nq; ++j) {
      REQUIRE(r.q_rad(j) == arm->q_rad()[static_cast<std::size_t>(j)]);
      REQUIRE(r.qd_radps(j) == arm->qd_radps()[static_cast<std::size_t>(j)]);
    }
    for (int j = 0; j < nq; ++j) tau[static_cast<std::size_t>(j)] = r.tau_nm(j);
    sim::clip_torque(tau, limits, nq, applied);
    const int kept = k == 0 ? 0 : delay;  // period 0: no previous command
    for (int s = 0; s < kept; ++s) arm->substep(previous);
    for (int s = kept; s < arm->substeps_per_period(); ++s) arm->substep(applied);
    previous = applied;
  }
}

}  // namespace

TEST_CASE("The in-process command delay equals the arm stepped by hand", "[mpc][sim]") {
  const ex::Experiment e = short_planar_joint();
  const ex::ClosedLoopRun undelayed = ex::run_closed_loop(e);
  const ex::ClosedLoopRun zero = run_with_delay(e, 0);
  const ex::ClosedLoopRun one = run_with_delay(e, 1);
  REQUIRE(undelayed.table.rows.size() == 31);
  check_against_hand_stepped(e, undelayed.table, 0);
  check_against_hand_stepped(e, zero.table, 0);
  check_against_hand_stepped(e, one.table, 1);

  // d = 0 is the default, step for step; d = 1 changes the run.
  REQUIRE(zero.table.rows.size() == undelayed.table.rows.size());
  bool differs = false;
  for (std::size_t k = 0; k < zero.table.rows.size(); ++k) {
    CHECK(zero.table.rows[k].q_rad == undelayed.table.rows[k].q_rad);
    CHECK(zero.table.rows[k].tau_nm == undelayed.table.rows[k].tau_nm);
    differs = differs || one.table.rows[k].q_rad != undelayed.table.rows[k].q_rad;
  }
  CHECK(differs);

  // summary.json names the delay only when there is one.
  CHECK_FALSE(ex::make_summary(e, zero.table, &zero).contains("command_delay_substeps"));
  CHECK(ex::make_summary(e, one.table, &one)["command_delay_substeps"].get<int>() == 1);
}

TEST_CASE("A command delay outside the period is refused", "[mpc][sim]") {
  const ex::Experiment e = short_planar_joint();
  CHECK_THROWS_AS(run_with_delay(e, -1), gpmpc::core::SetupError);
  CHECK_THROWS_AS(run_with_delay(e, 10), gpmpc::core::SetupError);
}
