// The two cost weights the paper sets by hand (Joukov & Kulić, IV and V),
// chosen from the demonstrations instead: the torque weight R_τ by a search
// over closed-loop runs, the velocity-cost multiplier from the exemplars'
// velocity spread.
//
// Torque weight. The choice is the weight whose closed loop tracks within
// the demonstrations' std (a pass) with the least mean |τ|. More torque
// cost does not mean less torque: in this MPC a larger weight lets the
// error grow and then spends more torque correcting it, so mean |τ| is
// not monotone in the weight, and neither is assumed to be.
//   Grid: every value of a coarse grid is run (no early stop).
//   Choice: of the passing trials, the least mean |τ|; on a tie the larger
//     weight. None passing: no choice (NaN).
//   Refinement: a fixed number of steps of a local search in log space
//     around the current choice w*: each step runs the geometric midpoint
//     between w* and its nearest tried neighbour on each side, both
//     computed before the step (lower side first), then the choice is
//     taken again over all trials. Log space has no midpoint with 0: with
//     a zero neighbour the candidate is the positive end over 10 (w*/10
//     below a positive w*, w_hi/10 above a zero w*), one decade of the
//     default grid. A side without a tried neighbour (beyond the grid) is
//     not searched. A candidate equal to a tried weight (only where
//     rounding makes the neighbours adjacent) is skipped; a step with no
//     candidate left ends the search, as does none passing.
// The selection (next candidate, choice) is pure and deterministic: it
// reads the trials so far.
//
// Pass criteria:
//   joint or task space with assigned noise (the planar experiments): the
//     judged samples are the (step, output) pairs whose assigned noise std
//     σn(t) (the GP training noise, linear between its samples) is the
//     output's smallest, and, for a bounded output, whose reference lies
//     within its limits (elsewhere the skill is asked to leave the
//     reference); a pair is within when |y − y_ref| ≤ σn(t); the run
//     passes when at least min_fraction of the judged pairs are within;
//   LASA: max error / exemplar std ≤ max_err_over_std and goal error ≤
//     max_goal_error_m (lasa_closed_loop.hpp's figures; the paper's Fig. 4
//     claims: never above the std, the goal within 1 mm).
//
// Velocity multiplier. The MPC weights an output's position error by the
// inverse of the GP's position variance and its velocity error by the
// inverse of the derivative GP's variance (both plus their noise:
// σn² and σn²/l², core/gp/horizon_schedule.hpp). Per time sample t,
//   r_p(t) = (GP position variance + σn²) / exemplar position variance,
//   r_v(t) = (GP velocity variance + σn²/l²) / exemplar velocity variance,
// the exemplar velocity variance the variance across exemplars of their
// finite-difference velocities. 1/r says how much tighter than the
// demonstrations the cost holds each; the multiplier r_v / r_p raises the
// velocity precision until it stands to the exemplars' velocity spread as
// the position precision stands to their position spread. The statistic:
// the median over the samples of both plane axes where neither exemplar
// variance is at its floor, clamped to [min, max].
#pragma once

#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include "gpmpc/core/skill/demonstration_statistics.hpp"
#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/experiment/lasa_closed_loop.hpp"
#include "gpmpc/experiment/records.hpp"

