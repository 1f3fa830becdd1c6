// gpmpc-experiment: the paper's experiments in process (no LCM), one
// subcommand each. Every run writes DIR/summary.json, DIR/log.csv (columns
// in README.md) and PNG plots (plot_experiment.py).
//
//   gpmpc-experiment planar-joint --out DIR [--observer] [--no-plot]
//   gpmpc-experiment planar-task --out DIR
//   gpmpc-experiment planar-task-vel100 --out DIR
//   gpmpc-experiment planar-task --config FILE --out DIR   the configuration's skill (base planar-task)
//   gpmpc-experiment --config FILE --out DIR   the skill of a configuration of any base that runs in
//                                           process: planar, "demonstrations" (joint or task space, any
//                                           arm), "joint-waypoints"; lasa-wam4 has `lasa --config`
//   gpmpc-experiment all --out DIR          every experiment, with and without the observer
//   ... --engine ode                        any run in process, on the ODE plant (default rk4)
//   gpmpc-experiment summarise NAME --log CSV --out DIR   summary and plots from a record CSV
//   gpmpc-experiment summarise NAME --lcm-log LOG --out DIR   … from a daemon + sim lcm-logger log
//   gpmpc-experiment summarise --config FILE --lcm-log LOG --out DIR   … of a run of that configuration
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/experiment/lcm_log_records.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"
#include "gpmpc/experiment/python_scripts.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "command_delay_option.hpp"
#include "engine_option.hpp"
#include "lasa/lasa_command.hpp"

