#include "gpmpc/experiment/lasa_experiment.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_from_demonstrations.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"
#include "gpmpc/experiment/lasa_closed_loop.hpp"
#include "gpmpc/experiment/lcm_log_records.hpp"
#include "gpmpc/experiment/python_scripts.hpp"

namespace gpmpc::experiment::lasa {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// The paper's Table I (mean joint torque, N·m).
struct PaperRow {
  const char* shape;
  double zero, torque, velocity10;
};
constexpr PaperRow kPaperTable[] = {
    {"GShape", 3.77, 3.18, 3.33}, {"Angle", 4.16, 3.35, 3.53}, {"Trapezoid", 3.91, 3.38, 3.50}};
const char* const kPaperShapes[] = {"GShape", "Angle", "Trapezoid", "PShape"};

constexpr double kGoalToleranceM = 1e-3;

std::string run_key(core::LasaRun run, bool observer) {
  return std::string(core::to_string(run)) + (observer ? "" : "-no-observer");
}

json metrics_json(const LasaRunMetrics& m) {
  return json{
      {"goal_error_m", m.goal_error_m},
      {"goal_error_plane_m", m.goal_error_plane_m},
      {"goal_normal_offset_m", m.goal_normal_offset_m},
      {"goal_normal_offset_skill_end_m", m.goal_normal_offset_skill_end_m},
      {"max_err_over_std", m.max_err_over_std},
      {"max_err_over_std_time_s", m.max_err_over_std_time_s},
      {"max_err_over_std_axis", m.max_err_over_std_axis},
      {"rmse_m", m.rmse_m},
      {"rmse_velocity_mps", m.rmse_velocity_mps},
      {"velocity_correlation", m.velocity_correlation},
      {"limit_active_steps", m.limit_active_steps},
      {"velocity_raised_steps", m.velocity_raised_steps},
      {"mean_abs_tau", m.mean_abs_tau_nm},
      {"mean_abs_tau_joint", m.mean_abs_tau_joint_nm},
      {"max_violation", m.max_violation},
      {"max_joint_violation_rad", m.max_joint_violation_rad},
      {"max_task_violation_m", m.max_task_violation_m},
      {"steps", m.steps},
      {"relaxed_steps", m.relaxed_steps},
      {"fallback_steps", m.fallback_steps},
      {"non_optimal_steps", m.non_optimal_steps},
      {"torque_clipped_steps", m.torque_clipped_steps},
      {"torque_change_per_step_nm", {{"peak", m.torque_change_peak_nm}, {"rms", m.torque_change_rms_nm}}},
      {"step_us", {{"p50", m.step_us_p50}, {"p90", m.step_us_p90}, {"p99", m.step_us_p99}, {"max", m.step_us_max}}},
      {"step_cpu_us", {{"p50", m.step_cpu_us_p50}, {"p99", m.step_cpu_us_p99}, {"max", m.step_cpu_us_max}}}};
}

void write_trace(const fs::path& file, const std::vector<LasaTraceRow>& trace) {
  std::ofstream out(file);
  out << "t_s,q1,q2,q3,q4,tau1,tau2,tau3,tau4,x,y,z,mean_x,mean_y,mean_z,std_x,std_y,std_z,"
         "gp_mean_x,gp_mean_y,gp_mean_z,gp_std_x,gp_std_y,gp_std_z,step_us,relaxed,fallback\n";
  out << std::setprecision(10);
  for (const auto& r : trace) {
    out << r.t_s;
    for (double v : r.q) out << ',' << v;
    for (double v : r.tau) out << ',' << v;
    for (const auto* a : {&r.tool, &r.exemplar_mean, &r.exemplar_std, &r.gp_mean, &r.gp_std})
      for (double v : *a) out << ',' << v;
    out << ',' << r.step_us << ',' << int(r.relaxed) << ',' << int(r.fallback) << '\n';
  }
}

// The aligned demonstrations in world coordinates (the run's output folder,
// never the project: the dataset's terms forbid redistributing it).
void write_demonstrations(const fs::path& file, const core::DemonstrationStatistics& s,
                          const core::LasaWorkspaceMapping& mapping) {
  std::ofstream out(file);
  out << "demo,time_s,x,y,z\n" << std::setprecision(10);
  for (std::size_t d = 0; d < s.aligned_demos.size(); ++d)
    for (std::size_t k = 0; k < s.times_s.size(); ++k) {
      const Eigen::Vector3d p = mapping.to_world(s.aligned_demos[d][0][k], s.aligned_demos[d][1][k]);
      out << d << ',' << s.times_s[k] << ',' << p(0) << ',' << p(1) << ',' << p(2) << '\n';
    }
}

struct ShapeResult {
  std::string shape;
  bool ok = false;
  std::string error;
  json summary;
  std::map<std::string, LasaRunMetrics> runs;
  core::VarianceReport variance;
  core::Reachability reach;
};

// A number of a summary; null (how JSON writes NaN) or absent is NaN.
double number(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : std::nan("");
}
// An array of numbers into out, entry by entry as number() reads one;
// left as it is when absent.
template <std::size_t N>
void numbers(const json& j, const char* key, std::array<double, N>& out) {
  const auto it = j.find(key);
  if (it == j.end()) return;
  for (std::size_t i = 0; i < N; ++i)
    out[i] = i < it->size() && (*it)[i].is_number() ? (*it)[i].get<double>() : std::nan("");
}
int count(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<int>() : 0;
}

// metrics_json read back: the batch table is made from summaries alone, so
// that one made from a sweep's runs is the serial runner's.
LasaRunMetrics metrics_from_json(const json& j) {
  LasaRunMetrics m;
  m.goal_error_m = number(j, "goal_error_m");
  m.goal_error_plane_m = number(j, "goal_error_plane_m");
  m.goal_normal_offset_m = number(j, "goal_normal_offset_m");
  m.goal_normal_offset_skill_end_m = number(j, "goal_normal_offset_skill_end_m");
  m.max_err_over_std = number(j, "max_err_over_std");
  m.max_err_over_std_time_s = number(j, "max_err_over_std_time_s");
  numbers(j, "max_err_over_std_axis", m.max_err_over_std_axis);
  m.rmse_m = number(j, "rmse_m");
  m.rmse_velocity_mps = number(j, "rmse_velocity_mps");
  m.velocity_correlation = number(j, "velocity_correlation");
  m.limit_active_steps = count(j, "limit_active_steps");
  m.velocity_raised_steps = count(j, "velocity_raised_steps");
  m.mean_abs_tau_nm = number(j, "mean_abs_tau");
  numbers(j, "mean_abs_tau_joint", m.mean_abs_tau_joint_nm);
  m.max_violation = number(j, "max_violation");
  m.max_joint_violation_rad = number(j, "max_joint_violation_rad");
  m.max_task_violation_m = number(j, "max_task_violation_m");
  m.steps = count(j, "steps");
  m.relaxed_steps = count(j, "relaxed_steps");
  m.fallback_steps = count(j, "fallback_steps");
  m.non_optimal_steps = count(j, "non_optimal_steps");
  m.torque_clipped_steps = count(j, "torque_clipped_steps");
  const json none = json::object();
  const json& change = j.contains("torque_change_per_step_nm") ? j["torque_change_per_step_nm"] : none;
  m.torque_change_peak_nm = number(change, "peak");
  m.torque_change_rms_nm = number(change, "rms");
  const json& wall = j.contains("step_us") ? j["step_us"] : none;
  m.step_us_p50 = number(wall, "p50");
  m.step_us_p90 = number(wall, "p90");
  m.step_us_p99 = number(wall, "p99");
  m.step_us_max = number(wall, "max");
  const json& cpu = j.contains("step_cpu_us") ? j["step_cpu_us"] : none;
  m.step_cpu_us_p50 = number(cpu, "p50");
  m.step_cpu_us_p99 = number(cpu, "p99");
  m.step_cpu_us_max = number(cpu, "max");
  return m;
}

// A shape's summary (run_shape's, or merged from a sweep's runs) as the
// batch table and the claims read it.
ShapeResult shape_result_from_json(const json& s) {
  ShapeResult r;
  r.shape = s.value("shape", std::string());
  r.ok = !s.contains("error");
  r.error = s.value("error", std::string());
  r.summary = s;
  if (!r.ok) return r;
  if (s.contains("runs"))
    for (const auto& [key, m] : s["runs"].items()) r.runs[key] = metrics_from_json(m);
  if (s.contains("variance_mm2")) {
    r.variance.as_recorded = number(s["variance_mm2"], "as_recorded");
    r.variance.normalised = number(s["variance_mm2"], "normalised");
    r.variance.dtw = number(s["variance_mm2"], "dtw");
  }
  if (s.contains("reachability")) {
    const json& reach = s["reachability"];
    r.reach.reachable = reach.value("reachable", false);
    r.reach.reason = reach.value("reason", std::string());
  }
  return r;
}

// What every summary of a shape says about its demonstrations, before the
// runs: the statistics, the variance the time axis removes, the mapping,
// its reachability and the constrained runs' limit.
json shape_description(const std::string& shape, const core::DemonstrationSet& set,
                       const core::DemonstrationStatisticsOptions& so, const core::DemonstrationStatistics& stats,
                       const core::LasaWorkspaceMapping& mapping, double joint_velocity_damping) {
  const core::VarianceReport variance = core::variance_report(set, so);
  const core::Reachability reach = core::lasa_reachability(stats, mapping);
  const core::LasaTaskLimit limit = core::lasa_task_limit(stats, mapping);
  double shortest = 1e9, longest = 0.0;
  for (const auto& d : set.demos) {
    shortest = std::min(shortest, d.times_s.back() - d.times_s.front());
    longest = std::max(longest, d.times_s.back() - d.times_s.front());
  }
  json s;
  s["shape"] = shape;
  s["demos"] = set.demos.size();
  s["demo_duration_s"] = {{"min", shortest}, {"max", longest}, {"common", stats.duration_s}};
  s["alignment"] = core::to_string(so.alignment);
  s["variance_mm2"] = {{"as_recorded", variance.as_recorded},
                       {"normalised", variance.normalised},
                       {"dtw", variance.dtw},
                       {"normalised_removed_fraction", variance.normalised_removed_fraction()},
                       {"dtw_removed_fraction", variance.dtw_removed_fraction()}};
  s["mapping"] = {{"scale_m_per_unit", mapping.scale_m_per_unit},
                  {"origin_m", {mapping.origin_m(0), mapping.origin_m(1), mapping.origin_m(2)}},
                  {"axis_x", {mapping.axis_x(0), mapping.axis_x(1), mapping.axis_x(2)}},
                  {"axis_y", {mapping.axis_y(0), mapping.axis_y(1), mapping.axis_y(2)}}};
  s["reachability"] = {{"reachable", reach.reachable},
                       {"reason", reach.reason},
                       {"max_ik_error_m", reach.max_ik_error_m},
                       {"min_joint_margin_rad", reach.min_joint_margin_rad},
                       {"min_singular_value", reach.min_singular_value},
                       {"max_distance_from_shoulder_m", reach.max_distance_from_shoulder_m}};
  s["constraint"] = {{"present", limit.present},
                     {"axis", limit.axis == 0 ? "x" : "y"},
                     {"side", limit.upper ? "max" : "min"},
                     {"value_m", limit.value_m},
                     {"cut_fraction", limit.cut_fraction}};
  s["noise_floor_std_m"] = core::kLasaNoiseFloorStdM;
  s["normal_std_m"] = mapping.normal_std_m;
  s["joint_velocity_damping"] = joint_velocity_damping;
  return s;
}

ShapeResult run_shape(const std::string& shape, const LasaExperimentOptions& o, const fs::path& lasa_dir) {
  ShapeResult r;
  r.shape = shape;
  const auto started = std::chrono::steady_clock::now();
  try {
    const core::DemonstrationSet set = setup::read_lasa_mat(lasa_dir / (shape + ".mat"));
    core::DemonstrationStatisticsOptions so;
    so.alignment = o.alignment;
    const core::DemonstrationStatistics stats = core::demonstration_statistics(set, so);
    core::LasaWorkspaceMapping mapping = core::lasa_wam_mapping();
    mapping.normal_std_m = o.normal_std_m;
    const fs::path dir = o.out_dir / shape;
    fs::create_directories(dir);
    write_demonstrations(dir / "demonstrations.csv", stats, mapping);

    json& s = r.summary;
    s = shape_description(shape, set, so, stats, mapping, o.joint_velocity_damping);
    if (o.command_delay_substeps != 0) s["command_delay_substeps"] = o.command_delay_substeps;
    s["plant"] = core::to_string(o.plant);
    for (core::LasaRun run : core::kAllLasaRuns)
      for (bool observer : {true, false}) {
        if (!observer && !o.without_observer) continue;
        core::LasaSetting setting;
        setting.run = run;
        setting.disturbance_observer = observer;
        setting.joint_velocity_damping = o.joint_velocity_damping;
        core::World world = core::lasa_wam_world();
        world.plant = o.plant;
        const core::SkillSpec spec = core::lasa_wam_skill(stats, setting, mapping, world);
        if (!s.contains("q0_rad")) s["q0_rad"] = spec.q0_rad;
        std::vector<LasaTraceRow> trace;
        const LasaRunMetrics m = run_lasa_closed_loop(world, spec, stats, mapping, &trace, core::kDefaultHoldDampingNms,
                                                      o.command_delay_substeps);
        const std::string key = run_key(run, observer);
        write_trace(dir / (key + ".csv"), trace);
        r.runs[key] = m;
        s["runs"][key] = metrics_json(m);
        std::cerr << "  " << std::left << std::setw(34) << (shape + " " + key) << " goal " << std::fixed
                  << std::setprecision(2) << 1e3 * m.goal_error_m << " mm, err/std " << m.max_err_over_std << ", |tau| "
                  << m.mean_abs_tau_nm << " N.m, p99 " << std::setprecision(0) << m.step_us_p99 << " us (cpu "
                  << m.step_cpu_us_p99 << ")" << std::defaultfloat << '\n';
      }
    std::ofstream(dir / "summary.json") << s.dump(2) << '\n';
    if (o.plot && !o.plot_script.empty()) {
      const std::string command = python_command(o.plot_script, {dir.string()});
      if (std::system(command.c_str()) != 0) std::cerr << "  " << shape << ": plotting failed (" << command << ")\n";
    }
    r.ok = true;
  } catch (const std::exception& e) {
    r.error = e.what();
    std::cerr << "  " << shape << ": " << e.what() << '\n';
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::cerr << "  " << shape << " done in " << std::fixed << std::setprecision(1) << seconds << " s"
            << std::defaultfloat << '\n';
  return r;
}

// Which claims a shape fails, with the figure that fails it.
std::vector<std::string> failed_claims(const ShapeResult& r) {
  std::vector<std::string> why;
  std::ostringstream m;
  m << std::setprecision(3);
  if (!r.ok) return {"not run: " + r.error};
  if (!r.reach.reachable) why.push_back("not reachable with margin: " + r.reach.reason);
  for (core::LasaRun run : core::kAllLasaRuns) {
    const auto it = r.runs.find(run_key(run, true));
    if (it == r.runs.end()) continue;
    const LasaRunMetrics& x = it->second;
    if (x.goal_error_m > kGoalToleranceM) {
      std::ostringstream w;
      w << std::setprecision(3) << core::to_string(run) << ": goal error " << 1e3 * x.goal_error_m << " mm > 1 mm";
      w << " (in the plane " << 1e3 * x.goal_error_plane_m << " mm; along the normal " << 1e3 * x.goal_normal_offset_m
        << " mm, " << 1e3 * x.goal_normal_offset_skill_end_m << " mm at the skill's end)";
      why.push_back(w.str());
    }
    if ((run == core::LasaRun::kTorqueCost || run == core::LasaRun::kTorqueCostVelocity10) &&
        x.max_err_over_std > 1.0) {
      std::ostringstream w;
      w << std::setprecision(3) << core::to_string(run) << ": tracking error " << x.max_err_over_std
        << " exemplar std at t = " << x.max_err_over_std_time_s << " s";
      why.push_back(w.str());
    }
  }
  return why;
}

std::string fmt(double v, int precision = 2) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(precision) << v;
  return s.str();
}

void write_table(const fs::path& file, const std::vector<ShapeResult>& results) {
  std::ofstream md(file);
  const auto tau = [](const ShapeResult& r, core::LasaRun run) {
    const auto it = r.runs.find(run_key(run, true));
    return it == r.runs.end() ? std::nan("") : it->second.mean_abs_tau_nm;
  };
  md << "# LASA on the 4-dof WAM\n\n";
  md << "Task-space GP-MPC, N = 45, 100 Hz, 10 % model error, disturbance observer on unless said.\n\n";
  md << "## Table I: mean joint torque [N·m], paper vs measured\n\n";
  md << "| shape | paper R=0 | paper R=0.005 | paper R=0.005, vel ×10 | R=0 | R=0.005 | R=0.005, vel ×10 | constrained "
        "| "
        "trend (cost lowers, vel ×10 raises) |\n|---|---:|---:|---:|---:|---:|---:|---:|---|\n";
  for (const auto& r : results) {
    if (!r.ok) continue;
    const PaperRow* paper = nullptr;
    for (const auto& p : kPaperTable)
      if (r.shape == p.shape) paper = &p;
    const double z = tau(r, core::LasaRun::kZeroTorqueCost), c = tau(r, core::LasaRun::kTorqueCost),
                 v = tau(r, core::LasaRun::kTorqueCostVelocity10), k = tau(r, core::LasaRun::kConstrained);
    md << "| " << r.shape << " | " << (paper ? fmt(paper->zero) : "") << " | " << (paper ? fmt(paper->torque) : "")
       << " | " << (paper ? fmt(paper->velocity10) : "") << " | " << fmt(z, 3) << " | " << fmt(c, 3) << " | "
       << fmt(v, 3) << " | " << fmt(k, 3) << " | " << (c < z ? "lower" : "NOT lower") << ", "
       << (v > c ? "higher" : "NOT higher") << " |\n";
  }
  md << "\n## Per-joint mean |τ| [N·m] (paper shapes)\n\n| shape | setting | J1 | J2 | J3 | J4 | J2 share |\n"
        "|---|---|---:|---:|---:|---:|---:|\n";
  for (const auto& r : results) {
    bool paper_shape = false;
    for (const char* p : kPaperShapes) paper_shape = paper_shape || r.shape == p;
    if (!r.ok || !paper_shape) continue;
    for (core::LasaRun run : core::kAllLasaRuns) {
      const auto it = r.runs.find(run_key(run, true));
      if (it == r.runs.end()) continue;
      const auto& j = it->second.mean_abs_tau_joint_nm;
      md << "| " << r.shape << " | " << core::to_string(run) << " | " << fmt(j[0], 3) << " | " << fmt(j[1], 3) << " | "
         << fmt(j[2], 3) << " | " << fmt(j[3], 3) << " | " << fmt(100.0 * j[1] / (j[0] + j[1] + j[2] + j[3]), 0)
         << " % |\n";
    }
  }
  md << "\n## Goal error [mm] after the skill + 1 s, with / without the disturbance observer\n\n"
        "| shape | R=0 | R=0.005 | vel ×10 | constrained | constrained, vel ×100 |\n|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    if (!r.ok) continue;
    md << "| " << r.shape;
    for (core::LasaRun run : core::kAllLasaRuns) {
      const auto a = r.runs.find(run_key(run, true)), b = r.runs.find(run_key(run, false));
      md << " | " << (a != r.runs.end() ? fmt(1e3 * a->second.goal_error_m, 3) : "-") << " / "
         << (b != r.runs.end() ? fmt(1e3 * b->second.goal_error_m, 3) : "-");
    }
    md << " |\n";
  }
  // A goal miss splits into the plane and the normal: the normal's target is
  // prescribed (kLasaNormalStdM), not demonstrated, so show the split.
  md << "\n## Goal error with the observer [mm]: in the plane / along the normal at the end (at the skill's end)\n\n"
        "| shape | R=0 | R=0.005 | vel ×10 | constrained | constrained, vel ×100 |\n|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    if (!r.ok) continue;
    md << "| " << r.shape;
    for (core::LasaRun run : core::kAllLasaRuns) {
      const auto a = r.runs.find(run_key(run, true));
      if (a == r.runs.end()) {
        md << " | -";
        continue;
      }
      md << " | " << fmt(1e3 * a->second.goal_error_plane_m, 3) << " / " << fmt(1e3 * a->second.goal_normal_offset_m, 3)
         << " (" << fmt(1e3 * a->second.goal_normal_offset_skill_end_m, 3) << ")";
    }
    md << " |\n";
  }
  md << "\n## Tracking: max over time of |error| / exemplar std (plane axes), RMSE [mm], step p99 [µs] wall (thread "
        "CPU)\n\n"
        "| shape | R=0 | R=0.005 | vel ×10 | constrained | constrained, vel ×100 | RMSE R=0.005 | p99 R=0.005 | "
        "relaxed / fallback steps (all runs) |\n|---|---:|---:|---:|---:|---:|---:|---:|---|\n";
  for (const auto& r : results) {
    if (!r.ok) continue;
    md << "| " << r.shape;
    int relaxed = 0, fallback = 0;
    for (const auto& [key, m] : r.runs) relaxed += m.relaxed_steps, fallback += m.fallback_steps;
    for (core::LasaRun run : core::kAllLasaRuns) {
      const auto a = r.runs.find(run_key(run, true));
      md << " | " << (a != r.runs.end() ? fmt(a->second.max_err_over_std) : "-");
    }
    const auto c = r.runs.find(run_key(core::LasaRun::kTorqueCost, true));
    md << " | " << (c != r.runs.end() ? fmt(1e3 * c->second.rmse_m) : "-") << " | "
       << (c != r.runs.end() ? fmt(c->second.step_us_p99, 0) + " (CPU " + fmt(c->second.step_cpu_us_p99, 0) + ")" : "-")
       << " | " << relaxed << " / " << fallback << " |\n";
  }
  md << "\n## Fig. 5: the constrained shape, default weights (red) against the velocity cost ×100 near the limit "
        "(green), observer off / on\n\n"
        "| shape | run | RMSE to the mean [mm] | velocity RMSE [mm/s] | velocity correlation | steps on the limit | "
        "steps with ×100 | max violation [mm] |\n|---|---|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& r : results) {
    if (!r.ok) continue;
    for (core::LasaRun run : {core::LasaRun::kConstrainedDefault, core::LasaRun::kConstrained}) {
      const auto a = r.runs.find(run_key(run, false)), b = r.runs.find(run_key(run, true));
      const auto pair = [&](auto field, double scale, int precision) {
        return (a != r.runs.end() ? fmt(scale * field(a->second), precision) : "-") + " / " +
               (b != r.runs.end() ? fmt(scale * field(b->second), precision) : "-");
      };
      md << "| " << r.shape << " | " << core::to_string(run) << " | "
         << pair([](const LasaRunMetrics& m) { return m.rmse_m; }, 1e3, 2) << " | "
         << pair([](const LasaRunMetrics& m) { return m.rmse_velocity_mps; }, 1e3, 1) << " | "
         << pair([](const LasaRunMetrics& m) { return m.velocity_correlation; }, 1.0, 3) << " | "
         << pair([](const LasaRunMetrics& m) { return static_cast<double>(m.limit_active_steps); }, 1.0, 0) << " | "
         << pair([](const LasaRunMetrics& m) { return static_cast<double>(m.velocity_raised_steps); }, 1.0, 0) << " | "
         << pair([](const LasaRunMetrics& m) { return m.max_task_violation_m; }, 1e3, 3) << " |\n";
    }
  }
  md << "\n## Variance removed by the time axis (relative to the demos as recorded)\n\n"
        "| shape | as recorded [mm²] | normalised [mm²] | removed | DTW [mm²] | removed "
        "|\n|---|---:|---:|---:|---:|---:|\n";
  for (const auto& r : results) {
    if (!r.ok) continue;
    md << "| " << r.shape << " | " << fmt(r.variance.as_recorded, 1) << " | " << fmt(r.variance.normalised, 1) << " | "
       << fmt(100 * r.variance.normalised_removed_fraction(), 1) << " % | " << fmt(r.variance.dtw, 1) << " | "
       << fmt(100 * r.variance.dtw_removed_fraction(), 1) << " % |\n";
  }
  md << "\n## Claims\n\nGoal within 1 mm in every setting; tracking error within one exemplar std in the two "
        "torque-cost settings.\n\n";
  int failing = 0;
  for (const auto& r : results) {
    const auto why = failed_claims(r);
    if (why.empty()) continue;
    ++failing;
    md << "- **" << r.shape << "**: ";
    for (std::size_t i = 0; i < why.size(); ++i) md << (i ? "; " : "") << why[i];
    md << '\n';
  }
  bool missed_along_normal_only = false;
  for (const auto& r : results)
    for (core::LasaRun run : core::kAllLasaRuns) {  // the runs the claims are about: observer on
      const auto it = r.runs.find(run_key(run, true));
      if (it != r.runs.end() && it->second.goal_error_m > kGoalToleranceM &&
          it->second.goal_error_plane_m <= kGoalToleranceM)
        missed_along_normal_only = true;
    }
  if (failing == 0) md << "Every shape meets both claims.\n";
  if (missed_along_normal_only)
    md << "\nWhere a goal is missed along the plane's normal alone: the torque cost lets the tool sag along "
          "the normal, whose target is prescribed (std "
       << 1e3 * core::lasa_wam_mapping().normal_std_m
       << " mm) rather than demonstrated, and a raised velocity weight slows its return within the settle.\n";
}

