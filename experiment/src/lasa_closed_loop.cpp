#include "gpmpc/experiment/lasa_closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/sim/arm_integrator.hpp"
#include "gpmpc/experiment/correlation.hpp"

namespace gpmpc::experiment::lasa {
namespace {

using Wam = core::SerialArm<4>;
using JointVec = Wam::JointVec;

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size()))) ;
  return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
}

double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

LasaRunMetrics lasa_metrics(const core::SkillSpec& spec, const core::DemonstrationStatistics& stats,
                            const core::LasaWorkspaceMapping& mapping, const std::vector<LasaStep>& steps,
                            const std::array<double, 4>& final_q, std::vector<LasaTraceRow>* trace) {
  const Wam truth(core::wam4_parameters(spec.wam4));
  const Eigen::Vector3d normal = mapping.normal();
  const Eigen::Vector3d goal = mapping.to_world(0.0, 0.0);
  const double skill_end_s = stats.duration_s;
  LasaRunMetrics m;
  m.steps = static_cast<int>(steps.size());
  std::vector<double> step_us, step_cpu_us;
  step_us.reserve(steps.size());
  step_cpu_us.reserve(steps.size());
  double squared_error_sum = 0.0, tau_sum = 0.0, squared_velocity_error_sum = 0.0;
  // The rates of the sampled tool point and exemplar mean: forward
  // differences between consecutive samples of the skill.
  Eigen::Vector3d previous_tool = Eigen::Vector3d::Zero(), previous_mean = Eigen::Vector3d::Zero();
  double previous_t = 0.0;
  bool have_previous = false;
  std::vector<double> tool_rates, mean_rates;  // every axis, stacked
  tool_rates.reserve(3 * steps.size());
  mean_rates.reserve(3 * steps.size());
  std::array<double, 4> tau_joint_sum{};
  int skill_samples = 0;
  if (trace != nullptr) trace->clear();

  for (const LasaStep& step : steps) {
    const double t = step.t_s;
    const JointVec q = Eigen::Map<const JointVec>(step.q.data());
    step_us.push_back(step.step_us);
    if (step.step_cpu_us >= 0.0) step_cpu_us.push_back(step.step_cpu_us);
    if (step.relaxed) ++m.relaxed_steps;
    if (step.fallback) ++m.fallback_steps;
    if (step.non_optimal) ++m.non_optimal_steps;
    if (step.torque_clipped) ++m.torque_clipped_steps;
    if (step.velocity_raised) ++m.velocity_raised_steps;

    const Eigen::Vector3d tool = truth.tool_position(q);
    const Eigen::Vector3d mean = core::lasa_exemplar_mean(stats, mapping, t);
    const Eigen::Vector3d std = core::lasa_exemplar_std(stats, mapping, t);
    const Eigen::Vector3d error = tool - mean;
    for (int j = 0; j < 4; ++j) {
      const double below = spec.joint_min_rad[static_cast<std::size_t>(j)] - q(j);
      const double above = q(j) - spec.joint_max_rad[static_cast<std::size_t>(j)];
      m.max_joint_violation_rad = std::max({m.max_joint_violation_rad, below, above});
    }
    bool on_limit = false;
    for (int i = 0; i < 3; ++i) {
      const auto& o = spec.outputs[static_cast<std::size_t>(i)];
      m.max_task_violation_m = std::max({m.max_task_violation_m, o.min - tool(i), tool(i) - o.max});
      on_limit = on_limit || tool(i) - o.min <= kLimitActiveM || o.max - tool(i) <= kLimitActiveM;
    }
    if (on_limit) ++m.limit_active_steps;
    if (t <= skill_end_s + 1e-9) {
      if (have_previous) {
        const Eigen::Vector3d v_tool = (tool - previous_tool) / (t - previous_t);
        const Eigen::Vector3d v_mean = (mean - previous_mean) / (t - previous_t);
        squared_velocity_error_sum += (v_tool - v_mean).squaredNorm();
        for (int i = 0; i < 3; ++i) {
          tool_rates.push_back(v_tool(i));
          mean_rates.push_back(v_mean(i));
        }
      }
      previous_tool = tool;
      previous_mean = mean;
      previous_t = t;
      have_previous = true;
      m.goal_normal_offset_skill_end_m = (tool - goal).dot(normal);
      ++skill_samples;
      squared_error_sum += error.squaredNorm();
      for (int j = 0; j < 4; ++j) {
        tau_joint_sum[static_cast<std::size_t>(j)] += std::abs(step.tau[static_cast<std::size_t>(j)]);
        tau_sum += std::abs(step.tau[static_cast<std::size_t>(j)]);
      }
      for (int i = 0; i < 3; ++i) {
        const double ratio = std::abs(error(i)) / std(i);
        auto& best = m.max_err_over_std_axis[static_cast<std::size_t>(i)];
        best = std::max(best, ratio);
        // The headline: plane axes only (those with the demonstrations' std).
        if (std::abs(normal(i)) < 0.5 && ratio > m.max_err_over_std) {
          m.max_err_over_std = ratio;
          m.max_err_over_std_time_s = t;
        }
      }
    }
    if (trace != nullptr) {
      LasaTraceRow row;
      row.t_s = t;
      row.q = step.q;
      row.tau = step.tau;
      for (int i = 0; i < 3; ++i) {
        const auto u = static_cast<std::size_t>(i);
        row.tool[u] = tool(i);
        row.exemplar_mean[u] = mean(i);
        row.exemplar_std[u] = std(i);
      }
      row.gp_mean = step.gp_mean;
      row.gp_std = step.gp_std;
      row.step_us = step.step_us;
      row.relaxed = step.relaxed;
      row.fallback = step.fallback;
      trace->push_back(row);
    }
  }

  const Eigen::Vector3d final_tool = truth.tool_position(Eigen::Map<const JointVec>(final_q.data()));
  const Eigen::Vector3d goal_error = final_tool - goal;
  m.goal_error_m = goal_error.norm();
  m.goal_normal_offset_m = goal_error.dot(normal);
  m.goal_error_plane_m = (goal_error - m.goal_normal_offset_m * normal).norm();
  m.max_violation = std::max(m.max_joint_violation_rad, m.max_task_violation_m);
  m.rmse_m = std::sqrt(squared_error_sum / std::max(1, skill_samples));
  m.rmse_velocity_mps = std::sqrt(squared_velocity_error_sum / std::max(1, skill_samples - 1));
  m.velocity_correlation = pearson_correlation(tool_rates, mean_rates);
  m.mean_abs_tau_nm = tau_sum / (4.0 * std::max(1, skill_samples));
  for (int j = 0; j < 4; ++j)
    m.mean_abs_tau_joint_nm[static_cast<std::size_t>(j)] = tau_joint_sum[static_cast<std::size_t>(j)] / std::max(1, skill_samples);
  m.step_us_p50 = percentile(step_us, 50.0);
  m.step_us_p90 = percentile(step_us, 90.0);
  m.step_us_p99 = percentile(step_us, 99.0);
  m.step_us_max = percentile(step_us, 100.0);
  const bool cpu_measured = !step_cpu_us.empty();
  m.step_cpu_us_p50 = cpu_measured ? percentile(step_cpu_us, 50.0) : -1.0;
  m.step_cpu_us_p99 = cpu_measured ? percentile(step_cpu_us, 99.0) : -1.0;
  m.step_cpu_us_max = cpu_measured ? percentile(step_cpu_us, 100.0) : -1.0;
  return m;
}

