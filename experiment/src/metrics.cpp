#include "gpmpc/experiment/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "gpmpc/experiment/correlation.hpp"

namespace gpmpc::experiment {
namespace {

using nlohmann::json;

// The time of the control step a row belongs to: t_s on the step grid.
// In real time t_s is the daemon's clock, a fraction of a millisecond off
// the grid, and a row must not cross a region boundary by that jitter.
double step_time(const MetricsSpec& spec, double t_s) noexcept {
  return std::round(t_s / spec.period_s) * spec.period_s;
}

// Running sums of squared and absolute errors per output.
struct ErrorAccumulator {
  explicit ErrorAccumulator(int ny)
      : sum_sq(static_cast<std::size_t>(ny), 0.0), max_abs(static_cast<std::size_t>(ny), 0.0) {}
  void add(const Eigen::VectorXd& e) {
    for (std::size_t i = 0; i < sum_sq.size(); ++i) {
      const double v = e(static_cast<Eigen::Index>(i));
      sum_sq[i] += v * v;
      max_abs[i] = std::max(max_abs[i], std::abs(v));
    }
    ++count;
  }
  double rmse(std::size_t i) const { return count > 0 ? std::sqrt(sum_sq[i] / count) : std::nan(""); }
  double rmse_norm() const {
    double total = 0.0;
    for (double s : sum_sq) total += s;
    return count > 0 ? std::sqrt(total / count) : std::nan("");
  }
  std::vector<double> sum_sq, max_abs;
  int count = 0;
};

// JSON numbers cannot be NaN: an empty selection is null.
json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json per_output(const ErrorAccumulator& acc, const std::vector<std::string>& names, bool rmse, bool with_norm) {
  json j = json::object();
  for (std::size_t i = 0; i < names.size(); ++i)
    j[names[i]] = acc.count == 0 ? json(nullptr) : json(rmse ? acc.rmse(i) : acc.max_abs[i]);
  if (with_norm && rmse) j["norm"] = number_or_null(acc.rmse_norm());
  return j;
}

// When the controller answers the low-variance region entering its horizon
// (Fig. 1): the first step at a torque limit and the convergence on the
// reference after the entry.
json region_entry(const MetricsSpec& spec, const RecordTable& table, const std::vector<Eigen::VectorXd>& errors) {
  const double start = spec.low_variance_start_s;
  const double entry = start - spec.horizon * spec.period_s;
  const double at_limit = 1.0 - 1e-3;
  json first_max_torque = nullptr, first_converged = nullptr, stays_converged = nullptr;
  bool converged_to_end = false;
  for (std::size_t k = 0; k < table.rows.size(); ++k) {
    const StepRecord& r = table.rows[k];
    if (step_time(spec, r.t_s) < entry - spec.tolerance_s) continue;
    if (first_max_torque.is_null())
      for (int j = 0; j < r.tau_nm.size(); ++j)
        if (std::abs(r.tau_nm(j)) >= at_limit * spec.torque_limit_nm[static_cast<std::size_t>(j)])
          first_max_torque = r.t_s;
    const bool below = errors[k].cwiseAbs().maxCoeff() < spec.convergence_threshold;
    if (below && first_converged.is_null()) first_converged = r.t_s;
    if (below && !converged_to_end) stays_converged = r.t_s;
    converged_to_end = below;
  }
  if (!converged_to_end) stays_converged = nullptr;
  const auto after = [](const json& t, double origin) {
    return t.is_null() ? json(nullptr) : json(t.get<double>() - origin);
  };
  return json{{"entry_s", entry},
              {"low_variance_start_s", start},
              {"first_max_torque_s", first_max_torque},
              {"first_max_torque_after_entry_s", after(first_max_torque, entry)},
              {"convergence_threshold", spec.convergence_threshold},
              {"first_converged_s", first_converged},
              {"first_converged_after_start_s", after(first_converged, start)},
              {"stays_converged_s", stays_converged},
              {"stays_converged_after_start_s", after(stays_converged, start)}};
}

}  // namespace

bool Region::contains(double t_s) const noexcept {
  return t_s >= begin_s && (include_end ? t_s <= end_s : t_s < end_s);
}

double wrap_to_pi(double x) noexcept {
  const double r = std::remainder(x, 2.0 * M_PI);  // [−π, π]
  return r <= -M_PI ? r + 2.0 * M_PI : r;
}

double output_error(double y, double target, bool wrap_angle) noexcept {
  const double e = y - target;
  return wrap_angle ? wrap_to_pi(e) : e;
}

double percentile(std::vector<double> values, double p) {
  if (values.empty()) throw std::invalid_argument("percentile of an empty sample");
  std::sort(values.begin(), values.end());
  const double rank = std::ceil(p / 100.0 * static_cast<double>(values.size()));
  const auto index = static_cast<std::size_t>(std::clamp(rank, 1.0, static_cast<double>(values.size()))) - 1;
  return values[index];
}

TorqueChange torque_change_per_step(const RecordTable& table) {
  TorqueChange change;
  double sum = 0.0;
  long count = 0;
  for (std::size_t k = 1; k + 1 < table.rows.size(); ++k) {
    const Eigen::VectorXd delta = table.rows[k].tau_nm - table.rows[k - 1].tau_nm;
    change.peak_nm = std::max(change.peak_nm, delta.cwiseAbs().maxCoeff());
    sum += delta.squaredNorm();
    count += delta.size();
  }
  if (count > 0) change.rms_nm = std::sqrt(sum / static_cast<double>(count));
  return change;
}

double mean_abs_tau_nm(const RecordTable& table) {
  double sum = 0.0;
  long count = 0;
  for (std::size_t r = 0; r + 1 < table.rows.size(); ++r) {
    sum += table.rows[r].tau_nm.cwiseAbs().sum();
    count += table.rows[r].tau_nm.size();
  }
  return count > 0 ? sum / static_cast<double>(count) : std::nan("");
}

json compute_metrics(const MetricsSpec& spec, const RecordTable& table) {
  const int ny = table.num_outputs();
  const int nq = table.num_joints;
  if (table.rows.empty()) throw std::invalid_argument("metrics: the record table is empty");
  if (static_cast<int>(spec.wrap_angle.size()) != ny)
    throw std::invalid_argument("metrics: wrap_angle has " + std::to_string(spec.wrap_angle.size()) +
                                " entries, the table " + std::to_string(ny) + " outputs");
  for (const Limit& l : spec.limits)
    if (l.index < 0 || l.index >= (l.target == Limit::Target::kJoint ? nq : ny))
      throw std::invalid_argument("metrics: limit " + l.name + " has index " + std::to_string(l.index) +
                                  " out of range");

  const auto error_of = [&](const Eigen::VectorXd& y, const Eigen::VectorXd& target) {
    Eigen::VectorXd e(ny);
    for (int i = 0; i < ny; ++i) e(i) = output_error(y(i), target(i), spec.wrap_angle[static_cast<std::size_t>(i)]);
    return e;
  };

  ErrorAccumulator all_pos(ny), all_vel(ny), all_pos_gp(ny), all_vel_gp(ny);
  std::vector<ErrorAccumulator> region_ref(spec.regions.size(), ErrorAccumulator(ny));
  std::vector<ErrorAccumulator> region_gp(spec.regions.size(), ErrorAccumulator(ny));
  std::vector<double> violation(spec.limits.size(), 0.0);
  std::vector<int> limit_active(spec.limits.size(), 0);
  std::vector<std::vector<double>> velocity(static_cast<std::size_t>(ny)), velocity_ref(static_cast<std::size_t>(ny));
  std::vector<Eigen::VectorXd> errors;
  errors.reserve(table.rows.size());
  std::vector<double> max_abs_tau(static_cast<std::size_t>(nq), 0.0);
  double free_swing_tau = 0.0;
  int free_swing_rows = 0;
  int relaxed = 0, fallback = 0, not_optimal = 0, clipped = 0;
  double max_slack = 0.0;
  std::vector<double> step_us, gp_read_us, condense_us, qp_us;
  double iterations_sum = 0.0;
  int iterations_max = 0;

  for (const StepRecord& r : table.rows) {
    if (r.y.size() != ny || r.y_ref.size() != ny || r.yd.size() != ny || r.yd_ref.size() != ny ||
        r.gp_mean.size() != ny || r.gp_velocity_mean.size() != ny || r.tau_nm.size() != nq || r.q_rad.size() != nq)
      throw std::invalid_argument("metrics: row " + std::to_string(r.step) + " has vectors of the wrong size");
    const double t_step = step_time(spec, r.t_s);
    const Eigen::VectorXd e_pos = error_of(r.y, r.y_ref);
    const Eigen::VectorXd e_pos_gp = error_of(r.y, r.gp_mean);
    all_pos.add(e_pos);
    all_pos_gp.add(e_pos_gp);
    all_vel.add(r.yd - r.yd_ref);
    all_vel_gp.add(r.yd - r.gp_velocity_mean);
    errors.push_back(e_pos);
    for (int i = 0; i < ny; ++i) {
      velocity[static_cast<std::size_t>(i)].push_back(r.yd(i));
      velocity_ref[static_cast<std::size_t>(i)].push_back(r.yd_ref(i));
    }
    for (std::size_t k = 0; k < spec.regions.size(); ++k) {
      Region widened = spec.regions[k];
      widened.begin_s -= spec.tolerance_s;
      widened.end_s += widened.include_end ? spec.tolerance_s : -spec.tolerance_s;
      if (!widened.contains(t_step)) continue;
      region_ref[k].add(e_pos);
      region_gp[k].add(e_pos_gp);
    }
    for (std::size_t k = 0; k < spec.limits.size(); ++k) {
      const Limit& l = spec.limits[k];
      const double v = l.target == Limit::Target::kJoint ? r.q_rad(l.index) : r.y(l.index);
      const double beyond = l.upper ? v - l.value : l.value - v;
      violation[k] = std::max(violation[k], beyond);
      if (beyond >= -spec.limit_active_tolerance) ++limit_active[k];
    }
    for (int j = 0; j < nq; ++j)
      max_abs_tau[static_cast<std::size_t>(j)] =
          std::max(max_abs_tau[static_cast<std::size_t>(j)], std::abs(r.tau_nm(j)));
    if (std::isfinite(spec.free_swing_end_s) &&
        t_step + spec.horizon * spec.period_s < spec.free_swing_end_s - spec.tolerance_s) {
      free_swing_tau = std::max(free_swing_tau, r.tau_nm.cwiseAbs().maxCoeff());
      ++free_swing_rows;
    }
    relaxed += r.relaxed ? 1 : 0;
    fallback += r.fallback != core::MpcFallback::kNone ? 1 : 0;
    not_optimal += r.qp_status != core::QpStatus::kOptimal ? 1 : 0;
    clipped += r.torque_clipped ? 1 : 0;
    max_slack = std::max(max_slack, r.max_slack);
    step_us.push_back(r.total_us);
    gp_read_us.push_back(r.gp_read_us);
    condense_us.push_back(r.condense_us);
    qp_us.push_back(r.qp_us);
    iterations_sum += r.qp_iterations;
    iterations_max = std::max(iterations_max, r.qp_iterations);
  }

  const auto timing = [](const std::vector<double>& v) {
    return json{
        {"median", percentile(v, 50.0)}, {"p99", percentile(v, 99.0)}, {"max", *std::max_element(v.begin(), v.end())}};
  };
  const std::vector<std::string>& names = table.output_names;
  json m = json::object();
  m["steps"] = table.rows.size();
  if (spec.task_space) {
    m["rmse_pos_m"] = per_output(all_pos, names, true, true);
    m["rmse_vel_mps"] = per_output(all_vel, names, true, true);
    m["max_err_pos_m"] = per_output(all_pos, names, false, false);
    m["rmse_pos_to_gp_mean_m"] = per_output(all_pos_gp, names, true, true);
    m["rmse_vel_to_gp_mean_mps"] = per_output(all_vel_gp, names, true, true);
    json corr = json::object();
    std::vector<double> stacked, stacked_ref;
    for (std::size_t i = 0; i < names.size(); ++i) {
      corr[names[i]] = number_or_null(pearson_correlation(velocity[i], velocity_ref[i]));
      stacked.insert(stacked.end(), velocity[i].begin(), velocity[i].end());
      stacked_ref.insert(stacked_ref.end(), velocity_ref[i].begin(), velocity_ref[i].end());
    }
    corr["all"] = number_or_null(pearson_correlation(stacked, stacked_ref));
    m["velocity_correlation"] = corr;
  } else {
    json rmse = json::object(), max_err = json::object(), rmse_gp = json::object(), rmse_vel = json::object();
    for (std::size_t k = 0; k < spec.regions.size(); ++k) {
      rmse[spec.regions[k].name] = per_output(region_ref[k], names, true, false);
      max_err[spec.regions[k].name] = per_output(region_ref[k], names, false, false);
      rmse_gp[spec.regions[k].name] = per_output(region_gp[k], names, true, false);
    }
    rmse["all"] = per_output(all_pos, names, true, false);
    max_err["all"] = per_output(all_pos, names, false, false);
    rmse_gp["all"] = per_output(all_pos_gp, names, true, false);
    m["rmse_rad"] = rmse;
    m["max_err_rad"] = max_err;
    m["rmse_to_gp_mean_rad"] = rmse_gp;
    m["rmse_vel_radps"] = per_output(all_vel, names, true, false);
    if (std::isfinite(spec.free_swing_end_s)) {
      m["free_swing_max_abs_tau"] = free_swing_tau;
      m["free_swing_steps"] = free_swing_rows;
    }
    if (std::isfinite(spec.low_variance_start_s) && spec.torque_limit_nm.size() == static_cast<std::size_t>(nq))
      m["region_entry"] = region_entry(spec, table, errors);
  }
  json v = json::object();
  for (std::size_t k = 0; k < spec.limits.size(); ++k) v[spec.limits[k].name] = std::max(0.0, violation[k]);
  if (!spec.torque_limit_nm.empty()) {
    if (static_cast<int>(spec.torque_limit_nm.size()) != nq)
      throw std::invalid_argument("metrics: torque_limit_nm has the wrong size");
    double tau_violation = 0.0;
    for (int j = 0; j < nq; ++j)
      tau_violation = std::max(
          tau_violation, max_abs_tau[static_cast<std::size_t>(j)] - spec.torque_limit_nm[static_cast<std::size_t>(j)]);
    v["tau_nm"] = tau_violation;
  }
  m["max_violation"] = v;
  json active = json::object();
  for (std::size_t k = 0; k < spec.limits.size(); ++k) active[spec.limits[k].name] = limit_active[k];
  m["limit_active_steps"] = active;
  m["limit_active_tolerance"] = spec.limit_active_tolerance;
  m["mean_abs_tau"] = number_or_null(mean_abs_tau_nm(table));
  m["max_abs_tau"] = *std::max_element(max_abs_tau.begin(), max_abs_tau.end());
  m["max_abs_tau_per_joint"] = max_abs_tau;
  m["relaxed_steps"] = relaxed;
  m["fallback_steps"] = fallback;
  m["qp_not_optimal_steps"] = not_optimal;
  m["torque_clipped_steps"] = clipped;
  m["max_slack"] = max_slack;
  m["qp_iterations"] = {{"mean", iterations_sum / static_cast<double>(table.rows.size())}, {"max", iterations_max}};
  const TorqueChange change = torque_change_per_step(table);
  m["torque_change_per_step_nm"] = {{"peak", change.peak_nm}, {"rms", change.rms_nm}};
  m["step_us"] = timing(step_us);
  m["step_parts_us"] = {{"gp_read", timing(gp_read_us)}, {"condense", timing(condense_us)}, {"qp", timing(qp_us)}};
  return m;
}

}  // namespace gpmpc::experiment
