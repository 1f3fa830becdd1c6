#include "gpmpc/experiment/weight_tuning.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "gpmpc/core/gp/time_gp.hpp"
#include "gpmpc/experiment/metrics.hpp"

namespace gpmpc::experiment {
namespace {

double median(std::vector<double> values) {
  const std::size_t n = values.size();
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(n / 2), values.end());
  const double upper = values[n / 2];
  if (n % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(n / 2)));
}

// Unbiased variance across exemplars of one series per exemplar, per sample.
std::vector<double> variance_across(const std::vector<std::vector<double>>& series) {
  const std::size_t n = series.front().size();
  const double count = static_cast<double>(series.size());
  std::vector<double> variance(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    double mean = 0.0;
    for (const auto& s : series) mean += s[k];
    mean /= count;
    double squares = 0.0;
    for (const auto& s : series) squares += (s[k] - mean) * (s[k] - mean);
    variance[k] = squares / (count - 1.0);
  }
  return variance;
}

// Each aligned exemplar along one world axis, m (its offset from the
// mapping's origin: variances do not see it).
std::vector<std::vector<double>> exemplar_positions(const core::DemonstrationStatistics& stats,
                                                    const core::LasaWorkspaceMapping& mapping, int world_axis) {
  if (stats.coordinates() != 2) throw std::invalid_argument("LASA statistics must have two coordinates");
  if (world_axis < 0 || world_axis > 2) throw std::invalid_argument("world axis must be 0, 1 or 2");
  if (stats.aligned_demos.size() < 2) throw std::invalid_argument("the rule needs at least two exemplars");
  const double ax = mapping.scale_m_per_unit * mapping.axis_x(world_axis);
  const double ay = mapping.scale_m_per_unit * mapping.axis_y(world_axis);
  std::vector<std::vector<double>> positions;
  for (const auto& demo : stats.aligned_demos) {
    std::vector<double> p(stats.times_s.size());
    for (std::size_t k = 0; k < p.size(); ++k) p[k] = ax * demo[0][k] + ay * demo[1][k];
    positions.push_back(std::move(p));
  }
  return positions;
}

}  // namespace

void validate(const TorqueWeightSearch& search) {
  if (search.grid.empty()) throw std::invalid_argument("torque weight grid is empty");
  for (std::size_t i = 0; i < search.grid.size(); ++i) {
    if (!std::isfinite(search.grid[i]) || search.grid[i] < 0.0)
      throw std::invalid_argument("torque weight grid values must be finite and >= 0");
    if (i > 0 && search.grid[i] <= search.grid[i - 1])
      throw std::invalid_argument("torque weight grid must be strictly ascending");
  }
  if (search.bisection_steps < 0) throw std::invalid_argument("bisection steps must be >= 0");
}

const char* to_string(TorqueWeightOutcome outcome) noexcept {
  switch (outcome) {
    case TorqueWeightOutcome::kBracketed: return "bracketed";
    case TorqueWeightOutcome::kAllPassed: return "all passed";
    case TorqueWeightOutcome::kNonePassed: return "none passed";
  }
  return "?";
}

std::optional<double> next_torque_weight(const TorqueWeightSearch& search,
                                         const std::vector<TorqueWeightTrial>& trials) {
  validate(search);
  // The grid phase: ascending until the first failure.
  std::size_t first_failure = search.grid.size();
  for (std::size_t i = 0; i < search.grid.size(); ++i) {
    if (i == trials.size()) return search.grid[i];
    if (trials[i].weight != search.grid[i])
      throw std::invalid_argument("trial " + std::to_string(i) + " is not the grid's value " +
                                  std::to_string(search.grid[i]));
    if (!trials[i].passed) {
      first_failure = i;
      break;
    }
  }
  if (first_failure == search.grid.size()) return std::nullopt;  // all passed
  if (first_failure == 0) return std::nullopt;                   // none passed
  double lower = search.grid[first_failure - 1];
  double upper = search.grid[first_failure];
  if (lower <= 0.0) return std::nullopt;  // only 0 passes: no bracket in log space
  // The bisection phase: every later trial is a midpoint and narrows the bracket.
  const std::size_t bisection_start = first_failure + 1;
  for (std::size_t i = bisection_start; i < trials.size(); ++i) {
    const double midpoint = std::sqrt(lower * upper);
    if (trials[i].weight != midpoint)
      throw std::invalid_argument("trial " + std::to_string(i) + " is not the bisection's midpoint");
    (trials[i].passed ? lower : upper) = midpoint;
  }
  if (trials.size() - bisection_start >= static_cast<std::size_t>(search.bisection_steps)) return std::nullopt;
  return std::sqrt(lower * upper);
}

