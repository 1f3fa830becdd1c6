// gpmpc-tune-weights: the torque weight and the velocity-cost multiplier of
// the paper's experiments chosen from the demonstrations, against the
// hand-set ones (R_τ = 1e-3 planar, 0.005 LASA; velocity ×10 LASA, ×100
// planar-task-vel100).
//
// For the planar experiments (the built-in configurations planar-joint and
// planar-task) and the LASA shapes GShape, Angle, Trapezoid and PShape (the
// configuration of config/lasa-gshape.toml with the shape changed, the
// demonstrations read in place from setup::default_lasa_directory()):
//   torque weight   the search of experiment/weight_tuning.hpp over
//                   closed-loop runs in process: the whole coarse grid,
//                   then a local search in log space around the passing
//                   weight with the least mean |τ|;
//   velocity        the rule of weight_tuning.hpp (LASA only: the planar
//                   experiments have no exemplars), then the closed loop
//                   with the rule's multiplier against the hand-set ×10.
//
//   gpmpc-tune-weights [--out FILE.md] [--json FILE] [--only NAME]...
//                      [--grid W]... [--refinement-steps K] [--within-fraction F]
//
// Writes the markdown report to --out (default docs/tuned-weights.md) and,
// with --json, every number to that file; progress goes to stderr.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/experiment/lasa_closed_loop.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"
#include "gpmpc/experiment/report_text.hpp"
#include "gpmpc/experiment/weight_tuning.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/setup/skill_from_demonstrations.hpp"

