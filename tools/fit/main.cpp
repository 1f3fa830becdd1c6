// gpmpc-fit-hyperparameters: the GP hyperparameters of the paper's
// experiments learned from their demonstrations, against the hand-set ones.
//
// For the planar experiments (the built-in configurations planar-joint and
// planar-task) and the LASA shapes GShape, Angle, Trapezoid and PShape (the
// configuration of config/lasa-gshape.toml with the shape changed: the
// torque-cost setting with the observer, the demonstrations read in place
// from setup::default_lasa_directory()), per tracked output: σf and l as
// the skill sets them and as core::fit_hyperparameters fits them to the
// output's training data (noise variances and prior mean as given), the
// log marginal likelihood at each, and the optimiser's iterations. Then
// every skill in closed loop in process, once with the hand-set and once
// with the fitted values, and the figures the experiment runners report:
//   planar: RMSE against the demonstrated reference (per output, over the
//           whole run and, for planar-joint, over its low_steady region),
//           RMSE of the rates, mean and max |τ| (experiment/metrics.hpp);
//   LASA:   RMSE against the exemplar mean, goal error, max error / std,
//           mean |τ| (experiment/lasa_closed_loop.hpp).
//
//   gpmpc-fit-hyperparameters [--out FILE.md] [--json FILE] [--only NAME]...
//                             [--no-closed-loop] [--extra-starts K] [--max-iterations M]
//
// Writes the markdown report to --out (default docs/fitted-hyperparameters.md)
// and, with --json, every number to that file; progress goes to stderr.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "gpmpc/core/gp/hyperparameter_fit.hpp"
#include "gpmpc/core/gp/time_gp.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/experiment/lasa_closed_loop.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"
#include "gpmpc/experiment/report_text.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/setup/skill_from_demonstrations.hpp"