// The steps of a daemon + sim run, from its LCM log, as the metrics take
// them: k = 0 … steps − 1, and the state after the last one's period.
}  // namespace

void write_lasa_batch(const fs::path& out_dir, const std::vector<json>& shape_summaries) {
  std::vector<ShapeResult> results;
  json all;
  all["shapes"] = json::object();
  for (const json& s : shape_summaries) {
    results.push_back(shape_result_from_json(s));
    json entry = s;
    entry["failed_claims"] = failed_claims(results.back());
    all["shapes"][results.back().shape] = entry;
  }
  fs::create_directories(out_dir);
  std::ofstream(out_dir / "summary.json") << all.dump(2) << '\n';
  write_table(out_dir / "table.md", results);
}

json lasa_shape_description(const setup::SystemConfig& config) {
  if (!config.from_demonstrations)
    throw std::invalid_argument(config.source + " is not a skill learned from demonstrations");
  const core::DemonstrationSet set = setup::read_demonstration_set(config.demonstrations);
  core::DemonstrationStatisticsOptions so;
  so.alignment = config.demonstrations.alignment;
  const core::DemonstrationStatistics stats = core::demonstration_statistics(set, so);
  const std::string shape =
      stats.name.empty() ? fs::path(config.demonstrations.resolved_file).stem().string() : stats.name;
  return shape_description(shape, set, so, stats, core::lasa_wam_mapping(), config.skill.joint_velocity_damping);
}

