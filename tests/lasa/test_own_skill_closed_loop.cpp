// The example skills of docs/own-skill, learned from their demonstrations
// (reach.toml in joint space, trace.toml in 2-D task space), run in closed
// loop in process against the simulated planar arm (10 % model error) as
// experiment_from_config builds them: the arm follows the demonstrations'
// mean, which is the experiment's reference.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"
#include "gpmpc/setup/config.hpp"

namespace core = gpmpc::core;
namespace ex = gpmpc::experiment;

namespace {

// The training targets (the demonstrations' mean, 50 Hz) at time t, by
// linear interpolation, held at the ends.
double mean_at(const core::GpTrainingData& d, double t_s) {
  if (t_s <= d.times_s.front()) return d.targets.front();
  if (t_s >= d.times_s.back()) return d.targets.back();
  const auto hi =
      static_cast<std::size_t>(std::upper_bound(d.times_s.begin(), d.times_s.end(), t_s) - d.times_s.begin());
  const double w = (t_s - d.times_s[hi - 1]) / (d.times_s[hi] - d.times_s[hi - 1]);
  return (1.0 - w) * d.targets[hi - 1] + w * d.targets[hi];
}

struct Tracking {
  double max_error = 0.0, rmse = 0.0, final_error = 0.0, max_abs_tau_nm = 0.0;  // rad or m
  int fallbacks = 0;
};

// Runs the configuration's skill in closed loop as gpmpc-experiment --config
// does (experiment_from_config); the true outputs' errors against the
// demonstrations' mean over the whole run and at its end, computed here from
// the training data, and the library's reference checked against that mean.
Tracking track(const gpmpc::setup::SystemConfig& config) {
  const ex::Experiment e = ex::experiment_from_config(config);
  CHECK(e.name == config.skill.name);
  CHECK(e.metrics.horizon == config.skill.horizon);
  CHECK(e.description["base"] == "demonstrations");
  Eigen::VectorXd y(2), yd(2);
  for (double t : {0.0, 0.37, 1.5, 2.999, 10.0}) {
    e.reference(t, y, yd);
    for (int i = 0; i < 2; ++i) {
      const core::GpTrainingData& d = config.skill.outputs[static_cast<std::size_t>(i)].training;
      CHECK(y(i) == Approx(mean_at(d, t)).margin(1e-12));
      CHECK(yd(i) == Approx((mean_at(d, t + 1e-3) - mean_at(d, t - 1e-3)) / 2e-3).margin(1e-9));
    }
  }
  const ex::ClosedLoopRun run = ex::run_closed_loop(e);
  REQUIRE(run.table.rows.size() == static_cast<std::size_t>(std::lround(e.spec.duration_s / e.spec.period_s)) + 1);
  Tracking r;
  double sum_sq = 0.0;
  int samples = 0;
  for (const ex::StepRecord& row : run.table.rows) {
    for (int i = 0; i < 2; ++i) {
      const double error = row.y(i) - mean_at(config.skill.outputs[static_cast<std::size_t>(i)].training, row.t_s);
      r.max_error = std::max(r.max_error, std::abs(error));
      sum_sq += error * error;
      ++samples;
      r.max_abs_tau_nm = std::max(r.max_abs_tau_nm, std::abs(row.tau_nm(i)));
      if (&row == &run.table.rows.back()) r.final_error = std::max(r.final_error, std::abs(error));
    }
    if (row.fallback != core::MpcFallback::kNone) ++r.fallbacks;
  }
  r.rmse = std::sqrt(sum_sq / samples);
  // The summary's errors are the same errors, per output.
  const nlohmann::json summary = ex::make_summary(e, run.table, &run);
  const char* key = e.metrics.task_space ? "rmse_pos_m" : "rmse_rad";
  const nlohmann::json& per_output = e.metrics.task_space ? summary[key] : summary[key]["all"];
  double summary_sum_sq = 0.0;
  for (const auto& o : config.skill.outputs) summary_sum_sq += std::pow(per_output[o.name].get<double>(), 2);
  CHECK(std::sqrt(summary_sum_sq / 2.0) == Approx(r.rmse).epsilon(1e-9));
  return r;
}

}  // namespace

TEST_CASE("the example reach skill tracks its demonstrations' mean in closed loop", "[lasa][experiment]") {
  const std::string file = GPMPC_OWN_SKILL_DIR "/reach.toml";
  const gpmpc::setup::SystemConfig config = gpmpc::setup::load_config(file);
  const Tracking as_written = track(config);
  CAPTURE(as_written.max_error, as_written.rmse, as_written.final_error, as_written.max_abs_tau_nm);
  CHECK(as_written.fallbacks == 0);
  CHECK(as_written.max_abs_tau_nm < 40.0);  // within the planar arm's actuators: never clipped
  // Measured: max 0.0213 rad, rmse 0.0095 rad, 0.0111 rad at the end
  // (with the observer below: 0.0208, 0.0072, 0.0007 rad). The
  // controller's model is 10 % heavier than the arm and, as the paper's
  // method, it has no offset correction: the gravity error leaves about
  // 11 mrad at rest, where the demonstrations' spread (the 5 mrad floor)
  // lets the GP cost weigh that offset against torque. The bounds leave
  // about 40 % of margin over the measured values.
  CHECK(as_written.rmse < 0.014);
  CHECK(as_written.max_error < 0.03);
  CHECK(as_written.final_error < 0.016);

  SECTION("with the disturbance observer the offset at rest goes") {
    std::ifstream in(file);
    std::ostringstream text;
    text << in.rdbuf() << "\n[skill.observer]\nenabled = true\n";
    const Tracking observed = track(gpmpc::setup::parse_config(text.str(), file));
    CAPTURE(observed.max_error, observed.rmse, observed.final_error);
    CHECK(observed.fallbacks == 0);
    CHECK(observed.final_error < 0.5 * as_written.final_error);
    CHECK(observed.rmse < as_written.rmse);
  }
}

TEST_CASE("the example trace skill draws its demonstrations' mean arc in closed loop", "[lasa][experiment]") {
  const Tracking trace = track(gpmpc::setup::load_config(GPMPC_OWN_SKILL_DIR "/trace.toml"));
  CAPTURE(trace.max_error, trace.rmse, trace.final_error, trace.max_abs_tau_nm);
  CHECK(trace.fallbacks == 0);
  CHECK(trace.max_abs_tau_nm < 40.0);
  // Measured: rmse 2.8 mm, max 10.9 mm, reached at the end: the same
  // gravity offset at rest as the reach's (the model 10 % heavier, no
  // observer), with the arc's 2 mm floor. Bounds with about 40 % margin.
  CHECK(trace.rmse < 0.004);
  CHECK(trace.max_error < 0.015);
  CHECK(trace.final_error < 0.015);
}
