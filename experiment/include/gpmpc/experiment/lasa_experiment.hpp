// The LASA experiment (`gpmpc-experiment lasa`): the LASA handwriting shapes imitated by the
// 4-dof WAM in task space (Joukov & Kulić, section IV.B, Table I, Fig. 5).
//
// Per shape: the demonstrations read in place (gpmpc/setup/demonstration_readers.hpp), their
// statistics on a common time axis, the variance the time normalisation and
// the DTW alignment remove, the workspace mapping's reachability, and the
// five settings (zero torque cost, torque cost, torque cost with velocity
// ×10, and the constrained shape with the default weights and with the
// velocity cost ×100 near the limit) each with and without the disturbance
// observer.
// Writes, under --out:
//   <Shape>/summary.json          every metric of every run
//   <Shape>/<setting>.csv         the trace of each run (…-no-observer.csv)
//   <Shape>/demonstrations.csv    the aligned demos, mapped (for the plots)
//   <Shape>/path.png, gp.png      the 2-D path against the demos; the GP
//                                 mean ± 2σ per axis with the tracked path
//   <Shape>/fig5.png              the two constrained runs (…-no-observer.png)
//   summary.json, table.md        all shapes; Table I, Fig. 5 and the claims
// With --config FILE (one setting of a configuration, as the daemon runs
// it) and optionally --lcm-log LOG (summarise a daemon + sim run of it).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/setup/config.hpp"

namespace gpmpc::experiment::lasa {

struct LasaExperimentOptions {
  std::vector<std::string> shapes;  // empty with all = false: none
  bool all = false;
  std::filesystem::path lasa_dir;  // empty: the default folder
  std::filesystem::path out_dir = "out/lasa";
  core::TimeAlignment alignment = core::TimeAlignment::kNormalised;
  bool plot = true;
  std::filesystem::path plot_script;  // tools/experiment/lasa/plot_lasa.py; empty: no plots
  bool without_observer = true;       // also run every setting without it
  double joint_velocity_damping = core::kLasaJointVelocityDamping;
  double normal_std_m = core::kLasaNormalStdM;        // the normal axis' prescribed noise std
  int command_delay_substeps = 0;                     // ClosedLoopOptions::command_delay_substeps
  core::PlantEngine plant = core::PlantEngine::kRk4;  // the simulated arm's plant
};

// Returns the process exit code (0, or 1 when a shape could not be run).
int run_lasa_experiment(const LasaExperimentOptions& options);

// One setting from a configuration file (the daemon's and the simulator's):
// run in process, or, with lcm_log, summarised from a daemon + sim run's
// lcm-logger log, into out_dir: summary.json (the same metrics), the trace
// CSV, demonstrations.csv and the plots. Returns the exit code (2: the
// configuration is invalid or not a LASA skill).
struct LasaConfigRun {
  std::filesystem::path config_file;
  std::filesystem::path lcm_log;  // empty: in process
  std::filesystem::path out_dir = "out/lasa";
  bool plot = true;
  std::filesystem::path plot_script;       // as in LasaExperimentOptions
  int command_delay_substeps = 0;          // in process only
  std::optional<core::PlantEngine> plant;  // in process: the plant, instead of the configuration's
};
int run_lasa_config(const LasaConfigRun& run);

// The batch's all-shapes summary.json (each shape's summary with its
// failed_claims) and table.md (Table I, Fig. 5, the claims) in out_dir,
// made from per-shape summaries alone (run_lasa_experiment's <Shape>/
// summary.json, or those regrouped from a sweep's runs); a shape summary
// with "error" is a shape that could not be run.
void write_lasa_batch(const std::filesystem::path& out_dir, const std::vector<nlohmann::json>& shape_summaries);

// What every per-shape summary says of a configuration's demonstrations
// before its runs (the statistics, the variance the time axis removes, the
// mapping, its reachability, the constrained runs' limit): the keys
// run_lasa_experiment writes once per shape. Reads the demonstrations;
// throws setup::ConfigError, or std::invalid_argument for a configuration
// not learned from demonstrations.
nlohmann::json lasa_shape_description(const setup::SystemConfig& config);

// One-setting summaries (run_lasa_config's) regrouped by shape into the
// per-shape summaries run_lasa_experiment writes: each shape's
// description once (describe(i), called for the first summary i of each
// shape, e.g. lasa_shape_description of its configuration), its settings
// under runs. Throws std::invalid_argument when they do not regroup: a
// summary of another kind, two runs of one shape and setting, or runs of
// one shape that differ in more than the setting and the observer.
std::vector<nlohmann::json> shape_summaries_from_settings(const std::vector<nlohmann::json>& settings,
                                                          const std::function<nlohmann::json(std::size_t)>& describe);

}  // namespace gpmpc::experiment::lasa
