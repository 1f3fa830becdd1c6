// One LASA skill run in closed loop, in process (closed_loop.hpp: the
// skill's controller, its model carrying the skill's model error, against
// the TRUE WAM of sim::SimulatedArm at the skill's simulator step, 1 kHz,
// the torque held over each 10 ms control period), and the metrics of the
// paper's Table I and claims, from the run's record table or from one
// read from a daemon + sim LCM log.
//
// Metrics, over the skill (t ∈ [0, T], T the demos' common duration) unless
// said otherwise:
//   goal_error_m        |tool − goal| (3-D) at the end of the run, i.e.
//                       after the skill plus kLasaSettleS at rest on the goal;
//   goal_error_plane_m  the same within the writing plane;
//   goal_normal_offset_m, goal_normal_offset_skill_end_m   the signed
//                       component along the plane normal at the end of the
//                       run and at the skill's end (t = T), which shows
//                       whether a normal offset is still decaying;
//   max_err_over_std    per world axis, max over t of |tool − exemplar mean|
//                       / exemplar std (the std floored as the GP noise is);
//                       the headline value is the larger of the two plane
//                       axes (the normal's std is prescribed, not demonstrated);
//   rmse_m              RMS over t of |tool − exemplar mean| (3-D);
//   rmse_velocity_mps   RMS over t of |v_tool − v_mean| (3-D), both rates
//                       the forward difference of the 100 Hz samples, so
//                       that a log gives the same; velocity_correlation the
//                       Pearson correlation of the two rates, all axes
//                       stacked (1 = the demonstrated velocity profile kept;
//                       NaN, null in JSON, where undefined);
//   limit_active_steps  steps whose tool point is within kLimitActiveM of a
//                       task-space limit or beyond it (whole run);
//   velocity_raised_steps  steps on which the velocity cost was raised near
//                       the limits (in process only: the protocol does not
//                       carry it);
//   mean_abs_tau_nm     mean over t and joints of |τ| (Table I), and per joint;
//   max_violation       the largest excess of the true state over a joint
//                       limit (rad) or a task-space limit (m), whole run;
//   relaxed_steps, fallback_steps, non_optimal_steps   whole run;
//   step_us             percentiles of the controller step's compute time
//                       (wall clock, as the controller reports it), and
//                       step_cpu_us the same in thread CPU time, which other
//                       programs on a loaded machine do not inflate (in
//                       process only: absent, -1, from an LCM log).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "gpmpc/core/model/damped_hold.hpp"
#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/experiment/adaptive_trace.hpp"
#include "gpmpc/experiment/records.hpp"

namespace gpmpc::experiment::lasa {

// How close to a task-space limit the tool point counts as on it, m.
inline constexpr double kLimitActiveM = 1e-3;

struct LasaTraceRow {
  double t_s = 0.0;
  std::array<double, 4> q{}, tau{};
  std::array<double, 3> tool{}, exemplar_mean{}, exemplar_std{}, gp_mean{}, gp_std{};
  double step_us = 0.0;
  bool relaxed = false;
  bool fallback = false;
};

struct LasaRunMetrics {
  double goal_error_m = 0.0;
  double goal_error_plane_m = 0.0;
  double goal_normal_offset_m = 0.0;
  double goal_normal_offset_skill_end_m = 0.0;
  std::array<double, 3> max_err_over_std_axis{};
  double max_err_over_std = 0.0;
  double max_err_over_std_time_s = 0.0;  // where the headline value is reached
  double rmse_m = 0.0;
  double rmse_velocity_mps = 0.0;
  double velocity_correlation = 0.0;
  double mean_abs_tau_nm = 0.0;
  std::array<double, 4> mean_abs_tau_joint_nm{};
  double max_violation = 0.0;
  double max_joint_violation_rad = 0.0;
  double max_task_violation_m = 0.0;
  int steps = 0;
  int relaxed_steps = 0;
  int fallback_steps = 0;
  int non_optimal_steps = 0;
  int torque_clipped_steps = 0;
  double torque_change_peak_nm = 0.0;  // per control step (metrics.hpp, torque_change_per_step)
  double torque_change_rms_nm = 0.0;
  int limit_active_steps = 0;
  int velocity_raised_steps = 0;
  double step_us_p50 = 0.0, step_us_p90 = 0.0, step_us_p99 = 0.0, step_us_max = 0.0;
  double step_cpu_us_p50 = 0.0, step_cpu_us_p99 = 0.0, step_cpu_us_max = 0.0;
};

// The metrics of a run's record table (the closed loop of closed_loop.hpp,
// or read_lcm_log of a daemon + sim run): steps k = 0 … spec.duration_s/Δt − 1,
// and the joint angles of the row after the last one (for the goal error);
// fills trace when given; the tool point is the world's true arm's. Throws
// std::runtime_error when the table ends before that row.
LasaRunMetrics lasa_metrics(const core::World& world, const core::SkillSpec& spec,
                            const core::DemonstrationStatistics& stats, const core::LasaWorkspaceMapping& mapping,
                            const RecordTable& table, std::vector<LasaTraceRow>* trace = nullptr);

// Runs the skill once in its world (duration spec.duration_s), the
// controller's fallback holding with hold_damping_nms ([run]), each command
// acting from substep command_delay_substeps of its period
// (ClosedLoopOptions::command_delay_substeps, gpmpc-sim's realtime delay
// model; 0: the whole period); fills trace when given, and adaptive (the
// adaptive model's trace, closed_loop.hpp) when given.
LasaRunMetrics run_lasa_closed_loop(const core::World& world, const core::SkillSpec& spec,
                                    const core::DemonstrationStatistics& stats,
                                    const core::LasaWorkspaceMapping& mapping,
                                    std::vector<LasaTraceRow>* trace = nullptr,
                                    double hold_damping_nms = core::kDefaultHoldDampingNms,
                                    int command_delay_substeps = 0, AdaptiveTrace* adaptive = nullptr);

}  // namespace gpmpc::experiment::lasa
