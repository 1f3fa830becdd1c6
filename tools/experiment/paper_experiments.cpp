#include "paper_experiments.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "gpmpc/core/skill/paper_skills.hpp"

namespace gpmpc::experiment {
namespace {

using nlohmann::json;
constexpr const char* kReferenceNote =
    "stand-in for the paper's eq. (26) (not reproduced), see core/skill/paper_skills.hpp";
constexpr double kStaticRegionEnd = 2.0;  // s, planar-joint

// Rate of a reference by central differences, one-sided at its ends (the
// stand-in references are held outside [0, duration]).
template <class Reference>
std::array<double, 2> rate(const Reference& reference, double t_s, double begin_s, double end_s) {
  constexpr double kH = 1e-6;
  const double a = std::max(begin_s, t_s - kH), b = std::min(end_s, t_s + kH);
  if (b <= a) return {0.0, 0.0};
  const auto ya = reference(a), yb = reference(b);
  return {(yb[0] - ya[0]) / (b - a), (yb[1] - ya[1]) / (b - a)};
}

json controller_description(const core::SkillSpec& s) {
  const core::OutputSpec& o = s.outputs.front();
  return json{{"horizon", s.horizon},
              {"period_s", s.period_s},
              {"torque_weight", s.torque_weight},
              {"torque_limit_nm", s.torque_max_nm},
              {"position_weight", s.position_weight},
              {"velocity_weight", s.velocity_weight},
              {"velocity_weight_outside_limits", s.velocity_weight_outside_limits},
              {"covariance", core::to_string(s.covariance)},
              {"gp_sigma_f", o.gp.sigma_f},
              {"gp_length_scale_s", o.gp.length_scale_s},
              {"gp_training_rate_hz", 50},
              {"model_error", std::string(core::to_string(s.model_error.pattern)) + " " +
                                  std::to_string(static_cast<int>(std::lround(100 * s.model_error.relative_error))) +
                                  "% (controller's model vs the true arm)"},
              {"disturbance_observer", s.disturbance_observer},
              {"start_q_rad", s.q0_rad}};
}

json simulator_description(const core::SkillSpec& s) {
  return json{{"model", "true PlanarTwoLinkArm (shared/reference/planar2.md)"},
              {"integrator", "RK4 (gpmpc::sim::ArmIntegrator)"},
              {"step_s", s.sim_step_s},
              {"torque_hold", "zero-order hold over each control period"},
              {"torque_saturation_nm", s.torque_max_nm}};
}

json regions_json(const std::vector<Region>& regions) {
  json j = json::array();
  for (const Region& r : regions)
    j.push_back({{"name", r.name}, {"begin_s", r.begin_s}, {"end_s", r.end_s}, {"include_end", r.include_end}});
  return j;
}

json limits_json(const std::vector<Limit>& limits) {
  json j = json::array();
  for (const Limit& l : limits)
    j.push_back({{"name", l.name},
                 {"target", l.target == Limit::Target::kJoint ? "joint" : "output"},
                 {"index", l.index},
                 {"side", l.upper ? "max" : "min"},
                 {"value", l.value}});
  return j;
}

}  // namespace

Experiment planar_joint_experiment(bool disturbance_observer) {
  Experiment e;
  e.spec = core::planar_joint_skill();
  e.spec.disturbance_observer = disturbance_observer;
  e.name = e.spec.name;
  const double end = e.spec.duration_s;
  e.reference = [end](double t, Eigen::Ref<Eigen::VectorXd> y, Eigen::Ref<Eigen::VectorXd> yd) {
    const auto p = core::planar_joint_reference(t);
    const auto v = rate(core::planar_joint_reference, t, 0.0, end);
    y << p[0], p[1];
    yd << v[0], v[1];
  };
  MetricsSpec& m = e.metrics;
  m.task_space = false;
  for (const auto& o : e.spec.outputs) m.wrap_angle.push_back(o.wrap_angle);
  m.regions = {{"static", 0.0, 2.0, false},
               {"middle", 2.0, 4.0, false},
               {"low", 4.0, 8.0, true},
               {"low_steady", 5.0, 8.0, true}};
  m.horizon = e.spec.horizon;
  m.period_s = e.spec.period_s;
  m.free_swing_end_s = kStaticRegionEnd;
  m.low_variance_start_s = 4.0;
  m.torque_limit_nm = e.spec.torque_max_nm;

  e.description = {
      {"paper_section", "IV.A.1"},
      {"reference", kReferenceNote},
      {"angle_error", "wrapped to (-pi, pi]"},
      {"error_target",
       "rmse_rad / max_err_rad: the demonstrated reference (planar_joint_reference); "
       "rmse_to_gp_mean_rad: the GP posterior mean"},
      {"regions", regions_json(m.regions)},
      {"free_swing",
       "free_swing_max_abs_tau: max |tau| over steps whose horizon does not reach t = 2 s (t_k + N dt < 2 s)"},
      {"gp_noise_std", json{{"[0,2) s", 1e3}, {"[2,4) s", 0.75}, {"[4,8] s", 0.05}}},
      {"controller", controller_description(e.spec)},
      {"simulator", simulator_description(e.spec)},
  };
  return e;
}

json planar_task_reachability() {
  const core::SkillSpec s = core::planar_task_skill(1.0);
  const double reach = s.planar.link1_length_m + s.planar.link2_length_m;
  const int steps = static_cast<int>(std::lround(s.duration_s / s.period_s));
  int reachable = 0, within = 0, both = 0, printed_reachable = 0;
  for (int k = 0; k <= steps; ++k) {
    const double t = k * s.period_s;
    const auto p = core::planar_task_reference(t);
    const auto printed = core::planar_reference(t);
    const bool in_reach = std::hypot(p[0], p[1]) <= reach;
    // q2 <= 2 rad never excludes a reachable point: its elbow-down solution has q2 <= 0.
    const bool in_limits = p[0] <= s.outputs[0].max && p[1] >= s.outputs[1].min;
    reachable += in_reach ? 1 : 0;
    within += in_limits ? 1 : 0;
    both += in_reach && in_limits ? 1 : 0;
    printed_reachable += std::hypot(printed[0], printed[1]) <= reach ? 1 : 0;
  }
  const double n = steps + 1;
  return json{{"samples", steps + 1},
              {"grid", "the control grid t_k = k * 0.01 s over [0, 6] s"},
              {"reach_m", reach},
              {"reachable", reachable / n},
              {"within_task_limits", within / n},
              {"reachable_and_within_limits", both / n},
              {"q2_limit_note", "q2 <= 2 rad excludes no reachable point (elbow-down IK has q2 <= 0)"},
              {"as_printed_base_at_origin_reachable", printed_reachable / n}};
}

Experiment planar_task_experiment(double velocity_weight_outside, bool disturbance_observer) {
  Experiment e;
  e.spec = core::planar_task_skill(velocity_weight_outside);
  e.spec.disturbance_observer = disturbance_observer;
  e.name = e.spec.name;
  const double end = e.spec.duration_s;
  e.reference = [end](double t, Eigen::Ref<Eigen::VectorXd> y, Eigen::Ref<Eigen::VectorXd> yd) {
    const auto p = core::planar_task_reference(t);
    const auto v = rate(core::planar_task_reference, t, 0.0, end);
    y << p[0], p[1];
    yd << v[0], v[1];
  };
  MetricsSpec& m = e.metrics;
  m.task_space = true;
  m.wrap_angle.assign(e.spec.outputs.size(), false);
  m.horizon = e.spec.horizon;
  m.period_s = e.spec.period_s;
  m.torque_limit_nm = e.spec.torque_max_nm;
  m.limits = {{"q2_max_rad", Limit::Target::kJoint, 1, true, e.spec.joint_max_rad[1]},
              {"y_max_m", Limit::Target::kOutput, 0, true, e.spec.outputs[0].max},
              {"z_min_m", Limit::Target::kOutput, 1, false, e.spec.outputs[1].min}};

  const double noise_std = std::sqrt(e.spec.outputs[0].training.noise_variances.front());
  e.description = {
      {"paper_section", "IV.A.2"},
      {"reference", kReferenceNote},
      {"placement",
       "base at the origin; the path and its y/z limits scaled by kPlanarTaskScale = 0.5 about the origin "
       "(printed y <= 1.6 m, z >= 0.8 m become 0.8 m, 0.4 m)"},
      {"scale", core::kPlanarTaskScale},
      {"error_target",
       "rmse_pos_m / rmse_vel_mps: the demonstrated (scaled) reference path and its rate; "
       "*_to_gp_mean: the GP posterior mean and the derivative GP's mean"},
      {"limits", limits_json(m.limits)},
      {"limit_sampling", "max_violation on the 100 Hz samples; max_violation_1khz at every integrator substep"},
      {"gp_noise_std_m", noise_std},
      {"gp_noise_note", "0.05 as printed, scaled with the path"},
      {"start", "at rest at the path's start clamped into the limits (elbow-down IK)"},
      {"reachability", planar_task_reachability()},
      {"controller", controller_description(e.spec)},
      {"simulator", simulator_description(e.spec)},
  };
  return e;
}

Experiment paper_experiment(const std::string& name, bool disturbance_observer) {
  if (name == "planar-joint") return planar_joint_experiment(disturbance_observer);
  if (name == "planar-task") return planar_task_experiment(1.0, disturbance_observer);
  if (name == "planar-task-vel100") return planar_task_experiment(100.0, disturbance_observer);
  throw std::invalid_argument("unknown experiment '" + name + "' (known: planar-joint, planar-task, planar-task-vel100)");
}

std::vector<std::string> paper_experiment_names() { return {"planar-joint", "planar-task", "planar-task-vel100"}; }

}  // namespace gpmpc::experiment