namespace {

namespace ex = gpmpc::experiment;
namespace fs = std::filesystem;

bool run_plotter(const std::vector<std::string>& arguments) {
  const std::string command = ex::python_command(GPMPC_EXPERIMENT_PLOT_SCRIPT, arguments);
  const int status = std::system(command.c_str());
  if (status != 0) std::fprintf(stderr, "gpmpc-experiment: plotting failed (%s)\n", command.c_str());
  return status == 0;
}

void write_summary(const nlohmann::json& summary, const fs::path& dir) {
  std::ofstream out(dir / "summary.json");
  out << summary.dump(2) << '\n';
  if (!out) throw std::runtime_error("cannot write " + (dir / "summary.json").string());
}

void print_headline(const nlohmann::json& s) {
  std::fprintf(stderr, "  %s%s: ", s["experiment"].get<std::string>().c_str(),
               s["observer"].get<bool>() ? " (observer)" : "");
  // A region the run does not reach (a skill shorter than 8 s) has no RMSE.
  const auto number = [](const nlohmann::json& v) { return v.is_number() ? v.get<double>() : std::nan(""); };
  if (s.contains("rmse_rad") && !s["rmse_rad"].contains("low_steady")) {
    // A skill of one's own: no regions, the whole run.
    std::fprintf(stderr, "RMSE");
    for (const auto& [name, value] : s["rmse_rad"]["all"].items())
      std::fprintf(stderr, " %s %.4f", name.c_str(), number(value));
    std::fprintf(stderr, " rad, max |tau| %.2f N m", number(s["max_abs_tau"]));
  } else if (s.contains("rmse_rad")) {
    const auto& steady = s["rmse_rad"]["low_steady"];
    std::fprintf(stderr, "low_steady RMSE q1 %.4f q2 %.4f rad, free-swing max |tau| %.3g N m", number(steady["q1"]),
                 number(steady["q2"]), number(s["free_swing_max_abs_tau"]));
  } else {
    std::fprintf(stderr, "RMSE pos %.4f m, vel %.4f m/s, max |tau| %.2f N m", number(s["rmse_pos_m"]["norm"]),
                 number(s["rmse_vel_mps"]["norm"]), number(s["max_abs_tau"]));
  }
  std::fprintf(stderr, ", step median %.0f us\n", number(s["step_us"]["median"]));
}

// What a summary made from an LCM log adds and leaves out: the log's
// contents, the daemon's counters, and the keys the protocol cannot fill.
void add_lcm_log_section(nlohmann::json& summary, const ex::LogRun& run, const std::string& path) {
  summary["source"] = "lcm-log";
  summary["lcm_log"] = {{"file", path},
                        {"events", run.events},
                        {"states", run.states},
                        {"state_republishes", run.state_republishes},
                        {"commands", run.commands},
                        {"statuses", run.statuses},
                        {"controller_steps", run.table.rows.size()},
                        {"safe_hold_steps", run.safe_hold_steps},
                        {"steps_after_skill", run.steps_after_skill},
                        {"lost_states", run.lost_states},
                        {"lost_commands", run.lost_commands},
                        {"lost_statuses", run.lost_statuses},
                        {"steps_without_state", run.steps_without_state},
                        {"undecodable_events", run.undecodable_events},
                        {"implausible_states", run.implausible_states},
                        {"other_channel_events", run.other_channel_events},
                        {"daemon_deadline_misses", run.deadline_misses},
                        {"daemon_states_rejected", run.states_rejected},
                        {"not_in_protocol", run.missing_fields}};
  // Filled from defaults, not measured: leave them out rather than report 0.
  summary.erase("max_slack");
  summary.erase("step_parts_us");
  summary["step_us_note"] = "the daemon's compute time per step, state in to command out (encoding included)";
}

// A configuration file for the experiment of a base: loaded (its warnings
// printed) and checked to start from that base; with no base, checked to
// be one experiment_from_config runs (any but the LASA base's). Throws
// ConfigError.
gpmpc::setup::SystemConfig load_experiment_config(const std::string& file, const std::string& base) {
  gpmpc::setup::SystemConfig config = gpmpc::setup::load_config(file);
  for (const auto& w : config.warnings)
    std::fprintf(stderr, "gpmpc-experiment: warning: %s: %s\n", file.c_str(), w.c_str());
  if (base.empty()) {
    if (config.from_demonstrations)
      throw gpmpc::setup::ConfigError(file + ": [skill] base = \"" + config.skill_base +
                                      "\" runs with its own experiment: gpmpc-experiment lasa --config " + file);
    return config;
  }
  const auto names = ex::paper_experiment_names();
  if (std::find(names.begin(), names.end(), config.skill_base) == names.end()) {
    const std::string hint = config.from_demonstrations ? "; run it with gpmpc-experiment lasa --config"
                                                        : "; run it with gpmpc-experiment --config (no subcommand)";
    throw gpmpc::setup::ConfigError(file + ": [skill] base = \"" + config.skill_base +
                                    "\" is not a planar experiment (planar-joint, planar-task, "
                                    "planar-task-vel100)" +
                                    hint);
  }
  if (!base.empty() && config.skill_base != base)
    throw gpmpc::setup::ConfigError(file + ": [skill] base = \"" + config.skill_base + "\", not \"" + base +
                                    "\"; run it with gpmpc-experiment " + config.skill_base + " --config");
  return config;
}

// One experiment into dir: loop, CSV, summary, plots.
bool run_one(const ex::Experiment& e, const fs::path& dir, bool plot, int command_delay_substeps) {
  fs::create_directories(dir);
  std::fprintf(stderr, "gpmpc-experiment: %s%s%s -> %s\n", e.name.c_str(),
               e.spec.disturbance_observer ? " (observer)" : "",
               e.world.plant == gpmpc::core::PlantEngine::kOde ? " on the ODE plant" : "", dir.string().c_str());
  ex::ClosedLoopOptions options;
  options.command_delay_substeps = command_delay_substeps;
  options.progress = [](int step, int steps) {
    std::fprintf(stderr, "\r  step %d / %d", step + 1, steps);
    if (step + 1 == steps) std::fprintf(stderr, "\n");
  };
  const ex::ClosedLoopRun run = ex::run_closed_loop(e, options);
  ex::write_csv(run.table, (dir / "log.csv").string());
  if (run.adaptive.enabled) ex::write_adaptive_csv(run.adaptive, (dir / "adaptive.csv").string());
  const nlohmann::json summary = ex::make_summary(e, run.table, &run);
  write_summary(summary, dir);
  print_headline(summary);
  return !plot || run_plotter({dir.string()});
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "gpmpc-experiment: the paper's experiments, or a configuration's skill, in closed loop against the "
      "simulated arm, in process"};
  app.require_subcommand(0, 1);

