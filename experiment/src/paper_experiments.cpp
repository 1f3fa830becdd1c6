#include "gpmpc/experiment/paper_experiments.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"

namespace gpmpc::experiment {
namespace {

using nlohmann::json;
constexpr const char* kReferenceNote = "the paper's eq. (26), see core/skill/paper_skills.hpp";
constexpr double kStaticRegionEnd = 2.0;   // s, planar-joint
constexpr double kLowVarianceStart = 4.0;  // s, planar-joint: where σn = 0.05 begins

using Family = setup::PlanarFamily;

Family family_of(const std::string& base) {
  const setup::BuiltinSkill* entry = setup::find_builtin_skill(base);
  if (entry == nullptr)
    throw std::invalid_argument("no planar experiment starts from base '" + base +
                                "' (known: " + setup::quoted_builtin_names() + ")");
  return entry->family;
}

// Rate of a reference by central differences, one-sided at its ends (the
// references are held outside [0, duration]).
template <class Reference>
std::array<double, 2> rate(const Reference& reference, double t_s, double begin_s, double end_s) {
  constexpr double kH = 1e-6;
  const double a = std::max(begin_s, t_s - kH), b = std::min(end_s, t_s + kH);
  if (b <= a) return {0.0, 0.0};
  const auto ya = reference(a), yb = reference(b);
  return {(yb[0] - ya[0]) / (b - a), (yb[1] - ya[1]) / (b - a)};
}

// The reference and its rate at skill time t; end_s is where the base's
// reference stops (it is held after), whatever duration the run has.
template <class Reference>
std::function<void(double, Eigen::Ref<Eigen::VectorXd>, Eigen::Ref<Eigen::VectorXd>)> sampled(Reference reference,
                                                                                              double end_s) {
  return [reference, end_s](double t, Eigen::Ref<Eigen::VectorXd> y, Eigen::Ref<Eigen::VectorXd> yd) {
    const auto p = reference(t);
    const auto v = rate(reference, t, 0.0, end_s);
    y << p[0], p[1];
    yd << v[0], v[1];
  };
}

std::string format(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// One value when every output has it, else one per output by name.
template <class Get>
json per_output(const core::SkillSpec& s, Get get) {
  const auto first = get(s.outputs.front());
  bool same = true;
  for (const auto& o : s.outputs) same = same && get(o) == first;
  if (same) return json(first);
  json j = json::object();
  for (const auto& o : s.outputs) j[o.name] = get(o);
  return j;
}

// The symmetric saturation of each joint: what the simulator clips to.
std::vector<double> torque_saturation(const core::SkillSpec& s) {
  std::vector<double> out;
  for (std::size_t j = 0; j < s.torque_max_nm.size(); ++j)
    out.push_back(std::min(-s.torque_min_nm[j], s.torque_max_nm[j]));
  return out;
}

// Every finite joint limit, then every finite output limit (min before max).
std::vector<Limit> limits_of(const core::SkillSpec& s) {
  std::vector<Limit> out;
  for (std::size_t j = 0; j < s.joint_min_rad.size() || j < s.joint_max_rad.size(); ++j) {
    const std::string q = "q" + std::to_string(j + 1);
    const int index = static_cast<int>(j);
    if (j < s.joint_min_rad.size() && std::isfinite(s.joint_min_rad[j]))
      out.push_back({q + "_min_rad", Limit::Target::kJoint, index, false, s.joint_min_rad[j]});
    if (j < s.joint_max_rad.size() && std::isfinite(s.joint_max_rad[j]))
      out.push_back({q + "_max_rad", Limit::Target::kJoint, index, true, s.joint_max_rad[j]});
  }
  const std::string unit = s.space == core::TrackingSpace::kTask ? "_m" : "_rad";
  for (std::size_t i = 0; i < s.outputs.size(); ++i) {
    const core::OutputSpec& o = s.outputs[i];
    const int index = static_cast<int>(i);
    if (std::isfinite(o.min)) out.push_back({o.name + "_min" + unit, Limit::Target::kOutput, index, false, o.min});
    if (std::isfinite(o.max)) out.push_back({o.name + "_max" + unit, Limit::Target::kOutput, index, true, o.max});
  }
  return out;
}

double training_rate_hz(const core::GpTrainingData& training) {
  const auto& t = training.times_s;
  if (t.size() < 2 || !(t.back() > t.front())) return 0.0;
  const double rate = static_cast<double>(t.size() - 1) / (t.back() - t.front());
  return std::round(rate * 1e6) / 1e6;
}

json controller_description(const core::World& w, const core::SkillSpec& s) {
  json c{{"horizon", s.horizon},
         {"period_s", s.period_s},
         {"duration_s", s.duration_s},
         {"torque_weight", s.torque_weight},
         {"torque_limit_nm", s.torque_max_nm},
         {"torque_min_nm", s.torque_min_nm},
         {"position_weight", s.position_weight},
         {"velocity_weight", s.velocity_weight},
         {"velocity_weight_outside_limits", s.velocity_weight_outside_limits},
         {"joint_velocity_damping", s.joint_velocity_damping},
         {"acceleration_regularisation", s.acceleration_regularisation},
         {"slack_linear_weight", s.slack_linear_weight},
         {"slack_quadratic_weight", s.slack_quadratic_weight},
         {"covariance", core::to_string(s.covariance)},
         {"gp_sigma_f", per_output(s, [](const core::OutputSpec& o) { return o.gp.sigma_f; })},
         {"gp_length_scale_s", per_output(s, [](const core::OutputSpec& o) { return o.gp.length_scale_s; })},
         {"gp_prior_mean", per_output(s, [](const core::OutputSpec& o) { return o.gp.prior_mean; })},
         {"gp_extrapolation",
          per_output(s, [](const core::OutputSpec& o) { return std::string(core::to_string(o.gp.extrapolation)); })},
         {"gp_training_rate_hz", per_output(s, [](const core::OutputSpec& o) { return training_rate_hz(o.training); })},
         {"model_error", std::string(core::to_string(w.model_error.pattern)) + " " +
                             std::to_string(static_cast<int>(std::lround(100 * w.model_error.relative_error))) +
                             "% (controller's model vs the true arm)"},
         {"model_relative_error", w.model_error.relative_error},
         {"disturbance_observer", s.disturbance_observer},
         {"disturbance_gain", s.disturbance_gain},
         {"qp_max_iterations", s.qp.max_iterations},
         {"start_q_rad", s.q0_rad},
         {"start_qd_radps", s.qd0_radps}};
  if (!s.joint_min_rad.empty()) c["joint_min_rad"] = s.joint_min_rad;
  if (!s.joint_max_rad.empty()) c["joint_max_rad"] = s.joint_max_rad;
  return c;
}

// The simulated (true) arm, as the simulator description names it.
std::string true_arm_name(const setup::SystemConfig& config) {
  switch (config.world.arm) {
    case core::ArmKind::kPlanar2: return "true PlanarTwoLinkArm (shared/reference/planar2.md)";
    case core::ArmKind::kWam4: return "true 4-dof WAM (shared/reference/wam4.md)";
    case core::ArmKind::kChain: break;
  }
  return "the arm file's joint chain (" + config.arm.resolved_file + ")";
}

json simulator_description(const setup::SystemConfig& config, const core::SkillSpec& s) {
  const core::World& w = config.world;
  json j{{"model", true_arm_name(config)},
         {"integrator", "RK4 (gpmpc::sim::ArmIntegrator)"},
         {"step_s", w.sim_step_s},
         {"torque_hold", "zero-order hold over each control period"},
         {"torque_saturation_nm", torque_saturation(s)}};
  if (!w.viscous_friction_nms.empty()) j["viscous_friction_nms"] = w.viscous_friction_nms;
  return j;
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

json angle_error_note(const core::SkillSpec& s) {
  std::string wrapped;
  for (const auto& o : s.outputs)
    if (o.wrap_angle) wrapped += (wrapped.empty() ? "" : ", ") + o.name;
  if (wrapped.empty()) return "not wrapped";
  bool all = true;
  for (const auto& o : s.outputs) all = all && o.wrap_angle;
  return all ? std::string("wrapped to (-pi, pi]") : "wrapped to (-pi, pi] for " + wrapped + ", not wrapped otherwise";
}

// The start as the base describes it, or as the configuration sets it.
std::string start_note(const setup::SystemConfig& config, const core::SkillSpec& base, const char* base_note) {
  const core::SkillSpec& s = config.skill;
  if (s.q0_rad != base.q0_rad || s.qd0_radps != base.qd0_radps)
    return "as configured ([skill.start]; controller.start_q_rad, start_qd_radps), not the base's";
  if (!config.warnings.empty()) return std::string(base_note) + ", with the base's limits; see config_warnings";
  return base_note;
}

}  // namespace

json planar_task_reachability(const core::World& w, const core::SkillSpec& s,
                              const core::PlanarTaskPlacement& placement) {
  const double reach = w.planar.link1_length_m + w.planar.link2_length_m;
  const int steps = static_cast<int>(std::lround(s.duration_s / s.period_s));
  int reachable = 0, within = 0, both = 0, printed_reachable = 0;
  for (int k = 0; k <= steps; ++k) {
    const double t = k * s.period_s;
    const auto p = core::placed_task_reference(t, placement);
    const auto printed = core::planar_reference(t);
    const bool in_reach = std::hypot(p[0], p[1]) <= reach;
    bool in_limits = true;
    for (std::size_t i = 0; i < s.outputs.size() && i < 2; ++i)
      in_limits = in_limits && p[i] >= s.outputs[i].min && p[i] <= s.outputs[i].max;
    // The joint limits on the start's elbow branch (q2 >= 0): q2 <= 2 rad
    // excludes the points near the base.
    const auto q = core::planar_inverse_kinematics(p[0], p[1], w.planar);
    for (std::size_t j = 0; j < 2; ++j) {
      if (j < s.joint_min_rad.size()) in_limits = in_limits && q[j] >= s.joint_min_rad[j];
      if (j < s.joint_max_rad.size()) in_limits = in_limits && q[j] <= s.joint_max_rad[j];
    }
    reachable += in_reach ? 1 : 0;
    within += in_limits ? 1 : 0;
    both += in_reach && in_limits ? 1 : 0;
    printed_reachable += std::hypot(printed[0], printed[1]) <= reach ? 1 : 0;
  }
  const double n = steps + 1;
  return json{
      {"samples", steps + 1},
      {"grid", "the control grid t_k = k * " + format(s.period_s) + " s over [0, " + format(s.duration_s) + "] s"},
      {"reach_m", reach},
      {"reachable", reachable / n},
      {"within_task_limits", within / n},
      {"reachable_and_within_limits", both / n},
      {"joint_limit_note",
       "within_task_limits also asks the joint limits (q2 <= 2 rad) on the elbow branch q2 >= 0 that the "
       "start takes"},
      {"as_printed_base_at_origin_reachable", printed_reachable / n}};
}

namespace {

// A planar base's experiment (IV.A.1 or IV.A.2).
// What every experiment of a configuration shares: the world, skill and
// hold as configured, the metrics' spec from the skill (its space, wrapped
// outputs, limits and torque saturation), and the description's base,
// source and warnings.
Experiment configured_experiment(const setup::SystemConfig& config) {
  Experiment e;
  e.world = config.world;
  e.spec = config.skill;
  e.hold_damping_nms = config.run.hold_damping_nms;
  e.name = e.spec.name;
  const core::SkillSpec& s = e.spec;
  MetricsSpec& m = e.metrics;
  m.task_space = s.space == core::TrackingSpace::kTask;
  for (const auto& o : s.outputs) m.wrap_angle.push_back(o.wrap_angle);
  m.horizon = s.horizon;
  m.period_s = s.period_s;
  m.torque_limit_nm = torque_saturation(s);
  m.limits = limits_of(s);
  e.description = {{"base", config.skill_base}, {"config", config.source}};
  if (!config.warnings.empty()) e.description["config_warnings"] = config.warnings;
  return e;
}

Experiment planar_experiment(const setup::SystemConfig& config) {
  const Family family = family_of(config.skill_base);
  const core::SkillSpec base = setup::builtin_config(config.skill_base).skill;
  Experiment e = configured_experiment(config);
  const core::SkillSpec& s = e.spec;
  MetricsSpec& m = e.metrics;
  if (family == Family::kJoint) {
    e.reference = sampled(core::planar_joint_reference, base.duration_s);
    m.regions = {{"static", 0.0, 2.0, false},
                 {"middle", 2.0, 4.0, false},
                 {"low", 4.0, 8.0, true},
                 {"low_steady", 5.0, 8.0, true}};
    m.free_swing_end_s = kStaticRegionEnd;
    m.low_variance_start_s = kLowVarianceStart;
    e.description.update(json{
        {"paper_section", "IV.A.1"},
        {"reference", kReferenceNote},
        {"angle_error", angle_error_note(s)},
        {"error_target",
         "rmse_rad / max_err_rad: the demonstrated reference (planar_joint_reference); "
         "rmse_to_gp_mean_rad: the GP posterior mean"},
        {"regions", regions_json(m.regions)},
        {"free_swing",
         "free_swing_max_abs_tau: max |tau| over steps whose horizon does not reach t = 2 s (t_k + N dt < 2 s)"},
        {"gp_noise_std", json{{"[0,2) s", 1e3}, {"[2,4) s", 0.75}, {"[4,8] s", 0.05}}},
        {"start", start_note(config, base, "at rest at the reference's start")},
    });
    if (!m.limits.empty()) e.description["limits"] = limits_json(m.limits);
  } else {
    const core::PlanarTaskPlacement placement = config.placement;
    e.reference = sampled([placement](double t) { return core::placed_task_reference(t, placement); }, base.duration_s);
    const double noise_std = std::sqrt(s.outputs[0].training.noise_variances.front());
    e.description.update(json{
        {"paper_section", "IV.A.2"},
        {"reference", kReferenceNote},
        {"placement",
         "the printed path and its y/z limits (y <= 1.6 m, z >= 0.8 m) scaled by placement.scale about the arm's "
         "base, which sits at (base_y_m, base_z_m) in the printed coordinates ([skill.placement]); this run's "
         "limits are under limits"},
        {"scale", placement.scale},
        {"base_in_printed_coordinates_m", {placement.base_y_m, placement.base_z_m}},
        {"error_target",
         "rmse_pos_m / rmse_vel_mps: the demonstrated (scaled) reference path and its rate; "
         "*_to_gp_mean: the GP posterior mean and the derivative GP's mean"},
        {"limits", limits_json(m.limits)},
        {"limit_sampling", "max_violation on the 100 Hz samples; max_violation_1khz at every integrator substep"},
        {"gp_noise_std_m", noise_std},
        {"gp_noise_note", "0.05 as printed, scaled with the path"},
        {"start", start_note(config, base, "at rest at the path's start clamped into the limits, elbow branch q2 > 0")},
        {"reachability", planar_task_reachability(e.world, s, placement)},
    });
  }
  e.description["controller"] = controller_description(e.world, s);
  e.description["simulator"] = simulator_description(config, s);
  return e;
}

// What every experiment of a skill of one's own shares: the configured
// experiment (no regions: the whole run is measured), its limits, angle
// error and start described.
Experiment own_skill_experiment(const setup::SystemConfig& config) {
  Experiment e = configured_experiment(config);
  const core::SkillSpec& s = e.spec;
  const MetricsSpec& m = e.metrics;
  e.description["limits"] = limits_json(m.limits);
  e.description["angle_error"] = angle_error_note(s);
  e.description["start"] = config.warnings.empty()
                               ? "the skill's start (controller.start_q_rad, start_qd_radps)"
                               : "the skill's start (controller.start_q_rad, start_qd_radps); see config_warnings";
  e.description["controller"] = controller_description(e.world, s);
  e.description["simulator"] = simulator_description(config, s);
  return e;
}

// Linear interpolation of samples at time t, held outside their times.
double interpolated(const std::vector<double>& times_s, const std::vector<double>& values, double t_s) {
  if (t_s <= times_s.front()) return values.front();
  if (t_s >= times_s.back()) return values.back();
  const auto hi = static_cast<std::size_t>(std::upper_bound(times_s.begin(), times_s.end(), t_s) - times_s.begin());
  const double w = (t_s - times_s[hi - 1]) / (times_s[hi] - times_s[hi - 1]);
  return (1.0 - w) * values[hi - 1] + w * values[hi];
}

// The half-width of the central difference of a reference's rate, s: a
// tenth of the demonstrations' 50 Hz grid, within one sample interval.
constexpr double kRateStepS = 1e-3;

// base = "demonstrations": the reference is the demonstrations' mean per
// output, the GP's training targets (linear between the samples, held
// outside them), its rate by central differences of that line.
Experiment demonstrations_experiment(const setup::SystemConfig& config) {
  Experiment e = own_skill_experiment(config);
  const core::SkillSpec& s = e.spec;
  std::vector<core::GpTrainingData> training;
  json spread = json::object();
  for (const auto& o : s.outputs) {
    if (o.training.times_s.empty())
      throw std::invalid_argument(config.source + ": output " + o.name + " has no training data");
    training.push_back(o.training);
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (double v : o.training.noise_variances) {
      lo = std::min(lo, std::sqrt(v));
      hi = std::max(hi, std::sqrt(v));
    }
    spread[o.name] = {{"min", lo}, {"max", hi}};
  }
  e.reference = [training](double t, Eigen::Ref<Eigen::VectorXd> y, Eigen::Ref<Eigen::VectorXd> yd) {
    for (std::size_t i = 0; i < training.size(); ++i) {
      const core::GpTrainingData& d = training[i];
      const auto index = static_cast<Eigen::Index>(i);
      y(index) = interpolated(d.times_s, d.targets, t);
      yd(index) =
          (interpolated(d.times_s, d.targets, t + kRateStepS) - interpolated(d.times_s, d.targets, t - kRateStepS)) /
          (2.0 * kRateStepS);
    }
  };
  const setup::DemonstrationsConfig& d = config.demonstrations;
  const bool task = e.metrics.task_space;
  const std::string unit = task ? "m" : "rad";
  e.description.update(json{
      {"reference",
       "the demonstrations' mean per output: the skill's GP training targets (core::demonstration_skill), linear "
       "between its samples and held outside them; the rate by central differences (+-1 ms) of that line"},
      {"error_target", task ? "rmse_pos_m / rmse_vel_mps: the demonstrations' mean and its rate; *_to_gp_mean: the "
                              "GP posterior mean and the derivative GP's mean"
                            : "rmse_rad / max_err_rad: the demonstrations' mean; rmse_to_gp_mean_rad: the GP "
                              "posterior mean"},
      {"demonstrations",
       {{"file", d.resolved_file},
        {"space", task ? "task" : "joint"},
        {"coordinates", d.coordinates},
        {"alignment", std::string(core::to_string(d.alignment))},
        {"position_unit", d.position_unit}}},
      {"demonstration_std_" + unit, spread},
      {"demonstration_std_note",
       "the GP noise std per training sample: the demonstrations' std about their mean, never below the noise "
       "floor; min and max over the samples"},
  });
  return e;
}

// base = "joint-waypoints": the reference is the waypoint path
// (core::waypoint_path) and its rate by central differences.
Experiment waypoint_experiment(const setup::SystemConfig& config) {
  Experiment e = own_skill_experiment(config);
  const core::JointWaypoints waypoints = config.waypoints;
  e.reference = [waypoints](double t, Eigen::Ref<Eigen::VectorXd> y, Eigen::Ref<Eigen::VectorXd> yd) {
    const std::vector<double> p = core::waypoint_path(waypoints, t);
    const std::vector<double> a = core::waypoint_path(waypoints, t - kRateStepS);
    const std::vector<double> b = core::waypoint_path(waypoints, t + kRateStepS);
    for (std::size_t j = 0; j < p.size(); ++j) {
      const auto index = static_cast<Eigen::Index>(j);
      y(index) = p[j];
      yd(index) = (b[j] - a[j]) / (2.0 * kRateStepS);
    }
  };
  e.description.update(json{
      {"reference",
       "the waypoint path (core::waypoint_path of [skill.waypoints]); the rate by central differences (+-1 ms)"},
      {"error_target", "rmse_rad / max_err_rad: the waypoint path; rmse_to_gp_mean_rad: the GP posterior mean"},
      {"waypoints",
       {{"time_s", waypoints.times_s}, {"q_rad", waypoints.q_rad}, {"noise_std_rad", waypoints.noise_std_rad}}},
  });
  return e;
}

}  // namespace

Experiment experiment_from_config(const setup::SystemConfig& config) {
  if (config.skill_base == setup::kDemonstrationsBase) return demonstrations_experiment(config);
  if (config.skill_base == setup::kJointWaypointsBase) return waypoint_experiment(config);
  if (setup::find_builtin_skill(config.skill_base) == nullptr)
    throw std::invalid_argument(
        config.source + ": [skill] base = \"" + config.skill_base +
        "\" does not run in process with the simulated arm here (in process: " + setup::quoted_builtin_names() +
        ", \"" + setup::kDemonstrationsBase + "\", \"" + setup::kJointWaypointsBase + "\"" +
        (config.skill_base == setup::kLasaWamBase ? "; run it with gpmpc-experiment lasa --config)" : ")"));
  return planar_experiment(config);
}

const std::vector<std::string>& reported_planar_experiments() {
  static const std::vector<std::string> names = {"planar-joint", "planar-task"};
  return names;
}

const std::vector<std::string>& reported_lasa_shapes() {
  static const std::vector<std::string> shapes = {"GShape", "Angle", "Trapezoid", "PShape"};
  return shapes;
}

std::vector<std::string> reported_experiments() {
  std::vector<std::string> names = reported_planar_experiments();
  for (const std::string& shape : reported_lasa_shapes()) names.push_back(shape);
  return names;
}

std::string lasa_shape_config_text(const std::string& shape) {
  return "config_version = 1\n"
         "\n"
         "[skill]\n"
         "base = \"lasa-wam4\"\n"
         "\n"
         "[demonstrations]\n"
         "lasa_shape = \"" +
         shape +
         "\"\n"
         "alignment = \"normalised\"\n"
         "lasa_run = \"torque-cost\"\n"
         "observer = true\n";
}

Experiment planar_joint_experiment(bool disturbance_observer) {
  return paper_experiment("planar-joint", disturbance_observer);
}

Experiment planar_task_experiment(double velocity_weight, bool disturbance_observer) {
  setup::SystemConfig config = setup::builtin_config(velocity_weight > 1.0 ? "planar-task-vel100" : "planar-task");
  config.skill.velocity_weight = velocity_weight;
  config.skill.disturbance_observer = disturbance_observer;
  return experiment_from_config(config);
}

Experiment paper_experiment(const std::string& name, bool disturbance_observer) {
  const std::vector<std::string> names = paper_experiment_names();
  if (std::find(names.begin(), names.end(), name) == names.end())
    throw std::invalid_argument("unknown experiment '" + name + "' (known: " + setup::quoted_builtin_names() + ")");
  setup::SystemConfig config = setup::builtin_config(name);
  config.skill.disturbance_observer = disturbance_observer;
  return experiment_from_config(config);
}

// The paper's planar experiments are the built-in skills.
std::vector<std::string> paper_experiment_names() { return setup::builtin_config_names(); }

}  // namespace gpmpc::experiment
