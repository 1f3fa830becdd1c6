#include "gpmpc/experiment/closed_loop.hpp"

#include <chrono>
#include <cmath>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/sim/arm_integrator.hpp"

namespace gpmpc::experiment {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

template <class Model>
ClosedLoopRun run_on(const Experiment& e, const Model& truth, const ClosedLoopOptions& options) {
  constexpr int kNq = Model::kNq;
  using JointVec = typename Model::JointVec;
  const core::SkillSpec& spec = e.spec;
  ClosedLoopRun run;

  const auto setup_start = Clock::now();
  const std::unique_ptr<core::SkillController> controller = core::make_skill_controller(spec);
  run.setup_s = seconds_since(setup_start);

  typename sim::ArmIntegrator<Model>::Settings settings;
  settings.step_s = spec.sim_step_s;
  settings.control_period_s = spec.period_s;
  for (int j = 0; j < kNq; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    settings.torque_limit_nm(j) = std::min(-spec.torque_min_nm[jj], spec.torque_max_nm[jj]);
    if (!spec.viscous_friction_nms.empty()) settings.viscous_friction_nms(j) = spec.viscous_friction_nms[jj];
  }
  sim::ArmIntegrator<Model> arm(truth, settings);
  JointVec q0, qd0 = JointVec::Zero();
  for (int j = 0; j < kNq; ++j) {
    q0(j) = spec.q0_rad[static_cast<std::size_t>(j)];
    if (!spec.qd0_radps.empty()) qd0(j) = spec.qd0_radps[static_cast<std::size_t>(j)];
  }
  arm.reset(q0, qd0);

  const std::vector<Limit>& limits = e.metrics.limits;
  std::vector<double> substep_violation(limits.size(), 0.0);
  const auto check_limits = [&](const JointVec& q) {
    if (limits.empty()) return;
    const core::Vector3 p = truth.tool_position(q);
    for (std::size_t k = 0; k < limits.size(); ++k) {
      const Limit& l = limits[k];
      double v = 0.0;
      if (l.target == Limit::Target::kJoint)
        v = q(l.index);
      else
        v = spec.space == core::TrackingSpace::kJoint ? q(l.index) : p(spec.task_rows[static_cast<std::size_t>(l.index)]);
      substep_violation[k] = std::max(substep_violation[k], l.upper ? v - l.value : l.value - v);
    }
  };

  run.table = make_record_table(spec);
  const int last_step = static_cast<int>(std::lround(spec.duration_s / spec.period_s));
  run.table.rows.reserve(static_cast<std::size_t>(last_step) + 1);
  Eigen::VectorXd q(kNq), qd(kNq);
  const auto loop_start = Clock::now();
  for (int k = 0; k <= last_step; ++k) {
    const double t = k * spec.period_s;
    q = arm.q();
    qd = arm.qd();
    check_limits(arm.q());
    const core::SkillStepOutput& out = controller->step(t, q, qd);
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
    r.gp_read_us = out.gp_read_us;
    r.condense_us = out.condense_us;
    r.qp_us = out.qp_us;
    r.total_us = out.total_us;
    run.table.rows.push_back(std::move(r));
    if (k < last_step) {
      const JointVec tau = out.torque_nm;
      for (int s = 0; s < arm.substeps_per_period(); ++s) {
        arm.integrate(tau, 1);
        check_limits(arm.q());
      }
    }
    if (options.progress && (k % std::max(1, options.progress_every) == 0 || k == last_step))
      options.progress(k, last_step + 1);
  }
  run.run_s = seconds_since(loop_start);

  fill_true_outputs(spec, run.table);
  fill_gp_statistics(spec, run.table);
  fill_reference(e, run.table);
  for (std::size_t k = 0; k < limits.size(); ++k)
    run.max_violation_substeps[limits[k].name] = std::max(0.0, substep_violation[k]);
  return run;
}

}  // namespace

ClosedLoopRun run_closed_loop(const Experiment& experiment, const ClosedLoopOptions& options) {
  core::validate(experiment.spec);
  if (experiment.spec.q0_rad.empty()) throw core::SetupError("experiment " + experiment.name + ": no start state");
  if (experiment.spec.arm == core::ArmKind::kPlanar2)
    return run_on(experiment, core::PlanarTwoLinkArm(experiment.spec.planar), options);
  return run_on(experiment, core::SerialArm<core::kWam4Joints>(core::wam4_parameters(experiment.spec.wam4)), options);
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
  }
  return summary;
}

}  // namespace gpmpc::experiment