namespace gpmpc::experiment {

// ---- torque weight search ----------------------------------------------

struct TorqueWeightSearch {
  std::vector<double> grid = {0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0};  // strictly ascending, ≥ 0, 1/(N·m)²
  int refinement_steps = 3;                                       // ≥ 0
};

// Throws std::invalid_argument for an empty, unsorted or negative grid or
// negative refinement steps.
void validate(const TorqueWeightSearch& search);

// One closed-loop run's verdict.
struct TorqueWeightResult {
  bool passed = false;
  double mean_abs_tau_nm = std::numeric_limits<double>::quiet_NaN();  // the run's mean |τ|
};

struct TorqueWeightTrial {
  double weight = 0.0;
  bool passed = false;
  // Finite and ≥ 0; NaN only on a failing trial (its torque is not compared).
  double mean_abs_tau_nm = std::numeric_limits<double>::quiet_NaN();
};

// Throws std::invalid_argument for a weight that is negative or not
// finite, a torque that is negative or infinite or, on a passing trial,
// NaN, or a weight tried twice.
void validate(const std::vector<TorqueWeightTrial>& trials);

enum class TorqueWeightOutcome {
  kInterior,    // tried weights on both sides of the choice, or the choice is 0 with one above
  kAtEdge,      // the choice is the largest weight tried, or the smallest and > 0: less torque may lie beyond
  kNonePassed,  // no weight passes
};

const char* to_string(TorqueWeightOutcome outcome) noexcept;

struct TorqueWeightChoice {
  TorqueWeightOutcome outcome = TorqueWeightOutcome::kNonePassed;
  double weight = std::numeric_limits<double>::quiet_NaN();           // the choice; NaN when none passed
  double mean_abs_tau_nm = std::numeric_limits<double>::quiet_NaN();  // the choice's
  int tried = 0;
  int passing = 0;
  // The nearest tried weights below and above the choice; NaN when none.
  double lower_neighbour = std::numeric_limits<double>::quiet_NaN();
  double upper_neighbour = std::numeric_limits<double>::quiet_NaN();
  // For comparison: the largest passing weight and its mean |τ|.
  double largest_passing = std::numeric_limits<double>::quiet_NaN();
  double largest_passing_mean_abs_tau_nm = std::numeric_limits<double>::quiet_NaN();
  double first_failing = std::numeric_limits<double>::quiet_NaN();  // the smallest failing weight; NaN when none
  // A passing weight above first_failing was seen: pass/fail is not
  // monotone in the weight.
  bool passed_above_failure = false;
};

// The next weight to run after `trials` (in the order this function gave
// them), or none when the search is over. Throws std::invalid_argument
// for invalid trials or ones it did not ask for.
std::optional<double> next_torque_weight(const TorqueWeightSearch& search,
                                         const std::vector<TorqueWeightTrial>& trials);

// The passing trial with the least mean |τ| (ties: the larger weight), of
// any valid trials; throws std::invalid_argument for invalid ones.
TorqueWeightChoice choose_torque_weight(const std::vector<TorqueWeightTrial>& trials);

// Runs the whole search with `run` judging one weight; appends every trial
// to `trials` when given.
TorqueWeightChoice search_torque_weight(const TorqueWeightSearch& search,
                                        const std::function<TorqueWeightResult(double)>& run,
                                        std::vector<TorqueWeightTrial>* trials = nullptr);

// The skill with every joint's torque weight set to `weight`.
core::SkillSpec with_torque_weight(core::SkillSpec spec, double weight);

// ---- pass criteria ------------------------------------------------------

struct TrackingWithinStd {
  int judged = 0;  // (step, output) pairs
  int within = 0;
  double fraction = std::numeric_limits<double>::quiet_NaN();  // within / judged
  double max_error_over_std = std::numeric_limits<double>::quiet_NaN();
  bool passed = false;
};

inline constexpr double kDefaultWithinStdFraction = 0.9;

// σn(t) of an output: the square root of its training noise variances,
// linear between the samples and held beyond them.
double assigned_noise_std(const core::OutputSpec& output, double t_s);

// The criterion for skills with assigned noise (the header's comment) on
// a run of the experiment (its spec, outputs and limits).
TrackingWithinStd tracking_within_noise_std(const core::SkillSpec& spec, const RecordTable& table,
                                            double min_fraction = kDefaultWithinStdFraction);

struct LasaPassCriterion {
  double max_err_over_std = 1.0;
  double max_goal_error_m = 1e-3;
};

bool lasa_run_passes(const lasa::LasaRunMetrics& metrics, const LasaPassCriterion& criterion = {});

// ---- velocity multiplier -----------------------------------------------

struct VelocityMultiplierRule {
  double min = 1.0;    // the velocity cost is only raised, as the paper's knob
  double max = 100.0;  // the paper's largest (planar-task-vel100, Fig. 5)
};

struct VelocityMultiplier {
  int samples = 0;  // (time, axis) samples used
  int floored = 0;  // left out: an exemplar variance at its floor
  double position_ratio_median = std::numeric_limits<double>::quiet_NaN();  // r_p
  double velocity_ratio_median = std::numeric_limits<double>::quiet_NaN();  // r_v
  double unclamped = std::numeric_limits<double>::quiet_NaN();              // median of r_v / r_p
  double multiplier = std::numeric_limits<double>::quiet_NaN();             // clamped; NaN with no samples
  bool clamped = false;
};

// The median of r_v / r_p over the samples given (pairs, equal lengths),
// clamped by the rule. Throws std::invalid_argument for unequal lengths or
// a bad rule.
VelocityMultiplier velocity_multiplier_from_ratios(const std::vector<double>& position_ratio,
                                                   const std::vector<double>& velocity_ratio,
                                                   const VelocityMultiplierRule& rule = {});

// The exemplars' velocity variance along one world axis at each sample of
// the statistics' time axis, m²/s²: central differences of each aligned
// exemplar mapped into the workspace (one-sided at the ends), unbiased
// variance across exemplars. Throws std::invalid_argument with fewer than
// two exemplars.
std::vector<double> lasa_exemplar_velocity_variance(const core::DemonstrationStatistics& stats,
                                                    const core::LasaWorkspaceMapping& mapping, int world_axis);

// The rule on a LASA skill (its x and y GPs) and its demonstrations. The
// floors: kLasaNoiseFloorStdM² for positions (the GP noise's), and that
// over l² for velocities.
VelocityMultiplier lasa_velocity_multiplier(const core::DemonstrationStatistics& stats, const core::SkillSpec& spec,
                                            const core::LasaWorkspaceMapping& mapping,
                                            const VelocityMultiplierRule& rule = {});

}  // namespace gpmpc::experiment