  struct Common {
    std::string out;
    bool observer = false;
    bool plot = true;
    std::string config;
    int command_delay_substeps = 0;
    std::string engine;  // empty: the experiment's plant (rk4)
  };
  std::vector<std::pair<CLI::App*, std::string>> single;
  std::vector<std::unique_ptr<Common>> commons;
  const auto add_common = [&](CLI::App* sub, bool with_observer, bool runs_loop) {
    commons.push_back(std::make_unique<Common>());
    Common* c = commons.back().get();
    sub->add_option("--out", c->out, "output folder (created)")->required();
    sub->add_flag("!--no-plot", c->plot, "write summary.json and log.csv only");
    if (runs_loop) {
      ex::add_command_delay_option(sub, c->command_delay_substeps);
      ex::add_engine_option(sub, c->engine);
    }
    if (with_observer) {
      auto* observer =
          sub->add_flag("--observer", c->observer, "with the disturbance observer (offset-free; beyond the paper)");
      sub->add_option("--config", c->config,
                      "a configuration file (config/README.md) of this experiment's base, run as configured")
          ->excludes(observer);
    }
    return c;
  };
  std::vector<Common*> single_options;
  for (const gpmpc::setup::BuiltinSkill& skill : gpmpc::setup::builtin_skills()) {
    const std::string name = skill.name;
    CLI::App* sub = app.add_subcommand(name, std::string("paper ") + skill.description);
    single.emplace_back(sub, name);
    single_options.push_back(add_common(sub, true, true));
  }
  CLI::App* all = app.add_subcommand("all",
                                     "every experiment, without and with the disturbance observer, "
                                     "into OUT/NAME and OUT/NAME-observer, plus comparison plots");
  Common* all_options = add_common(all, false, true);

  CLI::App* summarise = app.add_subcommand("summarise",
                                           "summary.json, log.csv and plots from a record CSV (README.md) "
                                           "or from an lcm-logger log of a daemon + sim run");
  Common* summarise_options = add_common(summarise, true, false);
  std::string summarise_name, summarise_log, summarise_lcm_log;
  ex::LcmChannels summarise_channels;
  summarise->add_option("experiment", summarise_name, "the experiment the log is of (or the base of --config)")
      ->check(CLI::IsMember(ex::paper_experiment_names()));
  auto* csv_option = summarise->add_option("--log", summarise_log, "record CSV")->check(CLI::ExistingFile);
  auto* lcm_option = summarise->add_option("--lcm-log", summarise_lcm_log, "lcm-logger log of a daemon + sim run")
                         ->check(CLI::ExistingFile)
                         ->excludes(csv_option);
  auto* state_channel =
      summarise->add_option("--state-channel", summarise_channels.state, "arm_state_t channel (default: --config's)")
          ->capture_default_str();
  auto* command_channel =
      summarise->add_option("--command-channel", summarise_channels.command, "arm_command_t channel")
          ->capture_default_str();
  auto* status_channel =
      summarise->add_option("--status-channel", summarise_channels.status, "controller_status_t channel")
          ->capture_default_str();
  summarise->callback([csv_option, lcm_option, summarise_options, &summarise_name] {
    if (csv_option->count() + lcm_option->count() != 1) throw CLI::RequiredError("--log or --lcm-log");
    if (summarise_name.empty() && summarise_options->config.empty()) throw CLI::RequiredError("experiment or --config");
  });

  // The LASA handwriting shapes on the WAM; runs from its own callback.
  gpmpc::experiment::lasa::add_lasa_subcommand(app);

  // No subcommand: a configuration of any base that runs in process
  // (a planar one, "demonstrations", "joint-waypoints"), as configured.
  Common own;
  app.add_option("--config", own.config,
                 "without a subcommand: a configuration file (config/README.md) of any base but lasa-wam4, run as "
                 "configured")
      ->check(CLI::ExistingFile);
  app.add_option("--out", own.out, "without a subcommand: output folder (created)");
  app.add_flag("!--no-plot", own.plot, "write summary.json and log.csv only");
  ex::add_command_delay_option(&app, own.command_delay_substeps);
  ex::add_engine_option(&app, own.engine);

  CLI11_PARSE(app, argc, argv);
  if (app.get_subcommands().empty() && (own.config.empty() || own.out.empty())) {
    std::fprintf(stderr, "gpmpc-experiment: give a subcommand, or --config FILE --out DIR\n%s", app.help().c_str());
    return 2;
  }

