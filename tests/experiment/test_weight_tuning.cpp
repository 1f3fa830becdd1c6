// The torque weight search and the velocity multiplier rule of
// experiment/weight_tuning.hpp: the selection logic on synthetic pass/fail
// rules, the pass criterion and the rule on synthetic data, and one small
// search on planar-joint in closed loop.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <vector>

#include "gpmpc/core/gp/time_gp.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"
#include "gpmpc/experiment/weight_tuning.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"

namespace ex = gpmpc::experiment;
namespace core = gpmpc::core;

namespace {

using Outcome = ex::TorqueWeightOutcome;

// A monotone rule: every weight up to the threshold passes.
std::function<bool(double)> passes_up_to(double threshold) {
  return [threshold](double w) { return w <= threshold; };
}

}  // namespace

TEST_CASE("torque weight search: monotone, bracketed by the grid, then bisected in log space", "[mpc]") {
  ex::TorqueWeightSearch search;  // 0, 1e-4 … 1, three bisection steps
  std::vector<ex::TorqueWeightTrial> trials;
  const ex::TorqueWeightChoice choice = ex::search_torque_weight(search, passes_up_to(3e-3), &trials);
  // The grid up to its first failure (1e-2), then three midpoints.
  REQUIRE(trials.size() == 7);
  CHECK(trials[0].weight == 0.0);
  CHECK(trials[3].weight == 1e-2);
  CHECK_FALSE(trials[3].passed);
  CHECK(trials[4].weight == Approx(std::sqrt(1e-3 * 1e-2)));  // 3.16e-3 fails
  CHECK_FALSE(trials[4].passed);
  CHECK(trials[5].weight == Approx(std::sqrt(1e-3 * trials[4].weight)));  // 1.78e-3 passes
  CHECK(trials[5].passed);
  CHECK(trials[6].weight == Approx(std::sqrt(trials[5].weight * trials[4].weight)));  // 2.37e-3 passes
  CHECK(trials[6].passed);
  CHECK(choice.outcome == Outcome::kBracketed);
  CHECK(choice.weight == trials[6].weight);
  CHECK(choice.first_failing == trials[4].weight);
  CHECK(choice.weight <= 3e-3);
  CHECK(choice.first_failing > 3e-3);
  CHECK_FALSE(choice.passed_above_failure);
}

TEST_CASE("torque weight search: each bisection step halves the bracket in log space", "[mpc]") {
  const int steps = GENERATE(0, 1, 2, 4, 6);
  const double threshold = GENERATE(1.3e-4, 4.2e-3, 0.09);
  CAPTURE(steps, threshold);
  ex::TorqueWeightSearch search;
  search.bisection_steps = steps;
  std::vector<ex::TorqueWeightTrial> trials;
  const ex::TorqueWeightChoice choice = ex::search_torque_weight(search, passes_up_to(threshold), &trials);
  REQUIRE(choice.outcome == Outcome::kBracketed);
  CHECK(choice.weight <= threshold);
  CHECK(choice.first_failing > threshold);
  // The grid's decades split 2^steps times.
  CHECK(std::log10(choice.first_failing / choice.weight) == Approx(std::pow(0.5, steps)));
  const std::size_t grid_runs = static_cast<std::size_t>(std::ceil(std::log10(threshold)) + 6);
  CHECK(trials.size() == grid_runs + static_cast<std::size_t>(steps));
}

TEST_CASE("torque weight search: nothing passes", "[mpc]") {
  std::vector<ex::TorqueWeightTrial> trials;
  const ex::TorqueWeightChoice choice = ex::search_torque_weight(
      ex::TorqueWeightSearch{}, [](double) { return false; }, &trials);
  REQUIRE(trials.size() == 1);  // the grid's first value fails: no bracket to search
  CHECK(choice.outcome == Outcome::kNonePassed);
  CHECK(std::isnan(choice.weight));
  CHECK(choice.first_failing == 0.0);
}

TEST_CASE("torque weight search: everything passes", "[mpc]") {
  ex::TorqueWeightSearch search;
  std::vector<ex::TorqueWeightTrial> trials;
  const ex::TorqueWeightChoice choice = ex::search_torque_weight(
      search, [](double) { return true; }, &trials);
  CHECK(trials.size() == search.grid.size());  // no failure: no bisection
  CHECK(choice.outcome == Outcome::kAllPassed);
  CHECK(choice.weight == search.grid.back());
  CHECK(std::isnan(choice.first_failing));
}

