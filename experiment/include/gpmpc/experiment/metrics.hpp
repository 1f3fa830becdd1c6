// From a record table (records.hpp) to the figures of merit of a run, as
// JSON (the "metrics" part of summary.json). Works on the table alone plus
// a plain description of what to measure, so that a table converted from a
// daemon+sim LCM log gives the same numbers as the in-process runner.
//
// Definitions:
//   error        e = y − y_ref (the demonstrated reference), per output; for
//                outputs with wrap_angle (a continuous joint) wrapped to
//                (−π, π]. The same against the GP mean: "..._to_gp_mean".
//   region       [begin_s, end_s), or [begin_s, end_s] with include_end;
//                a row belongs to it by the time of its step, t_s rounded
//                to the grid of Δt (real-time clocks jitter about it); the
//                same for free_swing and region_entry.
//   rmse         sqrt(mean e²) over the rows of a region (or all rows);
//                "norm" is sqrt(mean |e|²) over all outputs together.
//   max_violation  per limit, max(0, max over rows of the amount by which
//                the sampled state is beyond it), in the limit's unit;
//                "tau_nm" the same for |τ_j| against torque_limit_nm.
//   free_swing_max_abs_tau  max |τ_j| over rows whose horizon end
//                t_s + N Δt is before free_swing_end_s (the horizon has not
//                reached the first region that asks for tracking).
//   limit_active_steps  per limit, the rows whose sampled value is within
//                limit_active_tolerance of the limit or beyond it.
//   velocity_correlation  task space: the Pearson correlation of yd and
//                yd_ref per output, and "all" with the outputs stacked
//                (1 = the demonstrated velocity profile kept).
//   region_entry (joint space, with low_variance_start_s): the low-variance
//                region enters the horizon at t_entry = low_variance_start_s
//                − N Δt. first_max_torque_s: the first t ≥ t_entry at which
//                some |τ_j| reaches its limit (within 0.1 %), and its delay
//                after t_entry; first_converged_s: the first t ≥ t_entry with
//                every |e| < convergence_threshold, stays_converged_s: the
//                first t from which that holds to the end; both also as the
//                time after low_variance_start_s. Null where never.
//   step_us      median, p99 (nearest rank) and max of total_us.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gpmpc/experiment/records.hpp"

namespace gpmpc::experiment {

struct Region {
  std::string name;
  double begin_s = 0.0;
  double end_s = 0.0;
  bool include_end = false;

  bool contains(double t_s) const noexcept;
};

// A bound on a joint angle (q<index+1>) or on a tracked output.
struct Limit {
  enum class Target { kJoint, kOutput };
  std::string name;  // e.g. "q2_max_rad", "y_max_m"
  Target target = Target::kOutput;
  int index = 0;
  bool upper = true;  // value is a maximum (else a minimum)
  double value = 0.0;
};

struct MetricsSpec {
  bool task_space = false;
  std::vector<bool> wrap_angle;  // per output
  std::vector<Region> regions;   // per-region errors (may be empty)
  std::vector<Limit> limits;
  std::vector<double> torque_limit_nm;                                 // per joint, symmetric; empty: not checked
  int horizon = 20;                                                    // N
  double period_s = 0.01;                                              // Δt
  double free_swing_end_s = std::numeric_limits<double>::quiet_NaN();  // NaN: not reported
  double tolerance_s = 1e-9;             // slack on region boundaries against rounding of t_s
  double limit_active_tolerance = 1e-3;  // rad or m: "on the limit"
  double low_variance_start_s = std::numeric_limits<double>::quiet_NaN();  // NaN: no region_entry
  double convergence_threshold = 0.05;                                     // rad or m, for region_entry
};

// The error of an output against a target, wrapped when asked.
double output_error(double y, double target, bool wrap_angle) noexcept;
// x wrapped to (−π, π].
double wrap_to_pi(double x) noexcept;

// Percentile by nearest rank (p in [0, 100]) of a non-empty sample.
double percentile(std::vector<double> values, double p);

// The torque's change from one control step to the next, |τ_k − τ_(k−1)|
// over every joint, for the commands that were applied (the table's last
// row's is recorded, not applied): its peak and RMS, N·m per step. Zero
// for fewer than three rows.
struct TorqueChange {
  double peak_nm = 0.0;
  double rms_nm = 0.0;
};
TorqueChange torque_change_per_step(const RecordTable& table);
// Mean |τ| over the joints and the applied commands (every row but the
// last), N·m; NaN for fewer than two rows.
double mean_abs_tau_nm(const RecordTable& table);

// The metrics of a run (torque_change_per_step_nm: {peak, rms} among them). Throws std::invalid_argument when the table
// is empty or its sizes disagree with the spec.
nlohmann::json compute_metrics(const MetricsSpec& spec, const RecordTable& table);

}  // namespace gpmpc::experiment