  try {
    if (app.get_subcommands().empty()) {
      const gpmpc::setup::SystemConfig config = load_experiment_config(own.config, "");
      ex::Experiment e;
      try {
        e = ex::experiment_from_config(config);
      } catch (const std::invalid_argument& error) {
        throw gpmpc::setup::ConfigError(error.what());
      }
      if (const auto plant = ex::engine_choice(own.engine)) e.world.plant = *plant;
      return run_one(e, own.out, own.plot, own.command_delay_substeps) ? 0 : 1;
    }
    for (std::size_t i = 0; i < single.size(); ++i) {
      if (!single[i].first->parsed()) continue;
      const Common& c = *single_options[i];
      ex::Experiment e = c.config.empty()
                             ? ex::paper_experiment(single[i].second, c.observer)
                             : ex::experiment_from_config(load_experiment_config(c.config, single[i].second));
      if (const auto plant = ex::engine_choice(c.engine)) e.world.plant = *plant;
      return run_one(e, c.out, c.plot, c.command_delay_substeps) ? 0 : 1;
    }
    if (all->parsed()) {
      bool ok = true;
      const fs::path root = all_options->out;
      for (bool observer : {false, true})
        for (const std::string& name : ex::paper_experiment_names()) {
          ex::Experiment e = ex::paper_experiment(name, observer);
          if (const auto plant = ex::engine_choice(all_options->engine)) e.world.plant = *plant;
          ok = run_one(e, root / (observer ? name + "-observer" : name), all_options->plot,
                       all_options->command_delay_substeps) &&
               ok;
        }
      if (all_options->plot) {
        ok = run_plotter({"--compare", (root / "planar-task").string(), (root / "planar-task-vel100").string(), "--out",
                          (root / "planar-task-comparison.png").string()}) &&
             ok;
        ok = run_plotter({"--compare", (root / "planar-joint").string(), (root / "planar-joint-observer").string(),
                          "--out", (root / "planar-joint-observer-comparison.png").string()}) &&
             ok;
      }
      return ok ? 0 : 1;
    }
    if (summarise->parsed()) {
      const std::string& config_file = summarise_options->config;
      ex::Experiment e;
      if (config_file.empty()) {
        e = ex::paper_experiment(summarise_name, summarise_options->observer);
      } else {
        const gpmpc::setup::SystemConfig config = load_experiment_config(config_file, summarise_name);
        e = ex::experiment_from_config(config);
        // The log is on the channels the configuration gave the programs, unless told otherwise.
        if (state_channel->count() == 0) summarise_channels.state = config.run.state_channel;
        if (command_channel->count() == 0) summarise_channels.command = config.run.command_channel;
        if (status_channel->count() == 0) summarise_channels.status = config.run.status_channel;
      }
      const bool from_lcm = !summarise_lcm_log.empty();
      ex::LogRun log_run;
      if (from_lcm) {
        log_run = ex::read_lcm_log(summarise_lcm_log, e.world, e.spec, summarise_channels);
      } else {
        log_run.table = ex::read_csv_file(summarise_log);
        if (log_run.table.num_joints != gpmpc::core::joint_count(e.spec.model) ||
            log_run.table.num_outputs() != static_cast<int>(e.spec.outputs.size()))
          throw std::runtime_error(summarise_log + " does not have the shape of " + e.name);
      }
      ex::RecordTable& table = log_run.table;
      ex::fill_reference(e, table);
      const fs::path dir = summarise_options->out;
      fs::create_directories(dir);
      if (from_lcm || fs::absolute(dir / "log.csv") != fs::absolute(summarise_log))
        ex::write_csv(table, (dir / "log.csv").string());
      nlohmann::json summary = ex::make_summary(e, table);
      if (from_lcm) {
        add_lcm_log_section(summary, log_run, summarise_lcm_log);
        if (log_run.lost_states + log_run.lost_commands + log_run.lost_statuses > 0)
          std::fprintf(stderr,
                       "gpmpc-experiment: warning: the log lost %lld states, %lld commands and %lld statuses "
                       "(the recorder fell behind); the summary covers the steps it holds\n",
                       static_cast<long long>(log_run.lost_states), static_cast<long long>(log_run.lost_commands),
                       static_cast<long long>(log_run.lost_statuses));
      }
      write_summary(summary, dir);
      print_headline(summary);
      return !summarise_options->plot || run_plotter({dir.string()}) ? 0 : 1;
    }
  } catch (const gpmpc::setup::ConfigError& e) {
    std::fprintf(stderr, "gpmpc-experiment: error: %s\n", e.what());
    return 2;
  } catch (const gpmpc::core::SetupError& e) {
    std::fprintf(stderr, "gpmpc-experiment: set-up failed: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gpmpc-experiment: %s\n", e.what());
    return 1;
  }
  return 0;
}