TorqueWeightChoice choose_torque_weight(const std::vector<TorqueWeightTrial>& trials) {
  TorqueWeightChoice choice;
  for (const TorqueWeightTrial& t : trials)
    if (!t.passed && !(t.weight >= choice.first_failing)) choice.first_failing = t.weight;
  const bool any_failed = !std::isnan(choice.first_failing);
  for (const TorqueWeightTrial& t : trials) {
    if (!t.passed) continue;
    if (any_failed && t.weight > choice.first_failing) {
      choice.passed_above_failure = true;
      continue;
    }
    if (std::isnan(choice.weight) || t.weight > choice.weight) choice.weight = t.weight;
  }
  if (std::isnan(choice.weight))
    choice.outcome = TorqueWeightOutcome::kNonePassed;
  else
    choice.outcome = any_failed ? TorqueWeightOutcome::kBracketed : TorqueWeightOutcome::kAllPassed;
  return choice;
}

TorqueWeightChoice search_torque_weight(const TorqueWeightSearch& search, const std::function<bool(double)>& passes,
                                        std::vector<TorqueWeightTrial>* trials) {
  std::vector<TorqueWeightTrial> done;
  while (const std::optional<double> weight = next_torque_weight(search, done))
    done.push_back({*weight, passes(*weight)});
  if (trials != nullptr) trials->insert(trials->end(), done.begin(), done.end());
  return choose_torque_weight(done);
}

core::SkillSpec with_torque_weight(core::SkillSpec spec, double weight) {
  std::fill(spec.torque_weight.begin(), spec.torque_weight.end(), weight);
  return spec;
}

double assigned_noise_std(const core::OutputSpec& output, double t_s) {
  const std::vector<double>& times = output.training.times_s;
  const std::vector<double>& variances = output.training.noise_variances;
  if (times.empty() || times.size() != variances.size())
    throw std::invalid_argument("output " + output.name + " has no training noise");
  if (t_s <= times.front()) return std::sqrt(variances.front());
  if (t_s >= times.back()) return std::sqrt(variances.back());
  const std::size_t hi = static_cast<std::size_t>(std::upper_bound(times.begin(), times.end(), t_s) - times.begin());
  const double w = (t_s - times[hi - 1]) / (times[hi] - times[hi - 1]);
  return std::sqrt((1.0 - w) * variances[hi - 1] + w * variances[hi]);
}

TrackingWithinStd tracking_within_noise_std(const core::SkillSpec& spec, const RecordTable& table,
                                            double min_fraction) {
  if (table.num_outputs() != static_cast<int>(spec.outputs.size()))
    throw std::invalid_argument("the record table's outputs disagree with the skill's");
  TrackingWithinStd result;
  for (std::size_t o = 0; o < spec.outputs.size(); ++o) {
    const core::OutputSpec& output = spec.outputs[o];
    const double smallest_variance =
        *std::min_element(output.training.noise_variances.begin(), output.training.noise_variances.end());
    // Rounding of the interpolation must not drop a sample inside the region.
    const double low_std = std::sqrt(smallest_variance) * (1.0 + 1e-9);
    const Eigen::Index i = static_cast<Eigen::Index>(o);
    for (const StepRecord& row : table.rows) {
      const double noise_std = assigned_noise_std(output, row.t_s);
      if (noise_std > low_std) continue;
      if (row.y_ref(i) < output.min || row.y_ref(i) > output.max) continue;
      const double error = std::abs(output_error(row.y(i), row.y_ref(i), output.wrap_angle));
      ++result.judged;
      if (error <= noise_std) ++result.within;
      const double ratio = error / noise_std;
      if (!(ratio <= result.max_error_over_std)) result.max_error_over_std = std::max(ratio, 0.0);
    }
  }
  if (result.judged > 0) {
    result.fraction = static_cast<double>(result.within) / static_cast<double>(result.judged);
    result.passed = result.fraction >= min_fraction;
  }
  return result;
}

bool lasa_run_passes(const lasa::LasaRunMetrics& metrics, const LasaPassCriterion& criterion) {
  return metrics.max_err_over_std <= criterion.max_err_over_std && metrics.goal_error_m <= criterion.max_goal_error_m;
}

