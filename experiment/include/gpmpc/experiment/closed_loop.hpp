// A skill run in closed loop against the simulated true arm, in process
// (no LCM): controller at 1/Δt (100 Hz), the world's true arm the
// simulator process's (sim::SimulatedArm: RK4 at world.sim_step_s, 1 kHz),
// the torque saturated by the simulator's rule (sim::clip_torque, at the
// spec's limits) and held over each period, or, with a command delay of d
// substeps, from substep d of it on (gpmpc-sim's delay model). The
// controller predicts with the skill's model (the world's arm with its
// model error); only the simulated arm uses the true parameters. Every
// experiment, planar and LASA, runs here.
#pragma once

#include <functional>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "gpmpc/core/model/damped_hold.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"
#include "gpmpc/experiment/adaptive_trace.hpp"
#include "gpmpc/experiment/metrics.hpp"
#include "gpmpc/experiment/records.hpp"

namespace gpmpc::experiment {

// An experiment: the world, the skill, the reference it imitates, what to
// measure, and a description that goes into summary.json as is.
struct Experiment {
  std::string name;
  core::World world;                                       // the simulated arm (the true one)
  core::SkillSpec spec;                                    // the controller
  double hold_damping_nms = core::kDefaultHoldDampingNms;  // the controller's fallback hold ([run])
  // The demonstrated reference of every output and its rate at skill time t (ny each).
  std::function<void(double t_s, Eigen::Ref<Eigen::VectorXd> y, Eigen::Ref<Eigen::VectorXd> yd)> reference;
  MetricsSpec metrics;
  nlohmann::json description = nlohmann::json::object();
};

struct ClosedLoopOptions {
  // Called every progress_every steps and at the end (step, total steps).
  std::function<void(int step, int steps)> progress;
  int progress_every = 100;
  // The command of each period acts from this integration substep on; the
  // d substeps before it keep the previous period's (clipped) torque, as
  // gpmpc-sim in realtime when the answer arrives d - 1 to d substeps after
  // its state (sim/README.md, "Delay model"). Period 0 has no previous
  // command: its command acts from substep 0. 0 (the default): the whole
  // period, as gpmpc-sim in lockstep. In [0, substeps per period).
  int command_delay_substeps = 0;
};

struct ClosedLoopRun {
  RecordTable table;
  // Limit violations of the simulated state at every integrator substep
  // (1 kHz), per MetricsSpec limit: what the 100 Hz samples may miss.
  nlohmann::json max_violation_substeps = nlohmann::json::object();
  double setup_s = 0.0;            // GP training, schedules, controller
  double run_s = 0.0;              // the loop, wall clock
  int command_delay_substeps = 0;  // the option it ran with
  AdaptiveTrace adaptive;          // sampled every 10 steps and at the end (enabled with an adaptive model)
};

// Runs the skill from its start state for duration_s (steps 0 … duration/Δt,
// one record each; the last step's torque is recorded but not applied).
// Throws core::SetupError for a skill the controller rejects.
ClosedLoopRun run_closed_loop(const Experiment& experiment, const ClosedLoopOptions& options = {});

// Fills y_ref and yd_ref of every row from the experiment's reference.
void fill_reference(const Experiment& experiment, RecordTable& table);

// summary.json: the description, the metrics of the table, and (when
// given) the substep violations, run times, when not 0 the command delay
// (command_delay_substeps), and with an adaptive model its summary
// ("adaptive", adaptive_summary()).
nlohmann::json make_summary(const Experiment& experiment, const RecordTable& table, const ClosedLoopRun* run = nullptr);

}  // namespace gpmpc::experiment
