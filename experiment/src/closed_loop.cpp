#include "gpmpc/experiment/closed_loop.hpp"

#include <chrono>
#include <cmath>
#include <ctime>
#include <string>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/sim/simulated_arm.hpp"

namespace gpmpc::experiment {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kAdaptiveSampleEvery = 10;  // control steps between samples of the adaptive model

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

ClosedLoopRun run_closed_loop(const Experiment& e, const ClosedLoopOptions& options) {
  const core::SkillSpec& spec = e.spec;
  core::validate(spec);
  core::validate(e.world, spec);
  if (spec.q0_rad.empty()) throw core::SetupError("experiment " + e.name + ": no start state");
  const int nq = core::joint_count(spec.model);
  ClosedLoopRun run;

  const auto setup_start = Clock::now();
  const std::unique_ptr<core::SkillController> controller = core::make_skill_controller(spec, e.hold_damping_nms);
  run.setup_s = seconds_since(setup_start);
  run.adaptive = start_adaptive_trace(e.world, *controller);
  run.adaptive.samples.reserve(static_cast<std::size_t>(spec.duration_s / spec.period_s / kAdaptiveSampleEvery) + 2);

  // The simulated arm of the simulator process, with its saturation rule.
  const std::unique_ptr<sim::SimulatedArm> arm = sim::make_simulated_arm(e.world, spec.period_s);
  const sim::TorqueLimits torque_limits = sim::torque_limits(spec);
  const int delay = options.command_delay_substeps;
  if (delay < 0 || delay >= arm->substeps_per_period())
    throw core::SetupError("experiment " + e.name + ": command_delay_substeps must be in [0, " +
                           std::to_string(arm->substeps_per_period()) + "), got " + std::to_string(delay));
  run.command_delay_substeps = delay;
  arm->reset(sim::joint_array(spec.q0_rad, nq, 0.0, "q0_rad"), sim::joint_array(spec.qd0_radps, nq, 0.0, "qd0_radps"));

  const std::vector<Limit>& limits = e.metrics.limits;
  std::vector<double> substep_violation(limits.size(), 0.0);
  const auto check_limits = [&]() {
    if (limits.empty()) return;
    const core::Vector3 p = arm->tool_position();
    for (std::size_t k = 0; k < limits.size(); ++k) {
      const Limit& l = limits[k];
      const double q_l = arm->q_rad()[static_cast<std::size_t>(l.index)];
      double v = 0.0;
      if (l.target == Limit::Target::kJoint)
        v = q_l;
      else
        v = spec.space == core::TrackingSpace::kJoint ? q_l : p(spec.task_rows[static_cast<std::size_t>(l.index)]);
      substep_violation[k] = std::max(substep_violation[k], l.upper ? v - l.value : l.value - v);
    }
  };

  run.table = make_record_table(spec);
  const int last_step = static_cast<int>(std::lround(spec.duration_s / spec.period_s));
  run.table.rows.reserve(static_cast<std::size_t>(last_step) + 1);
  Eigen::VectorXd q(nq), qd(nq);
  sim::JointArray tau{}, applied{}, previous{};
  const auto loop_start = Clock::now();
  for (int k = 0; k <= last_step; ++k) {
    const double t = k * spec.period_s;
    for (int j = 0; j < nq; ++j) {
      q(j) = arm->q_rad()[static_cast<std::size_t>(j)];
      qd(j) = arm->qd_radps()[static_cast<std::size_t>(j)];
    }
    check_limits();
    const double cpu_before = thread_cpu_us();
    const core::SkillStepOutput& out = controller->step(t, q, qd);
    const double step_cpu_us = thread_cpu_us() - cpu_before;
    StepRecord r = make_record(run.table);
    r.step = k;
    r.t_s = t;
    r.q_rad = q;
    r.qd_radps = qd;
    r.tau_nm = out.torque_nm;
    r.qp_status = out.qp_status;
    r.qp_iterations = out.qp_iterations;
    r.active_set_size = out.active_set_size;
    r.relaxed = out.relaxed;
    r.max_slack = out.max_slack;
    r.fallback = out.fallback;
    r.torque_clipped = out.torque_clipped;
    r.velocity_weight_raised = out.velocity_weight_raised;
    r.gp_read_us = out.gp_read_us;
    r.condense_us = out.condense_us;
    r.qp_us = out.qp_us;
    r.total_us = out.total_us;
    r.adapt_us = out.adapt_us;
    r.step_cpu_us = step_cpu_us;
    run.table.rows.push_back(std::move(r));
    if (k % kAdaptiveSampleEvery == 0 || k == last_step) sample_adaptive_trace(run.adaptive, t, q, *controller);
    if (k < last_step) {
      for (int j = 0; j < nq; ++j) tau[static_cast<std::size_t>(j)] = out.torque_nm(j);
      sim::clip_torque(tau, torque_limits, nq, applied);
      // Period 0 has no previous command to keep.
      const int delayed = k == 0 ? 0 : delay;
      for (int s = 0; s < arm->substeps_per_period(); ++s) {
        arm->substep(s < delayed ? previous : applied);
        check_limits();
      }
      previous = applied;
    }
    if (options.progress && (k % std::max(1, options.progress_every) == 0 || k == last_step))
      options.progress(k, last_step + 1);
  }
  run.run_s = seconds_since(loop_start);

  fill_true_outputs(e.world, spec, run.table);
  fill_gp_statistics(spec, run.table);
  fill_reference(e, run.table);
  for (std::size_t k = 0; k < limits.size(); ++k)
    run.max_violation_substeps[limits[k].name] = std::max(0.0, substep_violation[k]);
  return run;
}

void fill_reference(const Experiment& experiment, RecordTable& table) {
  if (!experiment.reference) return;
  for (StepRecord& r : table.rows) experiment.reference(r.t_s, r.y_ref, r.yd_ref);
}

nlohmann::json make_summary(const Experiment& experiment, const RecordTable& table, const ClosedLoopRun* run) {
  nlohmann::json summary = experiment.description;
  summary["experiment"] = experiment.name;
  summary["observer"] = experiment.spec.disturbance_observer;
  const nlohmann::json metrics = compute_metrics(experiment.metrics, table);
  for (auto it = metrics.begin(); it != metrics.end(); ++it) summary[it.key()] = it.value();
  if (run != nullptr) {
    summary["max_violation_1khz"] = run->max_violation_substeps;
    summary["setup_s"] = run->setup_s;
    summary["run_s"] = run->run_s;
    // The plant the run simulated the true arm on.
    summary["plant"] = core::to_string(experiment.world.plant);
    if (experiment.world.plant == core::PlantEngine::kOde && summary.contains("simulator"))
      summary["simulator"]["integrator"] = "ODE dWorldStep (gpmpc::sim::make_ode_arm)";
    // Only when set, so that the summaries of undelayed runs stay as they were.
    if (run->command_delay_substeps != 0) summary["command_delay_substeps"] = run->command_delay_substeps;
    if (run->adaptive.enabled) summary["adaptive"] = adaptive_summary(run->adaptive);
  }
  return summary;
}

}  // namespace gpmpc::experiment