VelocityMultiplier velocity_multiplier_from_ratios(const std::vector<double>& position_ratio,
                                                   const std::vector<double>& velocity_ratio,
                                                   const VelocityMultiplierRule& rule) {
  if (position_ratio.size() != velocity_ratio.size())
    throw std::invalid_argument("position and velocity ratios differ in length");
  if (!(rule.min > 0.0) || !(rule.max >= rule.min)) throw std::invalid_argument("bad velocity multiplier range");
  VelocityMultiplier m;
  m.samples = static_cast<int>(position_ratio.size());
  if (position_ratio.empty()) return m;
  std::vector<double> multiplier(position_ratio.size());
  for (std::size_t k = 0; k < multiplier.size(); ++k) multiplier[k] = velocity_ratio[k] / position_ratio[k];
  m.position_ratio_median = median(position_ratio);
  m.velocity_ratio_median = median(velocity_ratio);
  m.unclamped = median(multiplier);
  m.multiplier = std::clamp(m.unclamped, rule.min, rule.max);
  m.clamped = m.multiplier != m.unclamped;
  return m;
}

std::vector<double> lasa_exemplar_velocity_variance(const core::DemonstrationStatistics& stats,
                                                    const core::LasaWorkspaceMapping& mapping, int world_axis) {
  const std::vector<std::vector<double>> positions = exemplar_positions(stats, mapping, world_axis);
  const std::vector<double>& t = stats.times_s;
  const std::size_t n = t.size();
  if (n < 2) throw std::invalid_argument("the rule needs at least two time samples");
  std::vector<std::vector<double>> velocities;
  for (const auto& p : positions) {
    std::vector<double> v(n);
    v[0] = (p[1] - p[0]) / (t[1] - t[0]);
    v[n - 1] = (p[n - 1] - p[n - 2]) / (t[n - 1] - t[n - 2]);
    for (std::size_t k = 1; k + 1 < n; ++k) v[k] = (p[k + 1] - p[k - 1]) / (t[k + 1] - t[k - 1]);
    velocities.push_back(std::move(v));
  }
  return variance_across(velocities);
}

VelocityMultiplier lasa_velocity_multiplier(const core::DemonstrationStatistics& stats, const core::SkillSpec& spec,
                                            const core::LasaWorkspaceMapping& mapping,
                                            const VelocityMultiplierRule& rule) {
  if (spec.space != core::TrackingSpace::kTask || spec.task_rows.size() != spec.outputs.size())
    throw std::invalid_argument("the velocity multiplier rule needs a task-space LASA skill");
  const Eigen::Map<const Eigen::VectorXd> times(stats.times_s.data(), static_cast<Eigen::Index>(stats.times_s.size()));
  const Eigen::Vector3d normal = mapping.normal();
  std::vector<double> position_ratio, velocity_ratio;
  int floored = 0;
  for (std::size_t o = 0; o < spec.outputs.size(); ++o) {
    const int axis = spec.task_rows[o];
    if (std::abs(normal(axis)) > 0.5) continue;  // the normal's std is prescribed, not demonstrated
    const core::OutputSpec& output = spec.outputs[o];
    const core::TimeGp gp(output.gp, output.training);
    const double l = output.gp.length_scale_s;
    const double position_floor = core::kLasaNoiseFloorStdM * core::kLasaNoiseFloorStdM;
    const double velocity_floor = position_floor / (l * l);
    const std::vector<double> exemplar_position = variance_across(exemplar_positions(stats, mapping, axis));
    const std::vector<double> exemplar_velocity = lasa_exemplar_velocity_variance(stats, mapping, axis);
    const Eigen::VectorXd gp_position = gp.covariance(times, times).diagonal();
    const Eigen::VectorXd gp_velocity = gp.velocity_covariance(times, times).diagonal();
    for (Eigen::Index k = 0; k < times.size(); ++k) {
      const std::size_t s = static_cast<std::size_t>(k);
      if (exemplar_position[s] <= position_floor || exemplar_velocity[s] <= velocity_floor) {
        ++floored;
        continue;
      }
      const double t = times(k);
      position_ratio.push_back((std::max(gp_position(k), 0.0) + gp.noise_variance(t)) / exemplar_position[s]);
      velocity_ratio.push_back((std::max(gp_velocity(k), 0.0) + gp.velocity_noise_variance(t)) / exemplar_velocity[s]);
    }
  }
  VelocityMultiplier m = velocity_multiplier_from_ratios(position_ratio, velocity_ratio, rule);
  m.floored = floored;
  return m;
}

}  // namespace gpmpc::experiment