namespace {

namespace core = gpmpc::core;
namespace ex = gpmpc::experiment;
namespace setup = gpmpc::setup;
namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kProgram = "gpmpc-tune-weights";
const std::vector<std::string>& kPlanarNames = ex::reported_planar_experiments();
constexpr double kPlanarHandTorqueWeight = 1e-3;     // paper_skills.hpp
constexpr double kPlanarTaskVel100Multiplier = 100;  // planar-task-vel100

template <typename... Args>
void progress(const char* format, Args... args) {
  ex::print_progress(kProgram, format, args...);
}

const double kNaN = std::nan("");

// The figures of one closed-loop run.
struct RunFigures {
  double torque_weight = kNaN;
  double velocity_weight = kNaN;
  bool passed = false;
  double rmse = kNaN;           // planar-joint rad (low_steady), planar-task and LASA m
  double rmse_velocity = kNaN;  // of the rates over the run: rad/s planar-joint, m/s otherwise
  double mean_abs_tau_nm = kNaN;
  double max_abs_tau_nm = kNaN;
  // Planar: the criterion's figures; LASA: its max error / std and goal error.
  double within_fraction = kNaN;
  int judged = 0;
  double max_error_over_std = kNaN;
  double goal_error_m = kNaN;
  int relaxed_steps = 0;
  int fallback_steps = 0;
  double run_s = 0.0;
};

struct ExperimentReport {
  std::string name;
  bool lasa = false;
  std::string source;
  std::string rmse_what;  // what rmse measures, with its unit
  double hand_torque_weight = kNaN;
  double hand_velocity_weight = kNaN;  // the hand-set multiplier of the raised run (LASA ×10)
  std::vector<ex::TorqueWeightTrial> trials;
  std::vector<RunFigures> trial_runs;  // one per trial, same order
  ex::TorqueWeightChoice choice;
  RunFigures hand;    // the hand-set torque weight, velocity ×1
  RunFigures chosen;  // the chosen torque weight, velocity ×1 (a trial's run)
  ex::VelocityMultiplier velocity;
  bool velocity_rule_applies = false;
  RunFigures hand_velocity;  // LASA: R_τ hand-set, velocity ×10
  RunFigures rule_velocity;  // LASA: R_τ hand-set, velocity × the rule's
  int simulated_runs = 0;    // every closed loop this experiment ran
  int search_runs = 0;       // those the search ran (a trial at the hand-set weight reuses its run)
  double seconds = 0.0;
  std::string error;
};

double number(const json& j) { return j.is_number() ? j.get<double>() : kNaN; }

// The planar runners' RMSE: planar-joint over its low_steady region, the
// task space over the whole run, both as the norm over the outputs.
double planar_rmse(const ex::Experiment& e, const json& s) {
  if (s.contains("rmse_pos_m")) return number(s["rmse_pos_m"]["norm"]);
  double squares = 0.0;
  for (const auto& o : e.spec.outputs) squares += std::pow(number(s["rmse_rad"]["low_steady"][o.name]), 2);
  return std::sqrt(squares / static_cast<double>(e.spec.outputs.size()));
}

// The rates' RMSE over the run, the norm over the outputs.
double planar_rate_rmse(const ex::Experiment& e, const json& s) {
  if (s.contains("rmse_vel_mps")) return number(s["rmse_vel_mps"]["norm"]);
  double squares = 0.0;
  for (const auto& o : e.spec.outputs) squares += std::pow(number(s["rmse_vel_radps"][o.name]), 2);
  return std::sqrt(squares / static_cast<double>(e.spec.outputs.size()));
}

RunFigures run_planar(const ex::Experiment& base, double torque_weight, double within_fraction) {
  ex::Experiment e = base;
  e.spec = ex::with_torque_weight(base.spec, torque_weight);
  const ex::ClosedLoopRun run = ex::run_closed_loop(e);
  const json s = ex::make_summary(e, run.table, &run);
  const ex::TrackingWithinStd within = ex::tracking_within_noise_std(e.spec, run.table, within_fraction);
  RunFigures f;
  f.torque_weight = torque_weight;
  f.velocity_weight = e.spec.velocity_weight;
  f.passed = within.passed;
  f.rmse = planar_rmse(e, s);
  f.rmse_velocity = planar_rate_rmse(e, s);
  f.mean_abs_tau_nm = ex::mean_abs_tau_nm(run.table);
  f.max_abs_tau_nm = number(s["max_abs_tau"]);
  f.within_fraction = within.fraction;
  f.judged = within.judged;
  f.max_error_over_std = within.max_error_over_std;
  f.relaxed_steps = static_cast<int>(number(s["relaxed_steps"]));
  f.fallback_steps = static_cast<int>(number(s["fallback_steps"]));
  f.run_s = run.setup_s + run.run_s;
  return f;
}

struct LasaSetup {
  setup::SystemConfig config;
  core::DemonstrationStatistics stats;
  core::LasaWorkspaceMapping mapping = core::lasa_wam_mapping();
};

RunFigures run_lasa(const LasaSetup& l, double torque_weight, double velocity_weight,
                    const ex::LasaPassCriterion& criterion) {
  core::SkillSpec spec = ex::with_torque_weight(l.config.skill, torque_weight);
  spec.velocity_weight = velocity_weight;
  std::vector<ex::lasa::LasaTraceRow> trace;
  const auto start = std::chrono::steady_clock::now();
  const ex::lasa::LasaRunMetrics m =
      ex::lasa::run_lasa_closed_loop(l.config.world, spec, l.stats, l.mapping, &trace, l.config.run.hold_damping_nms);
  RunFigures f;
  f.run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  f.torque_weight = torque_weight;
  f.velocity_weight = velocity_weight;
  f.passed = ex::lasa_run_passes(m, criterion);
  f.rmse = m.rmse_m;
  f.rmse_velocity = m.rmse_velocity_mps;
  f.mean_abs_tau_nm = m.mean_abs_tau_nm;
  f.max_abs_tau_nm = 0.0;
  for (const auto& row : trace)
    for (double tau : row.tau) f.max_abs_tau_nm = std::max(f.max_abs_tau_nm, std::abs(tau));
  f.max_error_over_std = m.max_err_over_std;
  f.goal_error_m = m.goal_error_m;
  f.relaxed_steps = m.relaxed_steps;
  f.fallback_steps = m.fallback_steps;
  return f;
}

void log_run(const std::string& name, const char* what, const RunFigures& f, bool lasa) {
  if (lasa)
    progress(
        "%s: %s R_tau %.4g, velocity x%.3g: %s (max error/std %.3g, goal error %.3g mm, mean |tau| %.3f N m), %.1f s",
        name.c_str(), what, f.torque_weight, f.velocity_weight, f.passed ? "passes" : "fails", f.max_error_over_std,
        1e3 * f.goal_error_m, f.mean_abs_tau_nm, f.run_s);
  else
    progress("%s: %s R_tau %.4g: %s (%.1f %% of %d samples within std, mean |tau| %.3f N m), %.1f s", name.c_str(),
             what, f.torque_weight, f.passed ? "passes" : "fails", 100.0 * f.within_fraction, f.judged,
             f.mean_abs_tau_nm, f.run_s);
}

// The search, each weight run once (the hand-set weight's run reused when
// the search asks for it).
void search(ExperimentReport& r, const ex::TorqueWeightSearch& settings, const std::function<RunFigures(double)>& run) {
  std::map<double, RunFigures> runs;
  r.choice = ex::search_torque_weight(
      settings,
      [&](double weight) {
        RunFigures f;
        if (weight == r.hand_torque_weight) {
          f = r.hand;  // the closed loop is deterministic
          log_run(r.name, "search (hand-set run)", f, r.lasa);
        } else {
          f = run(weight);
          ++r.search_runs;
          log_run(r.name, "search", f, r.lasa);
        }
        runs[weight] = f;
        return ex::TorqueWeightResult{f.passed, f.mean_abs_tau_nm};
      },
      &r.trials);
  for (const auto& t : r.trials) r.trial_runs.push_back(runs.at(t.weight));
  if (!std::isnan(r.choice.weight)) r.chosen = runs.at(r.choice.weight);
}

ExperimentReport planar_report(const std::string& name, const ex::TorqueWeightSearch& settings,
                               double within_fraction) {
  ExperimentReport r;
  r.name = name;
  const setup::SystemConfig config = setup::builtin_config(name);
  r.source = config.source;
  const ex::Experiment e = ex::experiment_from_config(config);
  r.hand_torque_weight = e.spec.torque_weight.front();
  r.rmse_what = e.spec.space == core::TrackingSpace::kTask ? "RMSE of the tip over the run, m"
                                                           : "RMSE over low_steady [5, 8] s, rad";
  r.hand_velocity_weight = e.spec.space == core::TrackingSpace::kTask ? kPlanarTaskVel100Multiplier : kNaN;
  r.hand = run_planar(e, r.hand_torque_weight, within_fraction);
  log_run(name, "hand-set", r.hand, false);
  search(r, settings, [&](double w) { return run_planar(e, w, within_fraction); });
  r.simulated_runs = r.search_runs + 1;
  return r;
}

ExperimentReport lasa_report(const std::string& shape, const ex::TorqueWeightSearch& settings,
                             const ex::LasaPassCriterion& criterion, const ex::VelocityMultiplierRule& rule) {
  ExperimentReport r;
  r.name = "lasa " + shape;
  r.lasa = true;
  r.source = "lasa-" + shape + ".toml (config/lasa-gshape.toml with lasa_shape = \"" + shape + "\")";
  r.rmse_what = "RMSE to the exemplar mean, m";
  LasaSetup l;
  l.config = setup::parse_config(ex::lasa_shape_config_text(shape), "lasa-" + shape + ".toml");
  l.stats = setup::demonstration_statistics(l.config.demonstrations);
  r.hand_torque_weight = l.config.skill.torque_weight.front();
  r.hand_velocity_weight = core::kLasaVelocityWeightRaised;
  r.hand = run_lasa(l, r.hand_torque_weight, 1.0, criterion);
  log_run(r.name, "hand-set", r.hand, true);
  search(r, settings, [&](double w) { return run_lasa(l, w, 1.0, criterion); });

  r.velocity = ex::lasa_velocity_multiplier(l.stats, l.config.skill, l.mapping, rule);
  r.velocity_rule_applies = !std::isnan(r.velocity.multiplier);
  progress("%s: velocity multiplier %.4g (unclamped %.4g; median r_p %.3g, r_v %.3g over %d samples, %d floored)",
           r.name.c_str(), r.velocity.multiplier, r.velocity.unclamped, r.velocity.position_ratio_median,
           r.velocity.velocity_ratio_median, r.velocity.samples, r.velocity.floored);
  r.hand_velocity = run_lasa(l, r.hand_torque_weight, r.hand_velocity_weight, criterion);
  log_run(r.name, "hand-set velocity", r.hand_velocity, true);
  r.simulated_runs = r.search_runs + 2;
  if (r.velocity_rule_applies) {
    r.rule_velocity = run_lasa(l, r.hand_torque_weight, r.velocity.multiplier, criterion);
    log_run(r.name, "rule's velocity", r.rule_velocity, true);
    ++r.simulated_runs;
  }
  return r;
}

// ---- output ---------------------------------------------------------------

json nullable(double v) { return std::isnan(v) ? json(nullptr) : json(v); }

// How far a run is inside its criterion: planar, the within-σn fraction
// less the one required; LASA, the smaller relative headroom of the two
// limits, 1 − (max error / std) / its limit and 1 − goal error / its limit.
// Negative: the run fails by that much.
double pass_margin(const RunFigures& f, bool lasa, double within_fraction, const ex::LasaPassCriterion& criterion) {
  if (!lasa) return f.within_fraction - within_fraction;
  return std::min(1.0 - f.max_error_over_std / criterion.max_err_over_std,
                  1.0 - f.goal_error_m / criterion.max_goal_error_m);
}

// The criterion's figures of a run, as the report's cell.
std::string criterion_text(const RunFigures& f, bool lasa, double within_fraction,
                           const ex::LasaPassCriterion& criterion) {
  if (!lasa)
    return ex::format_or_dash("%.1f", 100.0 * f.within_fraction) + " % within σn (≥ " +
           ex::format_or_dash("%.0f", 100.0 * within_fraction) + " %)";
  return "max error / std " + ex::format_or_dash("%.3g", f.max_error_over_std) + " (≤ " +
         ex::format_or_dash("%g", criterion.max_err_over_std) + "), goal " +
         ex::format_or_dash("%.3g", 1e3 * f.goal_error_m) + " mm (≤ " +
         ex::format_or_dash("%g", 1e3 * criterion.max_goal_error_m) + ")";
}

json to_json(const RunFigures& f, bool lasa) {
  json j = {{"torque_weight", nullable(f.torque_weight)},
            {"velocity_weight", nullable(f.velocity_weight)},
            {"passed", f.passed},
            {"rmse", nullable(f.rmse)},
            {"rmse_velocity", nullable(f.rmse_velocity)},
            {"mean_abs_tau_nm", nullable(f.mean_abs_tau_nm)},
            {"max_abs_tau_nm", nullable(f.max_abs_tau_nm)},
            {"max_error_over_std", nullable(f.max_error_over_std)},
            {"relaxed_steps", f.relaxed_steps},
            {"fallback_steps", f.fallback_steps},
            {"run_s", f.run_s}};
  if (lasa) {
    j["goal_error_m"] = nullable(f.goal_error_m);
  } else {
    j["within_std_fraction"] = nullable(f.within_fraction);
    j["judged_samples"] = f.judged;
  }
  return j;
}

json to_json(const std::vector<ExperimentReport>& reports, const ex::TorqueWeightSearch& settings,
             double within_fraction, const ex::LasaPassCriterion& criterion, const ex::VelocityMultiplierRule& rule,
             const std::string& command, double seconds) {
  json j;
  j["generated_by"] = command;
  j["seconds"] = seconds;
  j["settings"] = {{"grid", settings.grid},
                   {"refinement_steps", settings.refinement_steps},
                   {"planar_within_std_fraction", within_fraction},
                   {"lasa_max_err_over_std", criterion.max_err_over_std},
                   {"lasa_max_goal_error_m", criterion.max_goal_error_m},
                   {"velocity_multiplier_min", rule.min},
                   {"velocity_multiplier_max", rule.max}};
  j["experiments"] = json::array();
  for (const ExperimentReport& r : reports) {
    json e = {{"name", r.name}, {"source", r.source}};
    if (!r.error.empty()) {
      e["error"] = r.error;
      j["experiments"].push_back(e);
      continue;
    }
    e["rmse"] = r.rmse_what;
    e["runs"] = r.simulated_runs;
    e["simulated_runs"] = r.simulated_runs;
    e["search_runs"] = r.search_runs;
    e["search_trials"] = r.trials.size();
    e["seconds"] = r.seconds;
    const bool chosen = !std::isnan(r.choice.weight);
    e["torque_weight"] = {
        {"hand_set", r.hand_torque_weight},
        {"chosen", nullable(r.choice.weight)},
        {"criterion_met", chosen && r.chosen.passed},
        {"chosen_mean_abs_tau_nm", chosen ? nullable(r.chosen.mean_abs_tau_nm) : json(nullptr)},
        {"chosen_pass_margin",
         chosen ? nullable(pass_margin(r.chosen, r.lasa, within_fraction, criterion)) : json(nullptr)},
        {"hand_set_mean_abs_tau_nm", nullable(r.hand.mean_abs_tau_nm)},
        {"hand_set_passes", r.hand.passed},
        {"hand_set_pass_margin", nullable(pass_margin(r.hand, r.lasa, within_fraction, criterion))},
        {"outcome", ex::to_string(r.choice.outcome)},
        {"lower_neighbour", nullable(r.choice.lower_neighbour)},
        {"upper_neighbour", nullable(r.choice.upper_neighbour)},
        {"passing_trials", r.choice.passing},
        {"largest_passing", nullable(r.choice.largest_passing)},
        {"largest_passing_mean_abs_tau_nm", nullable(r.choice.largest_passing_mean_abs_tau_nm)},
        {"first_failing", nullable(r.choice.first_failing)},
        {"passed_above_failure", r.choice.passed_above_failure}};
    e["trials"] = json::array();
    for (const RunFigures& f : r.trial_runs) e["trials"].push_back(to_json(f, r.lasa));
    e["hand_set_run"] = to_json(r.hand, r.lasa);
    if (!std::isnan(r.choice.weight)) e["chosen_run"] = to_json(r.chosen, r.lasa);
    if (chosen) e["least_mean_abs_tau_passing_trial"] = to_json(r.chosen, r.lasa);  // the choice, by the rule
    json v = {{"hand_set", nullable(r.hand_velocity_weight)}};
    if (r.lasa) {
      v["samples"] = r.velocity.samples;
      v["floored_samples"] = r.velocity.floored;
      v["position_ratio_median"] = nullable(r.velocity.position_ratio_median);
      v["velocity_ratio_median"] = nullable(r.velocity.velocity_ratio_median);
      v["unclamped"] = nullable(r.velocity.unclamped);
      v["multiplier"] = nullable(r.velocity.multiplier);
      v["chosen"] = nullable(r.velocity.multiplier);
      v["clamped"] = r.velocity.clamped;
      v["hand_set_run"] = to_json(r.hand_velocity, true);
      if (r.velocity_rule_applies) v["rule_run"] = to_json(r.rule_velocity, true);
    } else {
      v["multiplier"] = nullptr;
      v["chosen"] = nullptr;
      v["note"] = "one reference with assigned noise, no exemplars: the rule has no velocity spread to measure";
    }
    e["velocity_multiplier"] = v;
    j["experiments"].push_back(e);
  }
  return j;
}

std::string run_row(const std::string& experiment, const std::string& setting, const RunFigures& f, bool lasa) {
  std::ostringstream row;
  row << "| " << experiment << " | " << setting << " | " << ex::format_or_dash("%.4g", f.torque_weight) << " | "
      << ex::format_or_dash("%.3g", f.velocity_weight) << " | " << (f.passed ? "yes" : "no") << " | "
      << ex::format_or_dash("%.4g", f.rmse) << " | " << ex::format_or_dash("%.4g", f.rmse_velocity) << " | "
      << ex::format_or_dash("%.3f", f.mean_abs_tau_nm) << " | " << ex::format_or_dash("%.2f", f.max_abs_tau_nm)
      << " | ";
  if (lasa)
    row << ex::format_or_dash("%.3g", f.max_error_over_std) << " | " << ex::format_or_dash("%.3g", 1e3 * f.goal_error_m)
        << " | – |";
  else
    row << ex::format_or_dash("%.3g", f.max_error_over_std) << " | – | "
        << ex::format_or_dash("%.1f", 100.0 * f.within_fraction) << " |";
  return row.str();
}

std::string markdown(const std::vector<ExperimentReport>& reports, const ex::TorqueWeightSearch& settings,
                     double within_fraction, const ex::LasaPassCriterion& criterion,
                     const ex::VelocityMultiplierRule& rule, const std::string& command, double seconds) {
  std::ostringstream md;
  std::string grid;
  for (std::size_t i = 0; i < settings.grid.size(); ++i)
    grid += (i ? ", " : "") + ex::format_or_dash("%g", settings.grid[i]);
  int runs = 0;
  for (const ExperimentReport& r : reports) runs += r.simulated_runs;
  md << "# Torque weight and velocity multiplier chosen from the demonstrations\n\n"
     << "Generated by `" << command << "` (the executable in build/bin/, the source\n"
     << "tools/tune/main.cpp), run in the project's folder. Do not edit by hand: run it again.\n"
     << "It ran " << runs << " closed loops in " << ex::format_or_dash("%.0f", seconds) << " s.\n\n"
     << "The paper sets the torque weight R_τ (1e-3 on the planar arm, 0.005 on LASA/WAM) and the\n"
     << "velocity-cost multiplier (×10 LASA, ×100 planar-task-vel100) by hand. Here they come from\n"
     << "the demonstrations (experiment/weight_tuning.hpp; the rules in tools/tune/README.md).\n\n"
     << "**Torque weight**: of the R_τ whose closed loop tracks within the demonstrations' std, the one\n"
     << "with the least mean |τ| (ties: the larger R_τ). More torque cost does not give less torque\n"
     << "here, so the largest passing R_τ is not the aim. The search runs the whole grid " << grid << ",\n"
     << "then " << settings.refinement_steps
     << " refinement steps in log space: each runs the geometric midpoint between the current\n"
     << "choice and its nearest tried neighbour on each side (beside a zero neighbour the positive end\n"
     << "over 10) and takes the choice again.\n"
     << "Pass, planar: of the (step, output) samples whose assigned noise std σn(t) is the output's\n"
     << "smallest (planar-joint: t ≥ 4 s, σn 0.05 rad; planar-task: the whole run, σn 0.025 m) and\n"
     << "whose reference lies within the output's limits, at least "
     << ex::format_or_dash("%.0f", 100.0 * within_fraction) << " % have |y − y_ref| ≤ σn(t).\n"
     << "Pass, LASA: max error / exemplar std ≤ " << ex::format_or_dash("%g", criterion.max_err_over_std)
     << " and goal error ≤ " << ex::format_or_dash("%g", 1e3 * criterion.max_goal_error_m)
     << " mm (the paper's Fig. 4 claims), the runner's figures (experiment/lasa_closed_loop.hpp).\n\n"
     << "**Velocity multiplier** (LASA): per sample of the demonstrations' time axis and plane axis,\n"
     << "r_p = (GP position variance + σn²) / exemplar position variance and r_v = (GP velocity\n"
     << "variance + σn²/l²) / exemplar velocity variance (variance across exemplars of their\n"
     << "finite-difference velocities); the multiplier is the median of r_v / r_p over the samples where\n"
     << "neither exemplar variance is at its floor, clamped to [" << ex::format_or_dash("%g", rule.min) << ", "
     << ex::format_or_dash("%g", rule.max) << "].\n\n";

  md << "## Torque weight\n\n"
     << "mean |τ| in N·m. \"criterion at the choice\": the chosen run's figures against the pass limits;\n"
     << "margin: planar, the within-σn fraction less the " << ex::format_or_dash("%.0f", 100.0 * within_fraction)
     << " % required (points); LASA, the smaller relative headroom\n"
     << "of the two limits (1 − figure / limit, %). Outcome: \"interior\" when tried weights lie on both\n"
     << "sides of the choice (or it is 0), \"at the edge\" when less torque may lie beyond the weights\n"
     << "tried. \"largest passing\": what choosing the largest passing R_τ would have given.\n\n"
     << "| experiment | hand-set R_τ | its mean \\|τ\\| | passes | chosen R_τ | its mean \\|τ\\| | criterion at the "
        "choice | margin | outcome (tried neighbours) | largest passing R_τ: mean \\|τ\\| | passing / trials | "
        "simulated runs in all |\n"
     << "|---|---:|---:|---|---:|---:|---|---:|---|---|---:|---:|\n";
  for (const ExperimentReport& r : reports) {
    if (!r.error.empty()) {
      md << "| " << r.name << " | – | – | – | – | – | not run: " << ex::markdown_cell(r.error)
         << " | – | – | – | – | – |\n";
      continue;
    }
    const bool chosen = !std::isnan(r.choice.weight);
    const double margin = pass_margin(r.chosen, r.lasa, within_fraction, criterion);
    md << "| " << r.name << " | " << ex::format_or_dash("%g", r.hand_torque_weight) << " | "
       << ex::format_or_dash("%.4f", r.hand.mean_abs_tau_nm) << " | " << (r.hand.passed ? "yes" : "no") << " | "
       << ex::format_or_dash("%.4g", r.choice.weight) << " | "
       << (chosen ? ex::format_or_dash("%.4f", r.chosen.mean_abs_tau_nm) : "–") << " | "
       << (chosen ? ex::markdown_cell(criterion_text(r.chosen, r.lasa, within_fraction, criterion)) : "–") << " | "
       << (chosen ? (r.lasa ? ex::format_or_dash("%.0f", 100.0 * margin) + " %"
                            : ex::format_or_dash("%+.1f", 100.0 * margin))
                  : "–")
       << " | " << ex::to_string(r.choice.outcome);
    if (chosen)
      md << " (" << ex::format_or_dash("%.4g", r.choice.lower_neighbour) << ", "
         << ex::format_or_dash("%.4g", r.choice.upper_neighbour) << ")";
    md << " | "
       << (std::isnan(r.choice.largest_passing)
               ? "–"
               : ex::format_or_dash("%.4g", r.choice.largest_passing) + ": " +
                     ex::format_or_dash("%.4f", r.choice.largest_passing_mean_abs_tau_nm))
       << " | " << r.choice.passing << " / " << r.choice.tried << " | " << r.simulated_runs << " |\n";
  }
  md << "\n## Closed loop, hand-set against chosen\n\n"
     << "RMSE: planar-joint over its low_steady region [5, 8] s (rad, both joints together),\n"
     << "planar-task of the tip over the run (m), LASA of the tool point against the exemplar mean (m).\n"
     << "mean |τ| over the applied commands and the joints (LASA: over the skill), max |τ| the largest\n"
     << "joint torque, N·m. max error / std: planar against σn(t) over the judged samples, LASA the\n"
     << "runner's (larger plane axis). \"within σn\": the planar criterion's fraction, %. RMSE rate: of the\n"
     << "rates over the run (planar-joint rad/s, the others m/s; LASA the runner's, against the\n"
     << "exemplar mean's rate). The velocity rows keep the hand-set R_τ, so that only the multiplier differs.\n\n"
     << "| experiment | setting | R_τ | velocity × | passes | RMSE | RMSE rate | mean \\|τ\\| | max \\|τ\\| | max "
        "error / std | goal error (mm) | within σn (%) |\n"
     << "|---|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const ExperimentReport& r : reports) {
    if (!r.error.empty()) continue;
    md << run_row(r.name, "hand-set", r.hand, r.lasa) << "\n";
    if (!std::isnan(r.choice.weight)) md << run_row(r.name, "chosen", r.chosen, r.lasa) << "\n";
    if (r.lasa) {
      md << run_row(r.name, "hand-set velocity ×10", r.hand_velocity, true) << "\n";
      if (r.velocity_rule_applies) md << run_row(r.name, "rule's velocity multiplier", r.rule_velocity, true) << "\n";
    }
  }
  md << "\n## Velocity multiplier\n\n"
     << "| experiment | hand-set | rule's multiplier | unclamped | median r_p | median r_v | samples | floored "
        "samples |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const ExperimentReport& r : reports) {
    if (!r.error.empty()) continue;
    if (!r.lasa) {
      md << "| " << r.name << " | "
         << (std::isnan(r.hand_velocity_weight)
                 ? "–"
                 : "×1; ×" + ex::format_or_dash("%g", r.hand_velocity_weight) + " in planar-task-vel100")
         << " | none: no exemplars | – | – | – | – | – |\n";
      continue;
    }
    md << "| " << r.name << " | ×" << ex::format_or_dash("%g", r.hand_velocity_weight) << " | "
       << ex::format_or_dash("%.3g", r.velocity.multiplier) << (r.velocity.clamped ? " (clamped)" : "") << " | "
       << ex::format_or_dash("%.3g", r.velocity.unclamped) << " | "
       << ex::format_or_dash("%.3g", r.velocity.position_ratio_median) << " | "
       << ex::format_or_dash("%.3g", r.velocity.velocity_ratio_median) << " | " << r.velocity.samples << " | "
       << r.velocity.floored << " |\n";
  }
  md << "\nThe planar experiments track one reference with a noise std assigned per region: there is no\n"
     << "spread of demonstrated velocities, so the rule has nothing to measure and gives no multiplier.\n"
     << "Its position side is not measured either (σn is set, not demonstrated). Their GP velocity\n"
     << "variance, σn²/l² plus the posterior's, is the only velocity figure, and it follows from the\n"
     << "assigned σn and l alone. planar-task-vel100's ×100 keeps the shape at the limits (IV.A.2), a\n"
     << "choice about the path, not a statistic of the demonstrations.\n\n";

  md << "## Search trials\n\n"
     << "Every run of the search, in order: the grid, then the refinement's candidates.\n\n"
     << "| experiment | trial | R_τ | passes | RMSE | mean \\|τ\\| | max \\|τ\\| | max error / std | goal error (mm) | "
        "within σn (%) |\n"
     << "|---|---|---:|---|---:|---:|---:|---:|---:|---:|\n";
  for (const ExperimentReport& r : reports) {
    for (std::size_t i = 0; i < r.trial_runs.size(); ++i) {
      const RunFigures& f = r.trial_runs[i];
      const std::string trial = std::string(i < settings.grid.size() ? "grid" : "refinement") +
                                (f.torque_weight == r.choice.weight ? ", **chosen**" : "");
      md << "| " << r.name << " | " << trial << " | " << ex::format_or_dash("%.4g", f.torque_weight) << " | "
         << (f.passed ? "yes" : "no") << " | " << ex::format_or_dash("%.4g", f.rmse) << " | "
         << ex::format_or_dash("%.3f", f.mean_abs_tau_nm) << " | " << ex::format_or_dash("%.2f", f.max_abs_tau_nm)
         << " | " << ex::format_or_dash("%.3g", f.max_error_over_std) << " | "
         << (r.lasa ? ex::format_or_dash("%.3g", 1e3 * f.goal_error_m) : "–") << " | "
         << (r.lasa ? "–" : ex::format_or_dash("%.1f", 100.0 * f.within_fraction)) << " |\n";
    }
  }

  // Generated from the figures above, so that the text says what was measured.
  std::vector<std::string> hand_fails, none_passed, less_torque, more_torque, largest_more, at_edge, rule_rate_better,
      rule_rate_worse;
  for (const ExperimentReport& r : reports) {
    if (!r.error.empty()) continue;
    if (!r.hand.passed) hand_fails.push_back(r.name);
    if (std::isnan(r.choice.weight)) {
      none_passed.push_back(r.name);
      continue;
    }
    const std::string against = r.name + " (" + ex::format_or_dash("%.4f", r.chosen.mean_abs_tau_nm) + " against " +
                                ex::format_or_dash("%.4f", r.hand.mean_abs_tau_nm) + " N·m)";
    if (r.chosen.mean_abs_tau_nm < r.hand.mean_abs_tau_nm) less_torque.push_back(against);
    if (r.chosen.mean_abs_tau_nm > r.hand.mean_abs_tau_nm) more_torque.push_back(against);
    if (r.choice.largest_passing != r.choice.weight)
      largest_more.push_back(
          r.name + " (R_τ " + ex::format_or_dash("%.4g", r.choice.largest_passing) + ": +" +
          ex::format_or_dash("%.4f", r.choice.largest_passing_mean_abs_tau_nm - r.chosen.mean_abs_tau_nm) + " N·m)");
    if (r.choice.outcome == ex::TorqueWeightOutcome::kAtEdge)
      at_edge.push_back(r.name + " (R_τ " + ex::format_or_dash("%.4g", r.choice.weight) + ")");
    if (r.lasa && r.velocity_rule_applies) {
      const std::string text = r.name + " (×" + ex::format_or_dash("%.3g", r.velocity.multiplier) + ": " +
                               ex::format_or_dash("%.4g", r.rule_velocity.rmse_velocity) + " against " +
                               ex::format_or_dash("%.4g", r.hand_velocity.rmse_velocity) + " m/s)";
      if (r.rule_velocity.rmse_velocity < r.hand_velocity.rmse_velocity) rule_rate_better.push_back(text);
      if (r.rule_velocity.rmse_velocity > r.hand_velocity.rmse_velocity) rule_rate_worse.push_back(text);
    }
  }
  const auto list = [](const std::vector<std::string>& items) {
    return items.empty() ? "none" : ex::join_text(items, "; ");
  };
  md << "\n## What the numbers say\n\n"
     << "- Hand-set R_τ failing the criterion: " << list(hand_fails) << ".\n"
     << "- No passing R_τ: " << list(none_passed) << ".\n"
     << "- Chosen R_τ with less mean |τ| than the hand-set one: " << list(less_torque)
     << "; more: " << list(more_torque) << ".\n"
     << "- Where the largest passing R_τ is not the choice, the mean |τ| it costs more: " << list(largest_more)
     << ". Mean |τ| is not monotone in R_τ: a larger torque weight lets the error grow and then costs\n"
     << "torque to correct it (on the WAM, core/skill/lasa_skills.hpp: the arm sags along its null space\n"
     << "into postures that need more torque).\n"
     << "- Choices at the edge of the weights tried (less torque may lie beyond): " << list(at_edge) << ".\n"
     << "- The rule's multiplier against the hand-set ×10, RMSE of the rate lower: " << list(rule_rate_better)
     << "; higher: " << list(rule_rate_worse) << ".\n";
  return md.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "gpmpc-tune-weights: the torque weight and the velocity multiplier of the paper's experiments chosen "
      "from the demonstrations, against the hand-set ones, with the closed-loop tracking of each"};
  std::string out = "docs/tuned-weights.md";
  std::string json_file;
  std::vector<std::string> only;
  ex::TorqueWeightSearch settings;
  double within_fraction = ex::kDefaultWithinStdFraction;
  ex::LasaPassCriterion criterion;
  ex::VelocityMultiplierRule rule;
  const std::vector<std::string> names = ex::reported_experiments();
  app.add_option("--out", out, "the markdown report")->capture_default_str();
  app.add_option("--json", json_file, "also every number as JSON into this file");
  app.add_option("--only", only, "only these experiments (repeatable)")->check(CLI::IsMember(names));
  app.add_option("--grid", settings.grid, "the coarse torque weights, ascending (repeatable)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--refinement-steps", settings.refinement_steps,
                 "steps of the local search in log space after the grid")
      ->capture_default_str()
      ->check(CLI::Range(0, 20));
  app.add_option("--within-fraction", within_fraction, "planar: the share of judged samples within σn to pass")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  CLI11_PARSE(app, argc, argv);
  try {
    ex::validate(settings);
  } catch (const std::invalid_argument& e) {
    progress("%s", e.what());
    return 2;
  }

  const std::string command = ex::command_line_text(argc, argv);

  const auto selected = [&](const std::string& name) {
    return only.empty() || std::find(only.begin(), only.end(), name) != only.end();
  };
  const auto start = std::chrono::steady_clock::now();
  std::vector<ExperimentReport> reports;
  bool ok = true;
  for (const std::string& name : names) {
    if (!selected(name)) continue;
    const bool planar = std::find(kPlanarNames.begin(), kPlanarNames.end(), name) != kPlanarNames.end();
    const auto experiment_start = std::chrono::steady_clock::now();
    try {
      reports.push_back(planar ? planar_report(name, settings, within_fraction)
                               : lasa_report(name, settings, criterion, rule));
    } catch (const std::exception& e) {
      progress("%s: %s", name.c_str(), e.what());
      ExperimentReport r;
      r.name = planar ? name : "lasa " + name;
      r.error = e.what();
      reports.push_back(r);
      ok = false;
    }
    reports.back().seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - experiment_start).count();
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  const std::string text = markdown(reports, settings, within_fraction, criterion, rule, command, seconds);
  try {
    ex::write_text_file(out, text);
    progress("wrote %s (%.0f s)", out.c_str(), seconds);
    if (!json_file.empty()) {
      ex::write_text_file(
          json_file, to_json(reports, settings, within_fraction, criterion, rule, command, seconds).dump(2) + '\n');
      progress("wrote %s", json_file.c_str());
    }
  } catch (const std::exception& e) {
    progress("%s", e.what());
    return 1;
  }
  return ok ? 0 : 1;
}
