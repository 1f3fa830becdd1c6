#include "gpmpc/experiment/lasa_closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/experiment/correlation.hpp"
#include "gpmpc/experiment/metrics.hpp"

namespace gpmpc::experiment::lasa {
namespace {

using Wam = core::SerialArm<4>;
using JointVec = Wam::JointVec;

double percentile_or_zero(const std::vector<double>& v, double p) { return v.empty() ? 0.0 : percentile(v, p); }

// The rows of steps 0 … num_steps − 1, and the row of step num_steps (its
// state is the arm after the last step's period).
std::vector<const StepRecord*> skill_rows(const RecordTable& table, int num_steps, const StepRecord*& final_row) {
  std::vector<const StepRecord*> rows;
  final_row = nullptr;
  for (const StepRecord& r : table.rows) {
    if (r.step == num_steps) {
      final_row = &r;
      break;
    }
    if (r.step > num_steps) break;
    rows.push_back(&r);
  }
  if (final_row == nullptr)
    throw std::runtime_error("the run ends before the state one period after the skill (step " +
                             std::to_string(num_steps) + "); run the daemon with --exit-after > 0");
  return rows;
}

}  // namespace

LasaRunMetrics lasa_metrics(const core::World& world, const core::SkillSpec& spec,
                            const core::DemonstrationStatistics& stats, const core::LasaWorkspaceMapping& mapping,
                            const RecordTable& table, std::vector<LasaTraceRow>* trace) {
  const int num_steps = static_cast<int>(std::lround(spec.duration_s / spec.period_s));
  const StepRecord* final_row = nullptr;
  const std::vector<const StepRecord*> steps = skill_rows(table, num_steps, final_row);
  if (world.arm != core::ArmKind::kWam4) throw std::runtime_error("lasa_metrics: the world's arm is not the WAM");
  const Wam truth(core::wam4_parameters(world.wam4));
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

  for (const StepRecord* row : steps) {
    const StepRecord& step = *row;
    const double t = step.t_s;
    const JointVec q = step.q_rad;
    step_us.push_back(step.total_us);
    if (step.step_cpu_us >= 0.0) step_cpu_us.push_back(step.step_cpu_us);
    if (step.relaxed) ++m.relaxed_steps;
    if (step.fallback != core::MpcFallback::kNone) ++m.fallback_steps;
    if (step.qp_status != core::QpStatus::kOptimal) ++m.non_optimal_steps;
    if (step.torque_clipped) ++m.torque_clipped_steps;
    if (step.velocity_weight_raised) ++m.velocity_raised_steps;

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
        tau_joint_sum[static_cast<std::size_t>(j)] += std::abs(step.tau_nm(j));
        tau_sum += std::abs(step.tau_nm(j));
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
      for (int j = 0; j < 4; ++j) {
        row.q[static_cast<std::size_t>(j)] = step.q_rad(j);
        row.tau[static_cast<std::size_t>(j)] = step.tau_nm(j);
      }
      for (int i = 0; i < 3; ++i) {
        const auto u = static_cast<std::size_t>(i);
        row.tool[u] = tool(i);
        row.exemplar_mean[u] = mean(i);
        row.exemplar_std[u] = std(i);
        row.gp_mean[u] = step.gp_mean(i);
        row.gp_std[u] = step.gp_std(i);
      }
      row.step_us = step.total_us;
      row.relaxed = step.relaxed;
      row.fallback = step.fallback != core::MpcFallback::kNone;
      trace->push_back(row);
    }
  }

  const Eigen::Vector3d final_tool = truth.tool_position(JointVec(final_row->q_rad));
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
    m.mean_abs_tau_joint_nm[static_cast<std::size_t>(j)] =
        tau_joint_sum[static_cast<std::size_t>(j)] / std::max(1, skill_samples);
  const TorqueChange change = torque_change_per_step(table);
  m.torque_change_peak_nm = change.peak_nm;
  m.torque_change_rms_nm = change.rms_nm;
  m.step_us_p50 = percentile_or_zero(step_us, 50.0);
  m.step_us_p90 = percentile_or_zero(step_us, 90.0);
  m.step_us_p99 = percentile_or_zero(step_us, 99.0);
  m.step_us_max = percentile_or_zero(step_us, 100.0);
  const bool cpu_measured = !step_cpu_us.empty();
  m.step_cpu_us_p50 = cpu_measured ? percentile_or_zero(step_cpu_us, 50.0) : -1.0;
  m.step_cpu_us_p99 = cpu_measured ? percentile_or_zero(step_cpu_us, 99.0) : -1.0;
  m.step_cpu_us_max = cpu_measured ? percentile_or_zero(step_cpu_us, 100.0) : -1.0;
  return m;
}

LasaRunMetrics run_lasa_closed_loop(const core::World& world, const core::SkillSpec& spec,
                                    const core::DemonstrationStatistics& stats,
                                    const core::LasaWorkspaceMapping& mapping, std::vector<LasaTraceRow>* trace,
                                    double hold_damping_nms, int command_delay_substeps, AdaptiveTrace* adaptive) {
  Experiment e;
  e.name = spec.name;
  e.world = world;
  e.spec = spec;
  e.hold_damping_nms = hold_damping_nms;
  ClosedLoopOptions options;
  options.command_delay_substeps = command_delay_substeps;
  ClosedLoopRun run = run_closed_loop(e, options);
  if (adaptive != nullptr) *adaptive = std::move(run.adaptive);
  return lasa_metrics(world, spec, stats, mapping, run.table, trace);
}

}  // namespace gpmpc::experiment::lasa