TEST_CASE("torque weight search: only a zero weight passes", "[mpc]") {
  std::vector<ex::TorqueWeightTrial> trials;
  const ex::TorqueWeightChoice choice = ex::search_torque_weight(ex::TorqueWeightSearch{}, passes_up_to(0.0), &trials);
  CHECK(trials.size() == 2);  // no bisection between 0 and 1e-4 in log space
  CHECK(choice.outcome == Outcome::kBracketed);
  CHECK(choice.weight == 0.0);
  CHECK(choice.first_failing == 1e-4);
}

TEST_CASE("torque weight search: the next candidate follows the trials given", "[mpc]") {
  ex::TorqueWeightSearch search;
  search.grid = {1e-3, 1e-1};
  search.bisection_steps = 1;
  CHECK(ex::next_torque_weight(search, {}) == 1e-3);
  CHECK(ex::next_torque_weight(search, {{1e-3, true}}) == 1e-1);
  CHECK(*ex::next_torque_weight(search, {{1e-3, true}, {1e-1, false}}) == Approx(1e-2));
  CHECK_FALSE(ex::next_torque_weight(search, {{1e-3, true}, {1e-1, false}, {std::sqrt(1e-3 * 1e-1), true}}));
  // Trials it did not ask for.
  CHECK_THROWS_AS(ex::next_torque_weight(search, {{2e-3, true}}), std::invalid_argument);
  CHECK_THROWS_AS(ex::next_torque_weight(search, {{1e-3, true}, {1e-1, false}, {5e-3, true}}), std::invalid_argument);
}

TEST_CASE("torque weight choice: the largest pass below the smallest failure, non-monotone flagged", "[mpc]") {
  const ex::TorqueWeightChoice c = ex::choose_torque_weight({{1e-4, true}, {1e-2, false}, {1e-3, true}, {1e-1, true}});
  CHECK(c.outcome == Outcome::kBracketed);
  CHECK(c.weight == 1e-3);
  CHECK(c.first_failing == 1e-2);
  CHECK(c.passed_above_failure);
  CHECK(ex::choose_torque_weight({}).outcome == Outcome::kNonePassed);
}

TEST_CASE("torque weight search settings are validated", "[mpc]") {
  ex::TorqueWeightSearch s;
  s.grid = {1e-3, 1e-4};
  CHECK_THROWS_AS(ex::validate(s), std::invalid_argument);
  s.grid = {-1e-3, 1e-4};
  CHECK_THROWS_AS(ex::validate(s), std::invalid_argument);
  s.grid = {};
  CHECK_THROWS_AS(ex::validate(s), std::invalid_argument);
  s.grid = {0.0, 1e-3};
  s.bisection_steps = -1;
  CHECK_THROWS_AS(ex::validate(s), std::invalid_argument);
}

TEST_CASE("within-std criterion: judged where the assigned noise is smallest and the reference within limits",
          "[mpc]") {
  core::SkillSpec spec;
  core::OutputSpec o;
  o.name = "y";
  o.training.times_s = {0.0, 1.0, 2.0, 3.0};
  o.training.targets = {0.0, 0.0, 0.0, 0.0};
  o.training.noise_variances = {1.0, 1.0, 0.01, 0.01};  // σn 1 then 0.1 from t = 2 s
  o.max = 0.5;
  spec.outputs.push_back(o);
  CHECK(ex::assigned_noise_std(o, 1.5) == Approx(std::sqrt(0.505)));
  CHECK(ex::assigned_noise_std(o, 9.0) == Approx(0.1));

  ex::RecordTable table;
  table.output_names = {"y"};
  const auto row = [](double t, double y, double y_ref) {
    ex::StepRecord r;
    r.t_s = t;
    r.y = Eigen::VectorXd::Constant(1, y);
    r.y_ref = Eigen::VectorXd::Constant(1, y_ref);
    return r;
  };
  table.rows = {row(0.0, 5.0, 0.0),    // σn 1: not judged
                row(2.0, 0.05, 0.0),   // within
                row(2.5, 0.2, 0.0),    // 2 σn off
                row(2.6, 0.0, 0.9),    // reference beyond its limit: not judged
                row(3.0, -0.1, 0.0)};  // on the boundary: within
  const ex::TrackingWithinStd w = ex::tracking_within_noise_std(spec, table, 0.6);
  CHECK(w.judged == 3);
  CHECK(w.within == 2);
  CHECK(w.fraction == Approx(2.0 / 3.0));
  CHECK(w.max_error_over_std == Approx(2.0));
  CHECK(w.passed);
  CHECK_FALSE(ex::tracking_within_noise_std(spec, table, 0.7).passed);
}

