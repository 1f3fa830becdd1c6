// The two cost weights the paper sets by hand (Joukov & Kulić, IV and V),
// chosen from the demonstrations instead: the torque weight R_τ by a search
// over closed-loop runs, the velocity-cost multiplier from the exemplars'
// velocity spread.
//
// Torque weight. More torque cost means less torque and looser tracking;
// the search looks for the largest weight whose run still tracks within
// the demonstrations' std (a pass), assuming pass/fail is monotone in the
// weight. Ascending through a coarse grid, it stops at the first failing
// value; then it bisects in log space (geometric midpoints) between the
// last passing and that first failing value for a fixed number of steps.
// When the grid's first value fails nothing passes; when only a zero
// weight passes there is no log-space bracket and the choice is 0. The
// selection (next candidate, choice) is pure: it reads the trials so far.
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
  int bisection_steps = 3;                                        // ≥ 0
};

// Throws std::invalid_argument for an empty, unsorted or negative grid or
// negative bisection steps.
void validate(const TorqueWeightSearch& search);

struct TorqueWeightTrial {
  double weight = 0.0;
  bool passed = false;
};

enum class TorqueWeightOutcome {
  kBracketed,   // weight passes, first_failing (> weight) fails
  kAllPassed,   // every weight tried passes: weight is the largest
  kNonePassed,  // no weight passes below the smallest failing one
};

const char* to_string(TorqueWeightOutcome outcome) noexcept;

struct TorqueWeightChoice {
  TorqueWeightOutcome outcome = TorqueWeightOutcome::kNonePassed;
  double weight = std::numeric_limits<double>::quiet_NaN();         // the choice; NaN when none passed
  double first_failing = std::numeric_limits<double>::quiet_NaN();  // the smallest failing weight; NaN when none
  // A passing weight above first_failing was seen: pass/fail is not
  // monotone in the weight there (the choice stays below first_failing).
  bool passed_above_failure = false;
};

// The next weight to run after `trials` (in the order this function gave
// them), or none when the search is over. Throws std::invalid_argument
// when the trials are not the ones it asked for.
std::optional<double> next_torque_weight(const TorqueWeightSearch& search,
                                         const std::vector<TorqueWeightTrial>& trials);

// The largest passing weight below the smallest failing one, of any trials.
TorqueWeightChoice choose_torque_weight(const std::vector<TorqueWeightTrial>& trials);

// Runs the whole search with `passes` judging one weight; appends every
// trial to `trials` when given.
TorqueWeightChoice search_torque_weight(const TorqueWeightSearch& search, const std::function<bool(double)>& passes,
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