LasaRunMetrics run_lasa_closed_loop(const core::SkillSpec& spec, const core::DemonstrationStatistics& stats,
                                    const core::LasaWorkspaceMapping& mapping, std::vector<LasaTraceRow>* trace) {
  auto controller = core::make_skill_controller(spec);
  const Wam truth(core::wam4_parameters(spec.wam4));
  sim::IntegratorSettings<4> sim_settings;
  sim_settings.step_s = spec.sim_step_s;
  sim_settings.control_period_s = spec.period_s;
  for (int j = 0; j < 4; ++j)
    sim_settings.torque_limit_nm(j) = std::max(std::abs(spec.torque_min_nm[static_cast<std::size_t>(j)]),
                                               std::abs(spec.torque_max_nm[static_cast<std::size_t>(j)]));
  sim::ArmIntegrator<Wam> arm(truth, sim_settings);
  arm.reset(Eigen::Map<const JointVec>(spec.q0_rad.data()), JointVec::Zero());

  const int num_steps = static_cast<int>(std::lround(spec.duration_s / spec.period_s));
  std::vector<LasaStep> steps;
  steps.reserve(static_cast<std::size_t>(num_steps));
  for (int k = 0; k < num_steps; ++k) {
    LasaStep step;
    step.t_s = k * spec.period_s;
    const JointVec q = arm.q(), qd = arm.qd();
    const double cpu_before = thread_cpu_us();
    const core::SkillStepOutput& out = controller->step(step.t_s, q, qd);
    step.step_cpu_us = thread_cpu_us() - cpu_before;
    step.step_us = out.total_us;
    step.relaxed = out.relaxed;
    step.fallback = out.fallback != core::MpcFallback::kNone;
    step.non_optimal = out.qp_status != core::QpStatus::kOptimal;
    step.torque_clipped = out.torque_clipped;
    step.velocity_raised = out.velocity_weight_raised;
    for (int j = 0; j < 4; ++j) {
      step.q[static_cast<std::size_t>(j)] = q(j);
      step.tau[static_cast<std::size_t>(j)] = out.torque_nm(j);
    }
    for (int i = 0; i < 3; ++i) {
      step.gp_mean[static_cast<std::size_t>(i)] = out.gp_mean(i);
      step.gp_std[static_cast<std::size_t>(i)] = out.gp_std(i);
    }
    steps.push_back(step);
    arm.step(out.torque_nm);
  }
  std::array<double, 4> final_q{};
  for (int j = 0; j < 4; ++j) final_q[static_cast<std::size_t>(j)] = arm.q()(j);
  return lasa_metrics(spec, stats, mapping, steps, final_q, trace);
}

}  // namespace gpmpc::experiment::lasa
