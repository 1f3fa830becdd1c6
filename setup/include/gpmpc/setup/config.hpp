// The system configuration: the skill the controller runs and the process
// settings shared by the daemon and the simulator (LCM URL, channels,
// timeouts, the damped hold). Start-up code: reading it may read files
// (demonstrations), allocate and throw.
//
// A configuration is either built in (by name) or read from a TOML file
// whose schema config/README.md documents. A file starts from a built-in
// skill ([skill] base = "...") and overrides its fields; unknown keys are
// errors, so that a typo never passes silently. Loading validates the
// skill with core::validate; building the controller (training the GPs) is
// the daemon's start-up work.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "gpmpc/core/model/damped_hold.hpp"
#include "gpmpc/core/skill/demonstration_skill.hpp"
#include "gpmpc/core/skill/demonstration_statistics.hpp"
#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/waypoint_skill.hpp"
#include "gpmpc/core/skill/world.hpp"
#include "gpmpc/lcm/protocol.hpp"

namespace gpmpc::setup {

// Process-level settings, not the skill.
// The longest timeout or time allowance a configuration may set, s
// ([run] command_timeout_s, state_timeout_periods in seconds,
// max_time_jump_s): a link dead for longer must not go unnoticed.
inline constexpr double kMaxTimeoutS = 10.0;

// Why an LCM URL is not one the project drives an arm over, or empty when
// it is: udpm:// and memq:// only (a file:// log cannot answer states;
// replay one with lcm-logplayer, which publishes on udpm).
std::string control_lcm_url_problem(const std::string& url);

struct RunConfig {
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  std::string state_channel = protocol::kStateChannel;
  std::string command_channel = protocol::kCommandChannel;
  std::string status_channel = protocol::kStatusChannel;
  double command_timeout_s = 0.05;                         // sim: damped hold when commands stop this long
  double state_timeout_periods = 3;                        // daemon watchdog, in control periods
  double hold_damping_nms = core::kDefaultHoldDampingNms;  // K_d of every hold (core/model/damped_hold.hpp), N·m·s/rad

  // Daemon: what a state may hold before it is rejected as absurd.
  double max_abs_position_rad = 100.0;
  double max_abs_velocity_radps = 100.0;
  // Daemon: how far a state's utime may run ahead of the previous accepted
  // one's plus its seq step times the period, s (and it may never go back).
  double max_time_jump_s = 1.0;

  // Daemon: joints without end stops, per joint (empty: none). Their
  // measured angle is taken modulo 2π, into the half-open turn around the
  // skill's start angle, before it is checked or used.
  std::vector<bool> continuous_joints;

