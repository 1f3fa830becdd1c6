// The paper's planar experiments (Joukov & Kulić, IV.A), and the skills of
// one's own that run in process (bases "demonstrations" and
// "joint-waypoints"), as Experiments: a configuration's skill, the
// reference of its base, what is measured, and a description of every
// choice for summary.json. The built-in experiments are the built-in
// configurations of the same names.
#pragma once

#include <string>
#include <vector>

#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/setup/config.hpp"

namespace gpmpc::experiment {

// The experiment a configuration runs in process, as configured: the skill
// (named as the configuration names it), the reference it imitates, the
// limits, horizon, period and torque limits the metrics check, and the
// controller and simulator settings the description reports, all taken
// from the configuration's skill. The reference by base:
//   planar-joint, planar-task, planar-task-vel100: the demonstrated
//     reference of the base (the paper's eq. (26));
//   "demonstrations" (joint or task space, any arm): the demonstrations'
//     mean per output, the skill's GP training targets, linear between
//     their samples and held outside them (their std, the GP noise, is in
//     the description); the whole run is measured, no regions;
//   "joint-waypoints": the waypoint path (core::waypoint_path).
// Throws std::invalid_argument naming the base for any other base (the
// LASA base runs with lasa_experiment).
Experiment experiment_from_config(const setup::SystemConfig& config);

// planar-joint (IV.A.1): regions static [0, 2), middle [2, 4), low [4, 8],
// low_steady [5, 8] s; joint errors wrapped to (−π, π].
// The paper's experiments the tools' reports cover: its planar
// configurations and the four LASA shapes it names, and a LASA shape's
// configuration as config/lasa-gshape.toml gives GShape's.
const std::vector<std::string>& reported_planar_experiments();
const std::vector<std::string>& reported_lasa_shapes();
std::vector<std::string> reported_experiments();  // the planar ones, then the shapes
std::string lasa_shape_config_text(const std::string& shape);

Experiment planar_joint_experiment(bool disturbance_observer);

// planar-task (velocity_weight = 1) and planar-task-vel100 (100, the GP
// velocity cost ×100 for the whole run) (IV.A.2): the path and its y/z
// limits scaled by ½ about the origin.
Experiment planar_task_experiment(double velocity_weight, bool disturbance_observer);

// By name: "planar-joint", "planar-task", "planar-task-vel100". Throws
// std::invalid_argument for any other.
Experiment paper_experiment(const std::string& name, bool disturbance_observer);
std::vector<std::string> paper_experiment_names();

// Of the planar-task reference, placed by `placement` and sampled on the
// skill's control grid: the fractions within the arm's reach
// (|p| ≤ l1 + l2), inside the skill's output limits and its joint limits on
// the start's elbow branch (q2 ≥ 0), and both; also for the path as printed
// (unscaled) with the base at the origin.
nlohmann::json planar_task_reachability(const core::World& world, const core::SkillSpec& spec,
                                        const core::PlanarTaskPlacement& placement = {});

}  // namespace gpmpc::experiment
