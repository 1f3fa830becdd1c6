// The torque weight search and the velocity multiplier rule of
// experiment/weight_tuning.hpp: the selection logic on synthetic closed
// loops (weight → passed, mean |τ|), the pass criterion and the rule on
// synthetic data, and one small search on planar-joint in closed loop.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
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
using Trials = std::vector<ex::TorqueWeightTrial>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A synthetic closed loop: pass/fail and mean |τ| as functions of the weight.
std::function<ex::TorqueWeightResult(double)> synthetic(std::function<bool(double)> passes,
                                                        std::function<double(double)> tau) {
  return [passes, tau](double w) { return ex::TorqueWeightResult{passes(w), tau(w)}; };
}

// Mean |τ| quadratic in log10 of the weight with its minimum at `minimum`;
// `at_zero` for a zero weight.
std::function<double(double)> log_bowl(double minimum, double at_zero = 100.0) {
  return [minimum, at_zero](double w) {
    if (w <= 0.0) return at_zero;
    const double d = std::log10(w) - std::log10(minimum);
    return 1.0 + d * d;
  };
}

bool distinct_weights(const Trials& trials) {
  std::vector<double> w;
  for (const auto& t : trials) w.push_back(t.weight);
  std::sort(w.begin(), w.end());
  return std::adjacent_find(w.begin(), w.end()) == w.end();
}

// The least mean |τ| of the passing trials, by brute force.
double least_passing_tau(const Trials& trials) {
  double least = std::numeric_limits<double>::infinity();
  for (const auto& t : trials)
    if (t.passed) least = std::min(least, t.mean_abs_tau_nm);
  return least;
}

}  // namespace

TEST_CASE("torque weight search: the whole grid runs, without stopping at a failure", "[mpc]") {
  ex::TorqueWeightSearch search;  // 0, 1e-4 … 1
  search.refinement_steps = 0;
  Trials trials;
  // 1e-2 fails, 1e-1 passes again: pass/fail need not be monotone either.
  ex::search_torque_weight(search, synthetic([](double w) { return w != 1e-2 && w < 0.5; }, log_bowl(1e-3)), &trials);
  REQUIRE(trials.size() == search.grid.size());
  for (std::size_t i = 0; i < trials.size(); ++i) CHECK(trials[i].weight == search.grid[i]);
  CHECK_FALSE(trials[3].passed);
  CHECK(trials[4].passed);
  CHECK_FALSE(trials[5].passed);
  CHECK(trials[2].mean_abs_tau_nm == 1.0);
}

TEST_CASE("torque weight search: the least torque among passing, not the largest passing weight", "[mpc]") {
  // Mean |τ| falls to a minimum at 1e-3 and rises again; everything up to
  // 0.2 passes. The largest passing weight (0.1 or above) costs more torque.
  const int steps = GENERATE(0, 1, 3);
  CAPTURE(steps);
  ex::TorqueWeightSearch search;
  search.refinement_steps = steps;
  Trials trials;
  const auto tau = log_bowl(1e-3);
  const ex::TorqueWeightChoice c =
      ex::search_torque_weight(search, synthetic([](double w) { return w <= 0.2; }, tau), &trials);
  CHECK(trials.size() == search.grid.size() + 2 * static_cast<std::size_t>(steps));
  CHECK(distinct_weights(trials));
  REQUIRE(c.outcome == Outcome::kInterior);
  CHECK(c.weight == 1e-3);  // the minimum on a grid value: no midpoint beats it
  CHECK(c.mean_abs_tau_nm == 1.0);
  CHECK(c.mean_abs_tau_nm == least_passing_tau(trials));
  CHECK(c.largest_passing >= 0.1);
  CHECK(c.largest_passing <= 0.2);
  CHECK(c.largest_passing_mean_abs_tau_nm > c.mean_abs_tau_nm + 0.9);
  CHECK(c.first_failing == 1.0);
  CHECK_FALSE(c.passed_above_failure);
  // The neighbours close in by half a decade per step on each side.
  CHECK(std::log10(c.weight / c.lower_neighbour) == Approx(std::pow(0.5, steps)));
  CHECK(std::log10(c.upper_neighbour / c.weight) == Approx(std::pow(0.5, steps)));
  CHECK(c.passing + 1 == c.tried);
}