  // The bus key's file (message_key.hpp), as written and as read (relative
  // to the configuration's folder); empty: no key, the bus is trusted.
  std::string key_file;
  std::string resolved_key_file;
};

// A skill learned from demonstrations, with a [demonstrations] table:
// [skill] base = "lasa-wam4", the LASA skill of the 4-dof WAM
// (core::lasa_wam_skill), or base = "demonstrations", a joint- or
// task-space skill of any arm (core::demonstration_skill,
// docs/demonstrations.md), built from the demonstrations' statistics.
struct DemonstrationsConfig {
  std::string lasa_shape;     // a LASA shape, read in place from default_lasa_directory()
  std::string file;           // or a file as written: .mat (LASA layout) or .csv (demonstration_readers.hpp)
  std::string resolved_file;  // the file read (file relative to the configuration's folder)
  core::TimeAlignment alignment = core::TimeAlignment::kNormalised;
  // lasa-wam4 only.
  core::LasaRun lasa_run = core::LasaRun::kTorqueCost;
  bool disturbance_observer = true;  // LasaSetting's; [skill.observer] may still override it
  // "demonstrations" only: the space, units, floors and placement in force
  // (the written values or the defaults), the unit's name ("rad", "deg",
  // "m", "mm"; empty: scale_m_per_unit was given) and the demonstrations'
  // coordinate count.
  core::DemonstrationSkillSettings settings;
  std::string position_unit;
  int coordinates = 0;
};

// One output's GP hyperparameters fitted to its training data ([skill.gp]
// fit, core::fit_hyperparameters): from the configured values to the fitted.
struct GpFitRecord {
  std::string output;
  double initial_sigma_f = 0.0, initial_length_scale_s = 0.0;
  double sigma_f = 0.0, length_scale_s = 0.0;
  double initial_log_likelihood = 0.0, log_likelihood = 0.0;
  int iterations = 0;
  bool converged = false;
  bool at_bound = false;
};

inline constexpr const char* kLasaWamBase = "lasa-wam4";
// The base of a skill of any arm learned from demonstrations
// ([demonstrations] with space = "joint" or "task",
// core/skill/demonstration_skill.hpp).
inline constexpr const char* kDemonstrationsBase = "demonstrations";
// The base of a joint-space skill of any arm, written as waypoints
// ([skill.waypoints], core/skill/waypoint_skill.hpp).
inline constexpr const char* kJointWaypointsBase = "joint-waypoints";

// [skill] arm, tool_link, tool_offset_m: which arm the skill runs on.
struct ArmConfig {
  std::string arm;                    // as written: "planar2", "wam4", or an arm file (.urdf); empty: the base's
  std::string resolved_file;          // the arm file read (relative to the configuration's folder)
  std::string tool_link;              // the tool's link in the file; empty: the chain's leaf
  std::vector<double> tool_offset_m;  // 3 entries in tool_link's frame; empty: its origin
};

struct SystemConfig {
  // The world the skill runs in (the true arm, the simulator's step and
  // friction, the model error): the simulator's and the experiments'. The
  // daemon uses only `skill`, whose model is derived from it.
  core::World world;
  core::SkillSpec skill;
  RunConfig run;
  std::string source = "builtin:planar-joint";  // "builtin:<name>" or the file path
  std::string skill_base = "planar-joint";      // the built-in skill the file started from
  bool from_demonstrations = false;             // skill_base is kLasaWamBase
  // [skill.limits] beyond_actuator_limits: torque limits above the arm's
  // actuators (core::actuator_torque_limit_nm) are meant.
  bool beyond_actuator_limits = false;
  DemonstrationsConfig demonstrations;
  ArmConfig arm;
  // kJointWaypointsBase: the skill's waypoints.
  core::JointWaypoints waypoints;
  // The outputs whose sigma_f and length_scale_s were fitted to the data
  // ([skill.gp] fit), in output order; to_toml writes the fitted values.
  std::vector<GpFitRecord> gp_fits;
  // planar-task bases ([skill.placement]): where the printed path and its
  // limits are put relative to the arm's base; the skill is built with it.
  core::PlanarTaskPlacement placement;
  // What loads but is probably not meant (a start state outside the
  // limits), one sentence each; the programs print them after the source.
  std::vector<std::string> warnings;
};

// The start state's positions outside the joint limits, and its tool point
// (true kinematics) or joint outputs outside the output limits, one
// sentence each; empty when the start is within every limit.
std::vector<std::string> start_state_warnings(const core::World& world, const core::SkillSpec& skill);

// What a configuration warns about: the start state's warnings, then the
// controller's (the adaptive model together with the disturbance
// observer, which compensate the same model error and can interfere).
std::vector<std::string> config_warnings(const core::World& world, const core::SkillSpec& skill);

// Every load or lookup failure. The message names the file (or the
// built-in name), the key or line, and the expected form.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& what) : std::runtime_error(what) {}
};

// A well-formed configuration that names a file this machine does not
// have (a demonstration file): a sweep plans such a run anyway, since the
// file may exist where the run executes.
class MissingInputError : public ConfigError {
 public:
  explicit MissingInputError(const std::string& what) : ConfigError(what) {}
};

inline constexpr int kConfigVersion = 1;

// Loads a TOML file; throws ConfigError, also for a horizon the controller
// is not built for (core::controller_shape_built).
SystemConfig load_config(const std::string& path);

// Parses TOML text as if read from a file called source_name (tests, and
// configurations embedded in other files); throws ConfigError.
SystemConfig parse_config(const std::string& toml_text, const std::string& source_name);

// The effective configuration as TOML text in the file schema: loading it
// again gives the same configuration (logged once at start-up; also
// `gpmpc-daemon --print-config`). GP settings that differ between outputs
// are written per output; the warnings come first, as comments.
std::string to_toml(const SystemConfig& config);

}  // namespace gpmpc::setup
