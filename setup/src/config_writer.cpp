// Writing a configuration: the effective SystemConfig as TOML text in the
// file schema, which reads back as the same configuration.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "toml_text.hpp"

namespace gpmpc::setup {

// Shortest text that reads back as the same double; TOML's inf and nan.
std::string format_double(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buffer[40];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, v);
    if (std::strtod(buffer, nullptr) == v) break;
  }
  std::string text = buffer;
  // A TOML float needs a '.' or an exponent, else it reads as an integer.
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

namespace {

// TOML forbids the control characters but tab, and DEL, raw in a string
// and in a comment.
bool must_escape(char c) {
  const auto u = static_cast<unsigned char>(c);
  return (u < 0x20 && c != '\t') || u == 0x7f;
}

std::string unicode_escape(char c) {
  char buffer[8];
  std::snprintf(buffer, sizeof buffer, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
  return buffer;
}

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (must_escape(c)) {
      out += unicode_escape(c);
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// Text for a comment (a file name, an output's name): what TOML forbids
// there is shown as its escape, so the comment stays on its line.
std::string comment_text(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\n')
      out += "\\n";
    else if (must_escape(c))
      out += unicode_escape(c);
    else
      out += c;
  }
  return out;
}

std::string format_array(const std::vector<double>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + format_double(v[i]);
  return out + "]";
}

}  // namespace

std::string to_toml(const SystemConfig& config) {
  const core::SkillSpec& s = config.skill;
  const core::World& w = config.world;
  std::ostringstream out;
  auto line = [&](const char* key, const std::string& value, const char* comment = nullptr) {
    out << key << " = " << value;
    if (comment) out << "  # " << comment_text(comment);
    out << "\n";
  };
  auto number = [&](const char* key, double v, const char* comment = nullptr) { line(key, format_double(v), comment); };
  auto boolean = [](bool b) { return std::string(b ? "true" : "false"); };

  out << "# Effective configuration (source: " << comment_text(config.source) << ")\n";
  for (const std::string& w : config.warnings) out << "# warning: " << comment_text(w) << "\n";
  line("config_version", std::to_string(kConfigVersion));

  out << "\n[skill]\n";
  line("base", quote(config.skill_base), "built-in skill: arm, outputs and their training data");
  const ArmConfig& a = config.arm;
  if (!a.arm.empty()) {
    if (a.resolved_file.empty()) {
      line("arm", quote(a.arm));
    } else {
      const std::string joints = w.chain.name + ", " + std::to_string(w.chain.num_joints()) + " joints";
      // Absolute, so that the text reads back the same file from any folder.
      line("arm", quote(std::filesystem::absolute(a.resolved_file).lexically_normal().string()), joints.c_str());
      if (!a.tool_link.empty()) line("tool_link", quote(a.tool_link));
      if (!a.tool_offset_m.empty()) line("tool_offset_m", format_array(a.tool_offset_m), "m, in tool_link's frame");
    }
  }
  line("name", quote(s.name));
  line("horizon", std::to_string(s.horizon), "N, steps");
  number("period_s", s.period_s);
  number("duration_s", s.duration_s);
  line("covariance", quote(core::to_string(s.covariance)));

  if (is_planar_task_base(config.skill_base)) {
    const core::PlanarTaskPlacement& p = config.placement;
    out << "\n[skill.placement]  # the printed path and its limits, placed about the arm's base\n";
    number("scale", p.scale);
    number("base_y_m", p.base_y_m, "the base in the printed coordinates, m");
    number("base_z_m", p.base_z_m);
  }

  if (config.skill_base == kJointWaypointsBase) {
    const core::JointWaypoints& p = config.waypoints;
    out << "\n[skill.waypoints]  # the joint path, blended between waypoints\n";
    line("time_s", format_array(p.times_s));
    std::string rows = "[";
    for (std::size_t k = 0; k < p.q_rad.size(); ++k) rows += (k ? ", " : "") + format_array(p.q_rad[k]);
    line("q_rad", rows + "]", "one pose per waypoint, rad");
    line("noise_std_rad", format_array(p.noise_std_rad), "GP noise std per waypoint, rad");
    number("sample_period_s", p.sample_period_s);
  }

  if (!s.outputs.empty()) {
    // One value where every output has the same, else one per output.
    std::string names;
    for (const auto& o : s.outputs) names += (names.empty() ? "" : ", ") + o.name;
    const std::string per_output = "per output: " + names;
    auto gp_number = [&](const char* key, double core::GpSettings::*field, const char* comment) {
      std::vector<double> v;
      for (const auto& o : s.outputs) v.push_back(o.gp.*field);
      if (std::all_of(v.begin(), v.end(), [&](double x) { return x == v.front(); }))
        number(key, v.front(), comment);
      else
        line(key, format_array(v), per_output.c_str());
    };
    out << "\n[skill.gp]  # one value for every output, or an array per output\n";
    gp_number("sigma_f", &core::GpSettings::sigma_f, "unit of the variable");
    gp_number("length_scale_s", &core::GpSettings::length_scale_s, nullptr);
    gp_number("prior_mean", &core::GpSettings::prior_mean, nullptr);
    std::vector<std::string> extrapolation;
    for (const auto& o : s.outputs) extrapolation.push_back(quote(core::to_string(o.gp.extrapolation)));
    const auto same = [&](const std::string& e) { return e == extrapolation.front(); };
    if (std::all_of(extrapolation.begin(), extrapolation.end(), same)) {
      line("extrapolation", extrapolation.front());
    } else {
      std::string array = "[";
      for (std::size_t i = 0; i < extrapolation.size(); ++i) array += (i ? ", " : "") + extrapolation[i];
      line("extrapolation", array + "]", per_output.c_str());
    }
    if (!config.gp_fits.empty()) {
      // The fitted values are written above: the text runs what was fitted.
      line("fit", "false", "sigma_f and length_scale_s above were fitted to the data at load");
      for (const GpFitRecord& f : config.gp_fits) {
        std::ostringstream comment;
        comment.precision(10);
        comment << "fitted " << f.output << ": sigma_f " << f.initial_sigma_f << " -> " << f.sigma_f
                << ", length_scale_s " << f.initial_length_scale_s << " -> " << f.length_scale_s << ", log likelihood "
                << f.initial_log_likelihood << " -> " << f.log_likelihood << ", " << f.iterations << " iterations"
                << (f.converged ? "" : ", not converged") << (f.at_bound ? ", at a bound" : "");
        out << "# " << comment_text(comment.str()) << "\n";
      }
    }

    out << "\n[skill.outputs]  # one entry per output:";
    for (const auto& o : s.outputs) out << " " << comment_text(o.name);
    out << "\n";
    std::string wrap = "[", min, max;
    std::vector<double> mins, maxs;
    for (std::size_t i = 0; i < s.outputs.size(); ++i) {
      wrap += (i ? ", " : "") + boolean(s.outputs[i].wrap_angle);
      mins.push_back(s.outputs[i].min);
      maxs.push_back(s.outputs[i].max);
    }
    line("wrap_angle", wrap + "]");
    line("min", format_array(mins), "rad or m");
    line("max", format_array(maxs), "rad or m");
  }

  out << "\n[skill.weights]\n";
  number("position", s.position_weight);
  number("velocity", s.velocity_weight);
  number("velocity_outside_limits", s.velocity_weight_outside_limits);
  line("torque", format_array(s.torque_weight), "diag R_tau, 1/(N m)^2");
  number("joint_velocity_damping", s.joint_velocity_damping);
  number("acceleration_regularisation", s.acceleration_regularisation);
  number("slack_linear", s.slack_linear_weight);
  number("slack_quadratic", s.slack_quadratic_weight);
  if (!s.torque_rate_weight.empty()) line("torque_rate", format_array(s.torque_rate_weight), "diag R_delta, 1/(N m)^2");

  out << "\n[skill.limits]\n";
  line("torque_min_nm", format_array(s.torque_min_nm));
  line("torque_max_nm", format_array(s.torque_max_nm));
  line("beyond_actuator_limits", boolean(config.beyond_actuator_limits));
  if (!s.torque_rate_limit_nmps.empty()) line("torque_rate_nmps", format_array(s.torque_rate_limit_nmps));
  if (!s.joint_min_rad.empty()) line("joint_min_rad", format_array(s.joint_min_rad));
  if (!s.joint_max_rad.empty()) line("joint_max_rad", format_array(s.joint_max_rad));

  out << "\n[skill.start]\n";
  line("q_rad", format_array(s.q0_rad));
  if (!s.qd0_radps.empty()) line("qd_radps", format_array(s.qd0_radps));

  out << "\n[skill.model_error]\n";
  number("relative_error", w.model_error.relative_error);
  line("pattern", quote(core::to_string(w.model_error.pattern)));
  line("seed", std::to_string(w.model_error.seed), "the random pattern's draw");

  out << "\n[skill.observer]\n";
  line("enabled", boolean(s.disturbance_observer));
  number("gain", s.disturbance_gain);

  out << "\n[skill.adaptive]\n";
  const core::ParameterEstimatorSettings& estimator = s.adaptive;
  line("enabled", boolean(s.adaptive_model));
  number("forgetting", estimator.forgetting);
  number("torque_noise_nm", estimator.torque_noise_nm);
  number("prior_relative", estimator.prior_relative);
  line("estimate_rotor", boolean(estimator.estimate_rotor));
  line("estimate_friction", boolean(estimator.estimate_friction));
  number("min_speed_radps", estimator.min_speed_radps);
  number("max_step_fraction", estimator.max_step_fraction);
  number("min_mass_fraction", estimator.min_mass_fraction);
  number("fallback_residual_ratio", estimator.fallback_residual_ratio);
  line("fallback_window_updates", std::to_string(estimator.fallback_window_updates));
  line("warm_up_updates", std::to_string(estimator.warm_up_updates));

  out << "\n[skill.qp]\n";
  line("max_iterations", std::to_string(s.qp.max_iterations));
  number("time_budget_s", s.qp.time_budget_s);
  number("primal_tolerance", s.qp.primal_tolerance);
  number("dual_tolerance", s.qp.dual_tolerance);
  number("dependency_tolerance", s.qp.dependency_tolerance);
  line("compute_kkt_residuals", boolean(s.qp.compute_kkt_residuals));

  out << "\n[skill.sim]\n";
  number("step_s", w.sim_step_s);
  if (!w.viscous_friction_nms.empty()) line("viscous_friction_nms", format_array(w.viscous_friction_nms));

  if (config.skill_base == kDemonstrationsBase) {
    const DemonstrationsConfig& d = config.demonstrations;
    const core::DemonstrationSkillSettings& ds = d.settings;
    auto vector3 = [](const core::Vector3& v) { return format_array({v(0), v(1), v(2)}); };
    out << "\n[demonstrations]  # the skill's training data (" << kDemonstrationsBase << ")\n";
    if (!d.lasa_shape.empty())
      line("lasa_shape", quote(d.lasa_shape), d.resolved_file.c_str());
    else
      line("file", quote(std::filesystem::absolute(d.resolved_file).lexically_normal().string()));
    line("alignment", quote(core::to_string(d.alignment)));
    line("space", quote(core::to_string(ds.space)));
    if (!d.position_unit.empty())
      line("position_unit", quote(d.position_unit));
    else
      number("scale_m_per_unit", ds.task_scale_m_per_unit);
    line("noise_floor", format_array(core::demonstration_noise_floors(w, ds)),
         ds.space == core::DemonstrationSpace::kJoint ? "std per output, rad" : "std per output, m");
    if (ds.space == core::DemonstrationSpace::kTask && d.coordinates == 2) {
      line("plane_origin_m", vector3(ds.plane_origin_m));
      line("plane_axis_x", vector3(ds.plane_axis_x), "world direction of the demonstrations' first coordinate");
      line("plane_axis_y", vector3(ds.plane_axis_y), "world direction of the second");
      if (s.task_rows.size() == 3) number("normal_std_m", ds.normal_std_m);
    }
    if (ds.space == core::DemonstrationSpace::kTask && d.coordinates == 3) line("origin_m", vector3(ds.origin_m));
  }

  if (config.from_demonstrations) {
    const DemonstrationsConfig& d = config.demonstrations;
    out << "\n[demonstrations]  # the skill's training data (" << kLasaWamBase << ")\n";
    if (!d.lasa_shape.empty())
      line("lasa_shape", quote(d.lasa_shape), d.resolved_file.c_str());
    else
      line("file", quote(d.resolved_file));
    line("alignment", quote(core::to_string(d.alignment)));
    line("lasa_run", quote(core::to_string(d.lasa_run)));
    line("observer", boolean(d.disturbance_observer));
  }

  const RunConfig& r = config.run;
  out << "\n[run]\n";
  line("lcm_url", quote(r.lcm_url));
  line("state_channel", quote(r.state_channel));
  line("command_channel", quote(r.command_channel));
  line("status_channel", quote(r.status_channel));
  number("command_timeout_s", r.command_timeout_s);
  number("state_timeout_periods", r.state_timeout_periods);
  number("hold_damping_nms", r.hold_damping_nms);
  number("max_abs_position_rad", r.max_abs_position_rad);
  number("max_abs_velocity_radps", r.max_abs_velocity_radps);
  number("max_time_jump_s", r.max_time_jump_s);
  if (std::find(r.continuous_joints.begin(), r.continuous_joints.end(), true) != r.continuous_joints.end()) {
    std::string list;
    for (const bool c : r.continuous_joints) list += (list.empty() ? "" : ", ") + boolean(c);
    line("continuous_joints", "[" + list + "]");
  }
  if (!r.resolved_key_file.empty()) line("key_file", quote(r.resolved_key_file));  // where, never what
  return out.str();
}

}  // namespace gpmpc::setup