std::vector<json> shape_summaries_from_settings(const std::vector<json>& settings,
                                                const std::function<json(std::size_t)>& describe) {
  // What only a setting's summary has: where it came from and which it is.
  const char* const kPerSetting[] = {"source", "config", "setting", "runs", "lcm_log"};
  std::vector<json> shapes;
  std::vector<json> seen;  // per shape: the first setting's summary without kPerSetting
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < settings.size(); ++i) {
    const json& setting = settings[i];
    if (!setting.contains("shape") || !setting.contains("runs") || !setting["runs"].is_object() ||
        setting["runs"].size() != 1)
      throw std::invalid_argument("a summary that is not one LASA setting's (gpmpc-experiment lasa --config)");
    const std::string shape = setting["shape"].get<std::string>();
    json common = setting;
    for (const char* key : kPerSetting) common.erase(key);
    const auto [it, inserted] = index.emplace(shape, shapes.size());
    if (inserted) {
      // The setting's own keys first, then the full description over them
      // (its demo_duration_s and mapping are the fuller ones).
      json summary = common;
      const json description = describe(i);
      for (const auto& [key, value] : description.items()) summary[key] = value;
      summary["runs"] = json::object();
      shapes.push_back(summary);
      seen.push_back(common);
    } else if (seen[it->second] != common) {
      throw std::invalid_argument("the runs of " + shape +
                                  " differ in more than the setting and the observer (alignment, weights, start…)");
    }
    json& runs = shapes[it->second]["runs"];
    const json& only = setting["runs"];
    const std::string key = only.begin().key();
    const json& metrics = only.begin().value();
    if (runs.contains(key))
      throw std::invalid_argument("two runs of " + shape + " " + key +
                                  " (the sweep varies more than the shape, the setting and the observer)");
    runs[key] = metrics;
  }
  return shapes;
}