TEST_CASE("torque weight search: refinement narrows toward the torque's minimum", "[mpc]") {
  const double minimum = GENERATE(3e-3, 2.5e-2, 0.042);
  const int steps = GENERATE(0, 1, 2, 3, 5);
  CAPTURE(minimum, steps);
  ex::TorqueWeightSearch search;
  search.refinement_steps = steps;
  Trials trials;
  const ex::TorqueWeightChoice c =
      ex::search_torque_weight(search, synthetic([](double) { return true; }, log_bowl(minimum)), &trials);
  CHECK(trials.size() == search.grid.size() + 2 * static_cast<std::size_t>(steps));
  CHECK(distinct_weights(trials));
  REQUIRE(c.outcome == Outcome::kInterior);
  CHECK(c.mean_abs_tau_nm == least_passing_tau(trials));
  // The bracket of tried neighbours holds the minimum and halves each step.
  CHECK(c.lower_neighbour < minimum);
  CHECK(c.upper_neighbour > minimum);
  CHECK(std::log10(c.upper_neighbour / c.lower_neighbour) == Approx(2.0 * std::pow(0.5, steps)));
  CHECK(std::abs(std::log10(c.weight / minimum)) <= std::pow(0.5, steps + 1) + 1e-12);
  // Every refinement trial lies between the grid's neighbours of the minimum.
  for (std::size_t i = search.grid.size(); i < trials.size(); ++i) {
    CHECK(std::abs(std::log10(trials[i].weight / minimum)) < 1.0);
  }
}

TEST_CASE("torque weight search: the choice climbs to the pass boundary when torque falls across it", "[mpc]") {
  const int steps = GENERATE(1, 3, 4);
  CAPTURE(steps);
  ex::TorqueWeightSearch search;
  search.refinement_steps = steps;
  Trials trials;
  const ex::TorqueWeightChoice c = ex::search_torque_weight(
      search, synthetic([](double w) { return w <= 2e-3; }, [](double w) { return 10.0 - std::log10(w + 1e-9); }),
      &trials);
  CHECK(distinct_weights(trials));
  REQUIRE(c.outcome == Outcome::kInterior);
  CHECK(c.weight <= 2e-3);
  CHECK(c.upper_neighbour > 2e-3);
  CHECK(c.weight == c.largest_passing);  // here the two rules agree
  CHECK(c.upper_neighbour == c.first_failing);
  CHECK(std::log10(c.upper_neighbour / c.weight) == Approx(std::pow(0.5, steps)));
}

TEST_CASE("torque weight search: nothing passes", "[mpc]") {
  Trials trials;
  ex::TorqueWeightSearch search;
  const ex::TorqueWeightChoice c =
      ex::search_torque_weight(search, synthetic([](double) { return false; }, [](double) { return kNaN; }), &trials);
  CHECK(trials.size() == search.grid.size());  // nothing to refine around
  CHECK(c.outcome == Outcome::kNonePassed);
  CHECK(std::isnan(c.weight));
  CHECK(std::isnan(c.mean_abs_tau_nm));
  CHECK(std::isnan(c.largest_passing));
  CHECK(c.passing == 0);
  CHECK(c.tried == static_cast<int>(search.grid.size()));
  CHECK(c.first_failing == 0.0);
}

TEST_CASE("torque weight search: everything passes", "[mpc]") {
  ex::TorqueWeightSearch search;
  Trials trials;
  SECTION("equal torque: ties go to the larger weight") {
    const ex::TorqueWeightChoice c =
        ex::search_torque_weight(search, synthetic([](double) { return true; }, [](double) { return 2.0; }), &trials);
    CHECK(c.weight == 1.0);
    CHECK(c.outcome == Outcome::kAtEdge);
    CHECK(std::isnan(c.upper_neighbour));
    // Only the lower side is refined: one candidate per step.
    CHECK(trials.size() == search.grid.size() + 3);
    CHECK(trials.back().weight == Approx(std::pow(10.0, -0.125)));
  }
  SECTION("torque falling in the weight: the largest, at the edge") {
    const ex::TorqueWeightChoice c = ex::search_torque_weight(
        search, synthetic([](double) { return true; }, [](double w) { return 1.0 / (1.0 + w); }), &trials);
    CHECK(c.weight == 1.0);
    CHECK(c.outcome == Outcome::kAtEdge);
    CHECK(std::isnan(c.first_failing));
  }
  CHECK(distinct_weights(trials));
}