namespace {

namespace core = gpmpc::core;
namespace ex = gpmpc::experiment;
namespace setup = gpmpc::setup;
namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kProgram = "gpmpc-fit-hyperparameters";
const std::vector<std::string>& kPlanarNames = ex::reported_planar_experiments();

template <typename... Args>
void progress(const char* format, Args... args) {
  ex::print_progress(kProgram, format, args...);
}

struct OutputFit {
  std::string name;
  int samples = 0;
  core::GpSettings hand;
  core::HyperparameterFit fit;
  double fit_s = 0.0;
  std::string error;               // the fit failed: the hand-set values stay
  std::vector<std::string> bound;  // which bounds the fitted values lie on
  double target_rms = 0.0;         // RMS of the targets about the prior mean
  // RMS over the training times of the GP's posterior mean minus the
  // targets: how closely the GP follows the demonstrated mean.
  double mean_residual_hand = std::nan("");
  double mean_residual_fitted = std::nan("");
};

// One figure of merit of a closed-loop run: smaller is better for all of them.
struct Figure {
  std::string name;
  std::string unit;
  double hand = std::nan("");
  double fitted = std::nan("");
};

struct ExperimentReport {
  std::string name;
  std::string source;  // "builtin:planar-joint", the LASA configuration text's name
  std::vector<OutputFit> outputs;
  std::vector<Figure> figures;
  std::string error;  // the experiment could not be run
};

std::vector<std::string> bounds_hit(const core::GpSettings& s, const core::HyperparameterBounds& b) {
  std::vector<std::string> hit;
  if (s.sigma_f == b.min_sigma_f) hit.push_back("σf at its lower bound");
  if (s.sigma_f == b.max_sigma_f) hit.push_back("σf at its upper bound");
  if (s.length_scale_s == b.min_length_scale_s) hit.push_back("l at its lower bound");
  if (s.length_scale_s == b.max_length_scale_s) hit.push_back("l at its upper bound");
  return hit;
}

double posterior_mean_residual(const core::GpSettings& settings, const core::GpTrainingData& data) {
  const core::TimeGp gp(settings, data);
  const Eigen::Index n = static_cast<Eigen::Index>(data.times_s.size());
  const Eigen::VectorXd mean = gp.mean(Eigen::Map<const Eigen::VectorXd>(data.times_s.data(), n));
  return std::sqrt((mean - Eigen::Map<const Eigen::VectorXd>(data.targets.data(), n)).squaredNorm() /
                   static_cast<double>(n));
}

std::vector<OutputFit> fit_outputs(const std::string& experiment, const core::SkillSpec& spec,
                                   const core::HyperparameterFitOptions& options) {
  std::vector<OutputFit> fits;
  for (const core::OutputSpec& o : spec.outputs) {
    OutputFit f;
    f.name = o.name;
    f.samples = static_cast<int>(o.training.times_s.size());
    f.hand = o.gp;
    for (double y : o.training.targets) f.target_rms += (y - o.gp.prior_mean) * (y - o.gp.prior_mean);
    f.target_rms = std::sqrt(f.target_rms / std::max(1, f.samples));
    progress("%s: fitting %s (%d samples; hand-set sigma_f %g, l %g s)", experiment.c_str(), o.name.c_str(), f.samples,
             o.gp.sigma_f, o.gp.length_scale_s);
    const auto start = std::chrono::steady_clock::now();
    try {
      f.fit = core::fit_hyperparameters(o.gp, o.training, options);
      f.bound = bounds_hit(f.fit.settings, options.bounds);
      f.mean_residual_hand = posterior_mean_residual(o.gp, o.training);
      f.mean_residual_fitted = posterior_mean_residual(f.fit.settings, o.training);
    } catch (const core::SetupError& e) {
      f.error = e.what();
      f.fit.settings = o.gp;
      progress("%s: %s: the fit failed: %s", experiment.c_str(), o.name.c_str(), e.what());
    }
    f.fit_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (f.error.empty())
      progress("%s: %s: sigma_f %g, l %g s, log p %.3f -> %.3f, %d iterations, %d evaluations, %.1f s%s",
               experiment.c_str(), o.name.c_str(), f.fit.settings.sigma_f, f.fit.settings.length_scale_s,
               f.fit.initial_log_likelihood, f.fit.log_likelihood, f.fit.iterations, f.fit.evaluations, f.fit_s,
               f.bound.empty() ? "" : " (on a bound)");
    fits.push_back(f);
  }
  return fits;
}

core::SkillSpec with_fitted(core::SkillSpec spec, const std::vector<OutputFit>& fits) {
  for (std::size_t i = 0; i < spec.outputs.size(); ++i) spec.outputs[i].gp = fits[i].fit.settings;
  return spec;
}

double number(const json& j) { return j.is_number() ? j.get<double>() : std::nan(""); }

// The figures of one planar run, in a fixed order.
std::vector<std::pair<Figure, double>> planar_figures(const ex::Experiment& e, const ex::ClosedLoopRun& run) {
  const json s = ex::make_summary(e, run.table, &run);
  std::vector<std::pair<Figure, double>> out;
  const auto add = [&](const std::string& name, const std::string& unit, double value) {
    out.push_back({Figure{name, unit}, value});
  };
  if (s.contains("rmse_rad")) {
    for (const auto& o : e.spec.outputs) add("RMSE " + o.name + " (all)", "rad", number(s["rmse_rad"]["all"][o.name]));
    if (s["rmse_rad"].contains("low_steady"))
      for (const auto& o : e.spec.outputs)
        add("RMSE " + o.name + " (low_steady)", "rad", number(s["rmse_rad"]["low_steady"][o.name]));
    double squares = 0.0;
    for (const auto& o : e.spec.outputs) squares += std::pow(number(s["rmse_vel_radps"][o.name]), 2);
    add("RMSE of the rates (all outputs)", "rad/s", std::sqrt(squares / static_cast<double>(e.spec.outputs.size())));
  } else {
    add("RMSE position (norm)", "m", number(s["rmse_pos_m"]["norm"]));
    for (const auto& o : e.spec.outputs) add("RMSE " + o.name, "m", number(s["rmse_pos_m"][o.name]));
    add("RMSE velocity (norm)", "m/s", number(s["rmse_vel_mps"]["norm"]));
  }
  add("mean |τ|", "N·m", ex::mean_abs_tau_nm(run.table));
  add("max |τ|", "N·m", number(s["max_abs_tau"]));
  add("relaxed steps", "", number(s["relaxed_steps"]));
  add("fallback steps", "", number(s["fallback_steps"]));
  return out;
}

std::vector<std::pair<Figure, double>> lasa_figures(const ex::lasa::LasaRunMetrics& m) {
  return {{Figure{"RMSE to the exemplar mean", "m"}, m.rmse_m},
          {Figure{"RMSE velocity", "m/s"}, m.rmse_velocity_mps},
          {Figure{"goal error", "m"}, m.goal_error_m},
          {Figure{"max error / std", ""}, m.max_err_over_std},
          {Figure{"mean |τ|", "N·m"}, m.mean_abs_tau_nm},
          {Figure{"relaxed steps", ""}, static_cast<double>(m.relaxed_steps)},
          {Figure{"fallback steps", ""}, static_cast<double>(m.fallback_steps)}};
}

void merge_figures(ExperimentReport& r, const std::vector<std::pair<Figure, double>>& hand,
                   const std::vector<std::pair<Figure, double>>& fitted) {
  for (std::size_t i = 0; i < hand.size(); ++i) {
    Figure f = hand[i].first;
    f.hand = hand[i].second;
    f.fitted = fitted[i].second;
    r.figures.push_back(f);
  }
}

ExperimentReport planar_report(const std::string& name, const core::HyperparameterFitOptions& options,
                               bool closed_loop) {
  ExperimentReport r;
  r.name = name;
  const setup::SystemConfig config = setup::builtin_config(name);
  r.source = config.source;
  const ex::Experiment hand = ex::experiment_from_config(config);
  r.outputs = fit_outputs(name, hand.spec, options);
  if (!closed_loop) return r;
  ex::Experiment fitted = hand;
  fitted.spec = with_fitted(hand.spec, r.outputs);
  progress("%s: closed loop with the hand-set values", name.c_str());
  const ex::ClosedLoopRun hand_run = ex::run_closed_loop(hand);
  progress("%s: closed loop with the fitted values", name.c_str());
  const ex::ClosedLoopRun fitted_run = ex::run_closed_loop(fitted);
  merge_figures(r, planar_figures(hand, hand_run), planar_figures(fitted, fitted_run));
  return r;
}

ExperimentReport lasa_report(const std::string& shape, const core::HyperparameterFitOptions& options,
                             bool closed_loop) {
  ExperimentReport r;
  r.name = "lasa " + shape;
  r.source = "lasa-" + shape + ".toml (config/lasa-gshape.toml with lasa_shape = \"" + shape + "\")";
  const setup::SystemConfig config = setup::parse_config(ex::lasa_shape_config_text(shape), "lasa-" + shape + ".toml");
  r.outputs = fit_outputs(r.name, config.skill, options);
  if (!closed_loop) return r;
  const core::DemonstrationStatistics stats = setup::demonstration_statistics(config.demonstrations);
  const core::LasaWorkspaceMapping mapping = core::lasa_wam_mapping();
  progress("%s: closed loop with the hand-set values", r.name.c_str());
  const ex::lasa::LasaRunMetrics hand =
      ex::lasa::run_lasa_closed_loop(config.world, config.skill, stats, mapping, nullptr, config.run.hold_damping_nms);
  progress("%s: closed loop with the fitted values", r.name.c_str());
  const ex::lasa::LasaRunMetrics fitted = ex::lasa::run_lasa_closed_loop(
      config.world, with_fitted(config.skill, r.outputs), stats, mapping, nullptr, config.run.hold_damping_nms);
  merge_figures(r, lasa_figures(hand), lasa_figures(fitted));
  return r;
}

// ---- output ---------------------------------------------------------------

std::string change(const Figure& f) {
  if (std::isnan(f.hand) || std::isnan(f.fitted)) return "–";
  if (f.hand == f.fitted) return "same";
  if (f.hand == 0.0) return f.fitted > 0.0 ? "worse" : "better";
  const double percent = 100.0 * (f.fitted - f.hand) / std::abs(f.hand);
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%+.1f %% (%s)", percent, f.fitted > f.hand ? "worse" : "better");
  return buffer;
}

json to_json(const core::GpSettings& s) {
  return {{"sigma_f", s.sigma_f}, {"length_scale_s", s.length_scale_s}, {"prior_mean", s.prior_mean}};
}

json to_json(const std::vector<ExperimentReport>& reports, const core::HyperparameterFitOptions& options,
             const std::string& command) {
  json j;
  j["generated_by"] = command;
  j["options"] = {{"bounds",
                   {{"min_sigma_f", options.bounds.min_sigma_f},
                    {"max_sigma_f", options.bounds.max_sigma_f},
                    {"min_length_scale_s", options.bounds.min_length_scale_s},
                    {"max_length_scale_s", options.bounds.max_length_scale_s}}},
                  {"max_iterations", options.max_iterations},
                  {"extra_starts", options.extra_starts},
                  {"gradient_tolerance", options.gradient_tolerance}};
  j["experiments"] = json::array();
  for (const ExperimentReport& r : reports) {
    json e = {{"name", r.name}, {"source", r.source}};
    if (!r.error.empty()) e["error"] = r.error;
    e["outputs"] = json::array();
    for (const OutputFit& o : r.outputs) {
      json jo = {{"name", o.name}, {"samples", o.samples}, {"target_rms", o.target_rms}, {"hand_set", to_json(o.hand)}};
      if (!o.error.empty()) {
        jo["error"] = o.error;
      } else {
        jo["hand_set"]["log_likelihood"] = o.fit.initial_log_likelihood;
        jo["hand_set"]["mean_residual_rms"] = o.mean_residual_hand;
        jo["fitted"] = to_json(o.fit.settings);
        jo["fitted"]["log_likelihood"] = o.fit.log_likelihood;
        jo["fitted"]["mean_residual_rms"] = o.mean_residual_fitted;
        jo["iterations"] = o.fit.iterations;
        jo["evaluations"] = o.fit.evaluations;
        jo["converged"] = o.fit.converged;
        jo["at_bound"] = o.fit.at_bound;
        jo["bounds_hit"] = o.bound;
        jo["fit_s"] = o.fit_s;
      }
      e["outputs"].push_back(jo);
    }
    e["closed_loop"] = json::array();
    for (const Figure& f : r.figures)
      e["closed_loop"].push_back({{"figure", f.name},
                                  {"unit", f.unit},
                                  {"hand_set", std::isnan(f.hand) ? json(nullptr) : json(f.hand)},
                                  {"fitted", std::isnan(f.fitted) ? json(nullptr) : json(f.fitted)}});
    j["experiments"].push_back(e);
  }
  return j;
}

// The tracking figures that matter for "worse": errors, not counts or torques.
bool is_error_figure(const Figure& f) { return f.name.rfind("RMSE", 0) == 0 || f.name == "goal error"; }

std::string markdown(const std::vector<ExperimentReport>& reports, const core::HyperparameterFitOptions& options,
                     const std::string& command, bool closed_loop) {
  std::ostringstream md;
  const core::HyperparameterBounds& b = options.bounds;
  md << "# GP hyperparameters fitted to the demonstrations\n\n"
     << "Generated by `" << command << "` (the executable in build/bin/, the source\n"
     << "tools/fit/main.cpp), run in the project's folder. Do not edit by hand: run it again.\n\n"
     << "Each tracked output has one GP over time with the squared-exponential kernel\n"
     << "(core/gp/time_gp.hpp). Its signal std σf and length scale l are set by hand in the\n"
     << "skills. Here they are fitted to each output's training data by maximising the log marginal likelihood\n"
     << "log p(y | t) of the targets under K + D (`core::fit_hyperparameters`,\n"
     << "core/gp/hyperparameter_fit.hpp), D the data's noise variances and the prior mean\n"
     << "as the skill sets them, both fixed. Bounds: σf in [" << b.min_sigma_f << ", " << b.max_sigma_f << "], l in ["
     << b.min_length_scale_s << ", " << b.max_length_scale_s << "] s; starts: the hand-set values and "
     << options.extra_starts << " more spread log-uniformly over the bounds; at most " << options.max_iterations
     << " iterations per start; converged when the projected gradient in log parameters is at most "
     << options.gradient_tolerance << " · max(1, |log p|).\n\n"
     << "Experiments: the built-in configurations planar-joint and planar-task, and the LASA\n"
     << "shapes GShape, Angle, Trapezoid and PShape as config/lasa-gshape.toml configures\n"
     << "GShape (setting torque-cost, with the disturbance observer), the demonstrations read\n"
     << "in place from the LASA folder.\n\n";

  md << "## Hyperparameters\n\n"
     << "log p is the log marginal likelihood of the output's training data; \"iterations\" counts\n"
     << "the optimiser's iterations over all starts (evaluations: likelihood evaluations, one\n"
     << "Cholesky each). \"targets RMS\" is the RMS of the training targets about the prior mean\n"
     << "(the spread σf describes); \"mean − targets\" the RMS over the training times of the GP's\n"
     << "posterior mean minus the targets (how closely the GP the controller tracks follows the\n"
     << "demonstrated mean), with each set of values; both in the output's unit.\n\n"
     << "| experiment | output | samples | targets RMS | hand-set σf | hand-set l (s) | log p hand-set | "
        "mean − targets hand-set | fitted σf | fitted l (s) | log p fitted | mean − targets fitted | iterations | "
        "evaluations | note |\n"
     << "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n";
  std::vector<std::string> on_bound, not_converged, failed, further, constant;
  for (const ExperimentReport& r : reports) {
    if (!r.error.empty()) {
      md << "| " << r.name
         << " | – | – | – | – | – | – | – | – | – | – | – | – | – | not run: " << ex::markdown_cell(r.error) << " |\n";
      failed.push_back(r.name + ": " + r.error);
      continue;
    }
    for (const OutputFit& o : r.outputs) {
      md << "| " << r.name << " | " << o.name << " | " << o.samples << " | " << ex::format_or_dash("%.3g", o.target_rms)
         << " | " << ex::format_or_dash("%.4g", o.hand.sigma_f) << " | "
         << ex::format_or_dash("%.4g", o.hand.length_scale_s) << " | ";
      if (!o.error.empty()) {
        md << "– | – | – | – | – | – | – | – | fit failed: " << ex::markdown_cell(o.error) << " |\n";
        failed.push_back(r.name + " " + o.name + ": " + o.error);
        continue;
      }
      std::vector<std::string> notes = o.bound;
      if (!o.fit.converged) notes.push_back("not converged");
      md << ex::format_or_dash("%.2f", o.fit.initial_log_likelihood) << " | "
         << ex::format_or_dash("%.3g", o.mean_residual_hand) << " | "
         << ex::format_or_dash("%.4g", o.fit.settings.sigma_f) << " | "
         << ex::format_or_dash("%.4g", o.fit.settings.length_scale_s) << " | "
         << ex::format_or_dash("%.2f", o.fit.log_likelihood) << " | "
         << ex::format_or_dash("%.3g", o.mean_residual_fitted) << " | " << o.fit.iterations << " | "
         << o.fit.evaluations << " | " << ex::join_text(notes, "; ") << " |\n";
      if (!o.bound.empty()) on_bound.push_back(r.name + " " + o.name + " (" + ex::join_text(o.bound, ", ") + ")");
      if (!o.bound.empty() && o.target_rms == 0.0) constant.push_back(r.name + " " + o.name);
      if (!o.fit.converged) not_converged.push_back(r.name + " " + o.name);
      if (o.mean_residual_fitted > o.mean_residual_hand) further.push_back(r.name + " " + o.name);
    }
  }
  md << "\n";

  std::vector<std::string> worse, better;
  if (closed_loop) {
    md << "## Closed-loop tracking, hand-set against fitted\n\n"
       << "Each skill run once in process with each set of values (experiment/closed_loop.hpp:\n"
       << "the controller at 100 Hz against the simulated true arm, RK4 at 1 kHz), everything\n"
       << "else as configured. Planar: RMSE against the demonstrated reference over the whole\n"
       << "run (all) and, for planar-joint, over its low_steady region\n"
       << "(experiment/paper_experiments.hpp, experiment/metrics.hpp); the rates' RMSE is over all outputs together; "
          "mean |τ| over\n"
       << "the applied commands and the joints. LASA: the metrics of\n"
       << "experiment/lasa_closed_loop.hpp (RMSE of the tool point against the exemplar mean,\n"
       << "goal error after the skill and 1 s of settling, the largest error over the exemplar\n"
       << "std, mean |τ| over the skill and the joints). Smaller is better for every figure.\n\n"
       << "| experiment | figure | unit | hand-set | fitted | change |\n"
       << "|---|---|---|---:|---:|---|\n";
    for (const ExperimentReport& r : reports) {
      for (const Figure& f : r.figures) {
        md << "| " << r.name << " | " << ex::markdown_cell(f.name) << " | " << f.unit << " | "
           << ex::format_or_dash("%.4g", f.hand) << " | " << ex::format_or_dash("%.4g", f.fitted) << " | " << change(f)
           << " |\n";
        if (is_error_figure(f) && !std::isnan(f.hand) && !std::isnan(f.fitted)) {
          if (f.fitted > f.hand) worse.push_back(r.name + ": " + f.name);
          if (f.fitted < f.hand) better.push_back(r.name + ": " + f.name);
        }
      }
    }
    md << "\n";
  }

  md << "## What the numbers say\n\n";
  md << "- Fitted values on a bound: " << (on_bound.empty() ? "none" : ex::join_text(on_bound, "; ")) << ".\n";
  if (!constant.empty())
    md << "- Of these, the targets equal the prior mean at every sample (targets RMS 0): "
       << ex::join_text(constant, "; ")
       << ". There the likelihood rises as σf falls (K + D tends to D, the quadratic term is 0), so σf "
          "ends on its lower bound, and l, which then barely changes log p, ends where the optimiser leaves it; "
          "the GP mean is the prior mean with either set of values.\n";
  md << "- Fits that did not meet the gradient tolerance: "
     << (not_converged.empty() ? "none" : ex::join_text(not_converged, "; ")) << ".\n";
  if (!failed.empty()) md << "- Failed: " << ex::join_text(failed, "; ") << ".\n";
  md << "- Outputs whose fitted GP mean lies further from the demonstrated mean than the hand-set one's: "
     << (further.empty() ? "none" : ex::join_text(further, "; ")) << ".\n";
  if (closed_loop) {
    md << "- Tracking errors (RMSE, goal error) worse with the fitted values: "
       << (worse.empty() ? "none" : ex::join_text(worse, "; ")) << ".\n";
    md << "- Tracking errors better with the fitted values: " << (better.empty() ? "none" : ex::join_text(better, "; "))
       << ".\n";
  } else {
    md << "- The closed loop was not run (--no-closed-loop).\n";
  }
  md << "\nThe likelihood measures how well the GP explains the demonstrations, not how well the\n"
     << "controller tracks: a higher log p does not promise a smaller tracking error.\n";
  return md.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "gpmpc-fit-hyperparameters: GP hyperparameters fitted to the demonstrations of the paper's "
      "experiments, against the hand-set ones, with the closed-loop tracking of each"};
  std::string out = "docs/fitted-hyperparameters.md";
  std::string json_file;
  std::vector<std::string> only;
  bool closed_loop = true;
  core::HyperparameterFitOptions options;
  const std::vector<std::string> names = ex::reported_experiments();
  app.add_option("--out", out, "the markdown report")->capture_default_str();
  app.add_option("--json", json_file, "also every number as JSON into this file");
  app.add_option("--only", only, "only these experiments (repeatable)")->check(CLI::IsMember(names));
  app.add_flag("!--no-closed-loop", closed_loop, "fit only; do not run the skills");
  app.add_option("--extra-starts", options.extra_starts, "starts beyond the hand-set values")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  app.add_option("--max-iterations", options.max_iterations, "per start")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  CLI11_PARSE(app, argc, argv);

