// The per-step record table of a closed-loop run, and its CSV form.
//
// One row per control step: the measured state the controller saw, the
// torque it applied, the tracked outputs of the TRUE arm, the demonstrated
// reference, the GP's statistics at that time, and what the controller
// reported (QP status, relaxation, fallback, timing). The in-process runner
// (closed_loop.hpp) fills it; a converter from a daemon+sim LCM log fills
// the same table, and both then use metrics.hpp and the CSV writer, so that
// the two give the same summary.json, CSV and plots. The columns are
// documented in tools/experiment/README.md.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"

namespace gpmpc::experiment {

struct StepRecord {
  int step = 0;                      // control step k
  double t_s = 0.0;                  // skill time t_k = k Δt
  Eigen::VectorXd q_rad, qd_radps;   // nq, measured state fed to the controller
  Eigen::VectorXd tau_nm;            // nq, the command for [t_k, t_k + Δt) (acting from substep d)
  Eigen::VectorXd y, yd;             // ny, true outputs and rates (rad, rad/s or m, m/s)
  Eigen::VectorXd y_ref, yd_ref;     // ny, the demonstrated reference and its rate
  Eigen::VectorXd gp_mean, gp_std;   // ny, GP posterior (latent) mean and std at t_k
  Eigen::VectorXd gp_velocity_mean;  // ny, the derivative GP's mean at t_k
  core::QpStatus qp_status = core::QpStatus::kNotSetUp;
  int qp_iterations = 0;
  int active_set_size = 0;
  bool relaxed = false;
  double max_slack = 0.0;  // rad or m
  core::MpcFallback fallback = core::MpcFallback::kNone;
  bool torque_clipped = false;
  bool velocity_weight_raised = false;  // in process only: the protocol does not carry it
  double gp_read_us = 0.0, condense_us = 0.0, qp_us = 0.0, total_us = 0.0;
  double adapt_us = 0.0;      // in process only: the adaptive model's update, part of gp_read_us
  double step_cpu_us = -1.0;  // the step's thread CPU time in process; < 0: not measured (LCM logs)
};

struct RecordTable {
  int num_joints = 0;
  std::vector<std::string> output_names;  // ny, e.g. "q1", "y"
  std::vector<StepRecord> rows;

  int num_outputs() const noexcept { return static_cast<int>(output_names.size()); }
};

// An empty table shaped for a skill (joint count, output names).
RecordTable make_record_table(const core::SkillSpec& spec);
// A row with every vector sized for the table and zeroed.
StepRecord make_record(const RecordTable& table);

// Fills y and yd of every row from q and qd with the world's TRUE arm
// (joint space: y = q, yd = qd; task space: the tool point's chosen rows
// and their velocity J q̇).
void fill_true_outputs(const core::World& world, const core::SkillSpec& spec, RecordTable& table);
// Fills gp_mean, gp_std and gp_velocity_mean of every row from GPs trained
// on the skill's outputs, at each row's t_s.
void fill_gp_statistics(const core::SkillSpec& spec, RecordTable& table);

// CSV with a header line (README.md lists the columns). Throws
// std::runtime_error on a malformed file or a table of inconsistent sizes.
void write_csv(const RecordTable& table, std::ostream& out);
void write_csv(const RecordTable& table, const std::string& path);
RecordTable read_csv(std::istream& in);
RecordTable read_csv_file(const std::string& path);

}  // namespace gpmpc::experiment