TEST_CASE("torque weight search: a zero neighbour gives a decade step", "[mpc]") {
  ex::TorqueWeightSearch search;
  search.grid = {0.0, 1e-4, 1e-3};
  Trials trials;
  SECTION("below a positive choice: w*/10") {
    search.refinement_steps = 1;
    const ex::TorqueWeightChoice c =
        ex::search_torque_weight(search, synthetic([](double) { return true; }, log_bowl(1e-4)), &trials);
    REQUIRE(trials.size() == 5);
    CHECK(trials[3].weight == Approx(1e-5));
    CHECK(trials[4].weight == Approx(std::sqrt(1e-4 * 1e-3)));
    CHECK(c.weight == 1e-4);
    CHECK(c.lower_neighbour == trials[3].weight);
  }
  SECTION("above a zero choice: the neighbour over 10, the lower side has none") {
    search.refinement_steps = 2;
    const ex::TorqueWeightChoice c = ex::search_torque_weight(
        search, synthetic([](double) { return true; }, [](double w) { return 1.0 + w; }), &trials);
    REQUIRE(trials.size() == 5);
    CHECK(trials[3].weight == Approx(1e-5));
    CHECK(trials[4].weight == Approx(1e-6));
    CHECK(c.weight == 0.0);
    CHECK(c.outcome == Outcome::kInterior);  // nothing lies below 0
  }
}

TEST_CASE("torque weight search: a candidate already tried is skipped", "[mpc]") {
  // Adjacent doubles: the geometric midpoint rounds onto an end.
  ex::TorqueWeightSearch search;
  search.grid = {1.0, std::nextafter(1.0, 2.0)};
  search.refinement_steps = 3;
  Trials trials;
  const ex::TorqueWeightChoice c =
      ex::search_torque_weight(search, synthetic([](double) { return true; }, [](double w) { return w; }), &trials);
  CHECK(trials.size() == 2);
  CHECK(c.weight == 1.0);
}

TEST_CASE("torque weight search: the next candidate follows the trials given", "[mpc]") {
  ex::TorqueWeightSearch search;
  search.grid = {1e-3, 1e-1};
  search.refinement_steps = 1;
  CHECK(ex::next_torque_weight(search, {}) == 1e-3);
  CHECK(ex::next_torque_weight(search, {{1e-3, false, 5.0}}) == 1e-1);  // no stop at a failure
  // 1e-1 passes with the least torque: its lower side only.
  const Trials grid = {{1e-3, true, 3.0}, {1e-1, true, 2.0}};
  CHECK(*ex::next_torque_weight(search, grid) == Approx(1e-2));
  Trials done = grid;
  done.push_back({std::sqrt(1e-3 * 1e-1), true, 1.0});
  CHECK_FALSE(ex::next_torque_weight(search, done));
  // Trials it did not ask for.
  CHECK_THROWS_AS(ex::next_torque_weight(search, {{2e-3, true, 1.0}}), std::invalid_argument);
  CHECK_THROWS_AS(ex::next_torque_weight(search, {{1e-3, true, 3.0}, {1e-1, true, 2.0}, {5e-3, true, 1.0}}),
                  std::invalid_argument);
  done.push_back({0.5, true, 1.0});
  CHECK_THROWS_AS(ex::next_torque_weight(search, done), std::invalid_argument);
  // Invalid ones.
  CHECK_THROWS_AS(ex::next_torque_weight(search, {{1e-3, true, kNaN}}), std::invalid_argument);
}