int run_lasa_config(const LasaConfigRun& o) {
  try {
    const setup::SystemConfig config = setup::load_config(o.config_file.string());
    if (!config.from_demonstrations) {
      std::cerr << "gpmpc-experiment lasa: " << o.config_file.string() << " is not a skill learned from demonstrations "
                << "([skill] base = \"" << setup::kLasaWamBase << "\" with [demonstrations])\n";
      return 2;
    }
    const core::DemonstrationStatistics stats = setup::demonstration_statistics(config.demonstrations);
    const core::LasaWorkspaceMapping mapping = core::lasa_wam_mapping();
    const core::SkillSpec& spec = config.skill;
    const std::string key = run_key(config.demonstrations.lasa_run, spec.disturbance_observer);
    const std::string shape =
        stats.name.empty() ? fs::path(config.demonstrations.resolved_file).stem().string() : stats.name;
    fs::create_directories(o.out_dir);
    std::vector<LasaTraceRow> trace;
    LasaRunMetrics m;
    json summary;
    if (o.lcm_log.empty()) {
      std::cerr << "gpmpc-experiment lasa: " << shape << " " << key << " in process -> " << o.out_dir.string() << '\n';
      core::World world = config.world;
      if (o.plant) world.plant = *o.plant;
      AdaptiveTrace adaptive;
      m = run_lasa_closed_loop(world, spec, stats, mapping, &trace, config.run.hold_damping_nms,
                               o.command_delay_substeps, &adaptive);
      if (adaptive.enabled) {
        summary["adaptive"] = adaptive_summary(adaptive);
        write_adaptive_csv(adaptive, (o.out_dir / "adaptive.csv").string());
      }
      summary["source"] = "in-process";
      summary["plant"] = core::to_string(world.plant);
      if (o.command_delay_substeps != 0) summary["command_delay_substeps"] = o.command_delay_substeps;
    } else {
      // The channels the configuration gives the daemon and the simulator.
      const LogRun run =
          read_lcm_log(o.lcm_log.string(), config.world, spec,
                       LcmChannels{config.run.state_channel, config.run.command_channel, config.run.status_channel});
      m = lasa_metrics(config.world, spec, stats, mapping, run.table, &trace);
      summary["source"] = "lcm-log";
      summary["lcm_log"] = {{"file", o.lcm_log.string()},
                            {"controller_steps", run.table.rows.size()},
                            {"lost_states", run.lost_states},
                            {"lost_commands", run.lost_commands},
                            {"lost_statuses", run.lost_statuses},
                            {"steps_without_state", run.steps_without_state},
                            {"safe_hold_steps", run.safe_hold_steps},
                            {"daemon_deadline_misses", run.deadline_misses},
                            {"not_in_protocol", {"step_cpu_us (thread CPU time)", "velocity_raised_steps"}}};
    }
    summary["shape"] = shape;
    summary["config"] = o.config_file.string();
    summary["setting"] = key;
    // What tells the settings of a sweep apart beyond the setting itself;
    // the rest of the shape's description (lasa_shape_description) is
    // the same for all of them, and computed once per shape by whoever
    // regroups them.
    summary["alignment"] = core::to_string(config.demonstrations.alignment);
    summary["normal_std_m"] = mapping.normal_std_m;
    summary["joint_velocity_damping"] = spec.joint_velocity_damping;
    summary["demo_duration_s"] = {{"common", stats.duration_s}};
    summary["mapping"] = {{"scale_m_per_unit", mapping.scale_m_per_unit},
                          {"origin_m", {mapping.origin_m(0), mapping.origin_m(1), mapping.origin_m(2)}}};
    summary["q0_rad"] = spec.q0_rad;
    summary["runs"][key] = metrics_json(m);
    if (!o.lcm_log.empty()) summary["runs"][key].erase("velocity_raised_steps");  // not in the protocol
    write_trace(o.out_dir / (key + ".csv"), trace);
    write_demonstrations(o.out_dir / "demonstrations.csv", stats, mapping);
    std::ofstream(o.out_dir / "summary.json") << summary.dump(2) << '\n';
    std::cerr << "  " << shape << " " << key << ": goal " << std::fixed << std::setprecision(2) << 1e3 * m.goal_error_m
              << " mm, err/std " << m.max_err_over_std << ", |tau| " << m.mean_abs_tau_nm << " N.m" << std::defaultfloat
              << '\n';
    if (o.plot && !o.plot_script.empty()) {
      const std::string command = python_command(o.plot_script, {o.out_dir.string()});
      if (std::system(command.c_str()) != 0) {
        std::cerr << "  plotting failed (" << command << ")\n";
        return 1;
      }
    }
    return 0;
  } catch (const setup::ConfigError& e) {
    std::cerr << "gpmpc-experiment lasa: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "gpmpc-experiment lasa: " << e.what() << '\n';
    return 1;
  }
}

