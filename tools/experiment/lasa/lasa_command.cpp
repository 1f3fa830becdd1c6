#include "lasa_command.hpp"

#include <memory>
#include <string>

#include "command_delay_option.hpp"
#include "engine_option.hpp"
#include "gpmpc/experiment/lasa_experiment.hpp"

namespace gpmpc::experiment::lasa {

void add_lasa_subcommand(CLI::App& app) {
  auto options = std::make_shared<LasaExperimentOptions>();
  auto alignment = std::make_shared<std::string>("normalised");
  auto engine = std::make_shared<std::string>();
  CLI::App* sub = app.add_subcommand("lasa", "LASA handwriting shapes imitated by the 4-dof WAM (paper IV.B)");
  sub->add_option("--shape", options->shapes, "shape name (file stem in the LASA folder), repeatable");
  sub->add_flag("--all", options->all, "every shape in the LASA folder");
  sub->add_option("--out", options->out_dir, "output folder")->capture_default_str();
  sub->add_option("--lasa-dir", options->lasa_dir,
                  "folder of the LASA .mat files (default: $GPMPC_LASA_DIR or the built-in path)");
  sub->add_option("--alignment", *alignment, "time axis of the GP's statistics: normalised (the paper) or dtw")
      ->check(CLI::IsMember({"normalised", "dtw"}))
      ->capture_default_str();
  sub->add_option("--null-space-damping", options->joint_velocity_damping,
                  "joint-velocity (null-space) damping weight, 1/(rad/s)^2")
      ->capture_default_str();
  sub->add_option("--normal-std", options->normal_std_m,
                  "noise std of the plane's normal axis, m (the paper's \"variance of 1e-3\" read as a std)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  add_command_delay_option(sub, options->command_delay_substeps);
  add_engine_option(sub, *engine);
  sub->add_flag("!--no-plot", options->plot, "write JSON, CSV and the table only");
  sub->add_flag("!--observer-only", options->without_observer, "skip the runs without the disturbance observer");
  auto config_run = std::make_shared<LasaConfigRun>();
  auto* config_option =
      sub->add_option("--config", config_run->config_file,
                      "one setting from a configuration file ([skill] base = \"lasa-wam4\"), in process, or "
                      "with --lcm-log summarised from a daemon + sim run of it")
          ->check(CLI::ExistingFile);
  sub->add_option("--lcm-log", config_run->lcm_log, "lcm-logger log of a daemon + sim run of --config")
      ->check(CLI::ExistingFile)
      ->needs(config_option);
  options->plot_script = GPMPC_LASA_PLOT_SCRIPT;
  sub->callback([options, alignment, engine, config_run, config_option]() {
    const std::optional<core::PlantEngine> plant = engine_choice(*engine);
    if (config_option->count() > 0) {
      if (!options->shapes.empty() || options->all)
        throw CLI::ValidationError("--config", "excludes --shape and --all");
      if (options->command_delay_substeps != 0 && !config_run->lcm_log.empty())
        throw CLI::ValidationError("--command-delay-substeps", "applies to runs in process, not to --lcm-log");
      config_run->out_dir = options->out_dir;
      config_run->command_delay_substeps = options->command_delay_substeps;
      if (plant && !config_run->lcm_log.empty())
        throw CLI::ValidationError("--engine", "applies to runs in process, not to --lcm-log");
      config_run->plant = plant;
      config_run->plot = options->plot;
      config_run->plot_script = options->plot_script;
      const int code = run_lasa_config(*config_run);
      if (code != 0) throw CLI::RuntimeError(code);
      return;
    }
    if (plant) options->plant = *plant;
    options->alignment =
        *alignment == "dtw" ? core::TimeAlignment::kDynamicTimeWarping : core::TimeAlignment::kNormalised;
    const int code = run_lasa_experiment(*options);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace gpmpc::experiment::lasa
