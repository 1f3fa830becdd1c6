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
  if (search.refinement_steps < 0) throw std::invalid_argument("refinement steps must be >= 0");
}

void validate(const std::vector<TorqueWeightTrial>& trials) {
  std::vector<double> weights;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const TorqueWeightTrial& t = trials[i];
    const std::string which = "torque weight trial " + std::to_string(i);
    if (!std::isfinite(t.weight) || t.weight < 0.0)
      throw std::invalid_argument(which + ": weight must be finite, >= 0");
    if (std::isnan(t.mean_abs_tau_nm) ? t.passed : !(std::isfinite(t.mean_abs_tau_nm) && t.mean_abs_tau_nm >= 0.0))
      throw std::invalid_argument(which + ": mean |tau| must be finite and >= 0 (NaN only when failing)");
    weights.push_back(t.weight);
  }
  std::sort(weights.begin(), weights.end());
  if (std::adjacent_find(weights.begin(), weights.end()) != weights.end())
    throw std::invalid_argument("a torque weight was tried twice");
}

const char* to_string(TorqueWeightOutcome outcome) noexcept {
  switch (outcome) {
    case TorqueWeightOutcome::kInterior: return "interior";
    case TorqueWeightOutcome::kAtEdge: return "at the edge";
    case TorqueWeightOutcome::kNonePassed: return "none passed";
  }
  return "?";
}

namespace {

// One refinement step's candidates around the choice of `trials`, lower
// side first (the header's rule); empty when none passes or every
// candidate was tried.
std::vector<double> refinement_candidates(const std::vector<TorqueWeightTrial>& trials) {
  const TorqueWeightChoice choice = choose_torque_weight(trials);
  if (std::isnan(choice.weight)) return {};
  const double w = choice.weight;
  std::vector<double> candidates;
  const auto add = [&](double candidate, double lo, double hi) {
    // Rounding can put the midpoint of adjacent doubles on an end: tried.
    if (candidate > lo && candidate < hi) candidates.push_back(candidate);
  };
  if (const double lo = choice.lower_neighbour; !std::isnan(lo)) add(lo > 0.0 ? std::sqrt(w * lo) : w / 10.0, lo, w);
  if (const double hi = choice.upper_neighbour; !std::isnan(hi)) add(w > 0.0 ? std::sqrt(w * hi) : hi / 10.0, w, hi);
  return candidates;
}

}  // namespace

std::optional<double> next_torque_weight(const TorqueWeightSearch& search,
                                         const std::vector<TorqueWeightTrial>& trials) {
  validate(search);
  validate(trials);
  // The grid, in order.
  for (std::size_t i = 0; i < search.grid.size(); ++i) {
    if (i == trials.size()) return search.grid[i];
    if (trials[i].weight != search.grid[i])
      throw std::invalid_argument("trial " + std::to_string(i) + " is not the grid's value " +
                                  std::to_string(search.grid[i]));
  }
  // The refinement: replay each step on the trials before it.
  std::size_t next = search.grid.size();
  for (int step = 0; step < search.refinement_steps; ++step) {
    const std::vector<TorqueWeightTrial> before(trials.begin(), trials.begin() + static_cast<std::ptrdiff_t>(next));
    const std::vector<double> candidates = refinement_candidates(before);
    if (candidates.empty()) break;  // nothing to refine: no later step would differ
    for (const double candidate : candidates) {
      if (next == trials.size()) return candidate;
      if (trials[next].weight != candidate)
        throw std::invalid_argument("trial " + std::to_string(next) + " is not refinement step " +
                                    std::to_string(step + 1) + "'s candidate " + std::to_string(candidate));
      ++next;
    }
  }
  if (next != trials.size())
    throw std::invalid_argument("trials after the end of the search, from trial " + std::to_string(next));
  return std::nullopt;
}

TorqueWeightChoice choose_torque_weight(const std::vector<TorqueWeightTrial>& trials) {
  validate(trials);
  TorqueWeightChoice choice;
  choice.tried = static_cast<int>(trials.size());
  for (const TorqueWeightTrial& t : trials) {
    if (t.passed) {
      ++choice.passing;
      if (std::isnan(choice.weight) || t.mean_abs_tau_nm < choice.mean_abs_tau_nm ||
          (t.mean_abs_tau_nm == choice.mean_abs_tau_nm && t.weight > choice.weight)) {
        choice.weight = t.weight;
        choice.mean_abs_tau_nm = t.mean_abs_tau_nm;
      }
      if (!(t.weight <= choice.largest_passing)) {
        choice.largest_passing = t.weight;
        choice.largest_passing_mean_abs_tau_nm = t.mean_abs_tau_nm;
      }
    } else if (!(t.weight >= choice.first_failing)) {
      choice.first_failing = t.weight;
    }
  }
  choice.passed_above_failure = choice.largest_passing > choice.first_failing;
  if (std::isnan(choice.weight)) return choice;
  for (const TorqueWeightTrial& t : trials) {
    if (t.weight < choice.weight && !(t.weight <= choice.lower_neighbour)) choice.lower_neighbour = t.weight;
    if (t.weight > choice.weight && !(t.weight >= choice.upper_neighbour)) choice.upper_neighbour = t.weight;
  }
  const bool largest = std::isnan(choice.upper_neighbour);
  const bool smallest_positive = std::isnan(choice.lower_neighbour) && choice.weight > 0.0;
  choice.outcome = largest || smallest_positive ? TorqueWeightOutcome::kAtEdge : TorqueWeightOutcome::kInterior;
  return choice;
}

TorqueWeightChoice search_torque_weight(const TorqueWeightSearch& search,
                                        const std::function<TorqueWeightResult(double)>& run,
                                        std::vector<TorqueWeightTrial>* trials) {
  std::vector<TorqueWeightTrial> done;
  while (const std::optional<double> weight = next_torque_weight(search, done)) {
    const TorqueWeightResult result = run(*weight);
    done.push_back({*weight, result.passed, result.mean_abs_tau_nm});
  }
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