int run_lasa_experiment(const LasaExperimentOptions& options) {
  const fs::path lasa_dir = options.lasa_dir.empty() ? setup::default_lasa_directory() : options.lasa_dir;
  if (!fs::is_directory(lasa_dir)) {
    std::cerr << "gpmpc-experiment lasa: the LASA dataset is not at " << lasa_dir
              << " (set --lasa-dir or GPMPC_LASA_DIR)\n";
    return 1;
  }
  std::vector<std::string> shapes = options.shapes;
  if (options.all) shapes = setup::lasa_shapes(lasa_dir);
  if (shapes.empty()) {
    std::cerr << "gpmpc-experiment lasa: no shape given (--shape NAME or --all)\n";
    return 1;
  }
  fs::create_directories(options.out_dir);
  std::vector<json> summaries;
  int failed = 0;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    std::cerr << "[" << i + 1 << "/" << shapes.size() << "] " << shapes[i] << '\n';
    const ShapeResult r = run_shape(shapes[i], options, lasa_dir);
    if (!r.ok) ++failed;
    summaries.push_back(r.ok ? r.summary : json{{"shape", shapes[i]}, {"error", r.error}});
  }
  write_lasa_batch(options.out_dir, summaries);
  std::cerr << "wrote " << (options.out_dir / "table.md").string() << " and summary.json\n";
  return failed == 0 ? 0 : 1;
}

}  // namespace gpmpc::experiment::lasa