TEST_CASE("torque weight choice: least mean |tau| among passing, ties to the larger weight", "[mpc]") {
  const ex::TorqueWeightChoice c =
      ex::choose_torque_weight({{1e-4, true, 3.0}, {1e-2, false, 0.5}, {1e-3, true, 2.0}, {1e-1, true, 2.0}});
  CHECK(c.weight == 1e-1);  // 1e-3 ties; a failing weight's lower torque does not count
  CHECK(c.mean_abs_tau_nm == 2.0);
  CHECK(c.outcome == Outcome::kAtEdge);
  CHECK(c.lower_neighbour == 1e-2);
  CHECK(c.first_failing == 1e-2);
  CHECK(c.passed_above_failure);
  CHECK(c.passing == 3);
  CHECK(c.tried == 4);
  const ex::TorqueWeightChoice d = ex::choose_torque_weight({{1e-4, true, 3.0}, {1e-3, true, 1.0}, {1e-2, true, 2.0}});
  CHECK(d.weight == 1e-3);
  CHECK(d.outcome == Outcome::kInterior);
  CHECK(d.largest_passing == 1e-2);
  CHECK(d.largest_passing_mean_abs_tau_nm == 2.0);
  CHECK(ex::choose_torque_weight({}).outcome == Outcome::kNonePassed);
  CHECK(ex::choose_torque_weight({{1e-3, false, kNaN}}).outcome == Outcome::kNonePassed);
}

TEST_CASE("torque weight choice: invalid trials are refused", "[mpc]") {
  const double inf = std::numeric_limits<double>::infinity();
  const Trials bad = GENERATE_COPY(Trials{{-1e-3, true, 1.0}}, Trials{{kNaN, true, 1.0}}, Trials{{inf, false, 1.0}},
                                   Trials{{1e-3, true, kNaN}}, Trials{{1e-3, true, -1.0}}, Trials{{1e-3, false, inf}},
                                   Trials{{1e-3, true, 1.0}, {1e-2, false, 2.0}, {1e-3, false, 3.0}});
  CHECK_THROWS_AS(ex::choose_torque_weight(bad), std::invalid_argument);
  CHECK_THROWS_AS(ex::validate(bad), std::invalid_argument);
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
  s.refinement_steps = -1;
  CHECK_THROWS_AS(ex::validate(s), std::invalid_argument);
  s.refinement_steps = 0;
  CHECK_NOTHROW(ex::validate(s));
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

// planar-joint as built in, with a three-value grid and no refinement: the
// chosen weight's run meets the criterion and has the least mean |τ| of the
// passing runs.
TEST_CASE("torque weight search on planar-joint in closed loop", "[mpc]") {
  const ex::Experiment e = ex::experiment_from_config(gpmpc::setup::builtin_config("planar-joint"));
  ex::TorqueWeightSearch search;
  search.grid = {0.0, 1e-4, 1e-3};
  search.refinement_steps = 0;
  std::map<double, ex::TrackingWithinStd> results;
  Trials trials;
  const ex::TorqueWeightChoice choice = ex::search_torque_weight(
      search,
      [&](double weight) {
        ex::Experiment run = e;
        run.spec = ex::with_torque_weight(e.spec, weight);
        const ex::ClosedLoopRun r = ex::run_closed_loop(run);
        results[weight] = ex::tracking_within_noise_std(run.spec, r.table);
        // Mean |τ| over the applied commands (every row but the last) and the joints.
        double sum = 0.0;
        long count = 0;
        for (std::size_t k = 0; k + 1 < r.table.rows.size(); ++k) {
          sum += r.table.rows[k].tau_nm.cwiseAbs().sum();
          count += r.table.rows[k].tau_nm.size();
        }
        return ex::TorqueWeightResult{results[weight].passed, sum / static_cast<double>(count)};
      },
      &trials);
  REQUIRE(trials.size() == 3);
  REQUIRE(choice.outcome != Outcome::kNonePassed);
  CAPTURE(choice.weight, choice.mean_abs_tau_nm);
  const ex::TrackingWithinStd& chosen = results.at(choice.weight);
  CHECK(chosen.judged == 2 * 401);  // q1 and q2 over t ∈ [4, 8] s at 100 Hz
  CHECK(chosen.passed);
  CHECK(chosen.fraction >= ex::kDefaultWithinStdFraction);
  for (const auto& t : trials) {
    CHECK(t.mean_abs_tau_nm > 0.0);
    if (t.passed) CHECK(choice.mean_abs_tau_nm <= t.mean_abs_tau_nm);
  }
}