TEST_CASE("velocity multiplier: the median of r_v / r_p, clamped", "[mpc]") {
  const ex::VelocityMultiplier m = ex::velocity_multiplier_from_ratios({1.0, 2.0, 1.0, 4.0}, {8.0, 2.0, 3.0, 400.0});
  // r_v / r_p: 8, 1, 3, 100; median (3 + 8) / 2.
  CHECK(m.samples == 4);
  CHECK(m.unclamped == Approx(5.5));
  CHECK(m.multiplier == Approx(5.5));
  CHECK_FALSE(m.clamped);
  CHECK(m.position_ratio_median == Approx(1.5));
  CHECK(m.velocity_ratio_median == Approx(5.5));
  const ex::VelocityMultiplier low = ex::velocity_multiplier_from_ratios({2.0}, {1.0});
  CHECK(low.unclamped == Approx(0.5));
  CHECK(low.multiplier == 1.0);
  CHECK(low.clamped);
  CHECK(ex::velocity_multiplier_from_ratios({1.0}, {1e4}).multiplier == 100.0);
  CHECK(std::isnan(ex::velocity_multiplier_from_ratios({}, {}).multiplier));
  CHECK_THROWS_AS(ex::velocity_multiplier_from_ratios({1.0}, {}), std::invalid_argument);
}

TEST_CASE("velocity multiplier: exemplar velocity variance from finite differences", "[mpc]") {
  // Two exemplars moving at 1 and 3 units/s along dataset x, still along y.
  core::DemonstrationStatistics stats;
  stats.coordinate_names = {"x", "y"};
  stats.times_s = {0.0, 0.5, 1.0};
  stats.aligned_demos = {{{0.0, 0.5, 1.0}, {0.0, 0.0, 0.0}}, {{0.0, 1.5, 3.0}, {0.0, 0.0, 0.0}}};
  const core::LasaWorkspaceMapping mapping = core::lasa_wam_mapping();
  const double s = mapping.scale_m_per_unit;
  // Velocities s and 3s m/s at every sample: variance ((3 − 1) s)² / 2.
  for (double v : ex::lasa_exemplar_velocity_variance(stats, mapping, 0)) CHECK(v == Approx(2.0 * s * s));
  for (double v : ex::lasa_exemplar_velocity_variance(stats, mapping, 1)) CHECK(v == 0.0);
  stats.aligned_demos.pop_back();
  CHECK_THROWS_AS(ex::lasa_exemplar_velocity_variance(stats, mapping, 0), std::invalid_argument);
}

// planar-joint as built in, with a three-value grid and no bisection: the
// chosen weight's run meets the criterion and the next grid value's does not.
TEST_CASE("torque weight search on planar-joint in closed loop", "[mpc]") {
  const ex::Experiment e = ex::experiment_from_config(gpmpc::setup::builtin_config("planar-joint"));
  ex::TorqueWeightSearch search;
  search.grid = {0.0, 1e-4, 1e-3};
  search.bisection_steps = 0;
  std::map<double, ex::TrackingWithinStd> results;
  const ex::TorqueWeightChoice choice = ex::search_torque_weight(search, [&](double weight) {
    ex::Experiment run = e;
    run.spec = ex::with_torque_weight(e.spec, weight);
    const ex::ClosedLoopRun r = ex::run_closed_loop(run);
    results[weight] = ex::tracking_within_noise_std(run.spec, r.table);
    return results[weight].passed;
  });
  REQUIRE(choice.outcome == Outcome::kBracketed);
  CAPTURE(choice.weight, choice.first_failing);
  const ex::TrackingWithinStd& chosen = results.at(choice.weight);
  const ex::TrackingWithinStd& next = results.at(choice.first_failing);
  CHECK(chosen.judged == 2 * 401);  // q1 and q2 over t ∈ [4, 8] s at 100 Hz
  CHECK(chosen.fraction >= ex::kDefaultWithinStdFraction);
  CHECK(next.fraction < ex::kDefaultWithinStdFraction);
}