  const std::string command = ex::command_line_text(argc, argv);

  const auto selected = [&](const std::string& name) {
    return only.empty() || std::find(only.begin(), only.end(), name) != only.end();
  };
  std::vector<ExperimentReport> reports;
  bool ok = true;
  for (const std::string& name : names) {
    if (!selected(name)) continue;
    const bool planar = std::find(kPlanarNames.begin(), kPlanarNames.end(), name) != kPlanarNames.end();
    try {
      reports.push_back(planar ? planar_report(name, options, closed_loop) : lasa_report(name, options, closed_loop));
    } catch (const std::exception& e) {
      progress("%s: %s", name.c_str(), e.what());
      ExperimentReport r;
      r.name = planar ? name : "lasa " + name;
      r.error = e.what();
      reports.push_back(r);
      ok = false;
    }
  }

  const std::string text = markdown(reports, options, command, closed_loop);
  try {
    ex::write_text_file(out, text);
    progress("wrote %s", out.c_str());
    if (!json_file.empty()) {
      ex::write_text_file(json_file, to_json(reports, options, command).dump(2) + '\n');
      progress("wrote %s", json_file.c_str());
    }
  } catch (const std::exception& e) {
    progress("%s", e.what());
    return 1;
  }
  return ok ? 0 : 1;
}
