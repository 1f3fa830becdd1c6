#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>

#include "gpmpc/experiment/metrics.hpp"
#include "gpmpc/experiment/records.hpp"

namespace ex = gpmpc::experiment;
namespace core = gpmpc::core;
using Catch::Matchers::Contains;

namespace {

ex::RecordTable table_of(int steps, std::vector<std::string> names) {
  ex::RecordTable t;
  t.num_joints = 2;
  t.output_names = std::move(names);
  for (int k = 0; k < steps; ++k) {
    ex::StepRecord r = ex::make_record(t);
    r.step = k;
    r.t_s = k * 0.01;
    r.qp_status = core::QpStatus::kOptimal;
    r.total_us = k;  // 0 … steps−1
    t.rows.push_back(r);
  }
  return t;
}

ex::MetricsSpec joint_spec() {
  ex::MetricsSpec s;
  s.wrap_angle = {true, true};
  s.regions = {{"static", 0.0, 2.0, false},
               {"middle", 2.0, 4.0, false},
               {"low", 4.0, 8.0, true},
               {"low_steady", 5.0, 8.0, true}};
  s.horizon = 20;
  s.period_s = 0.01;
  s.free_swing_end_s = 2.0;
  s.torque_limit_nm = {40.0, 40.0};
  return s;
}

}  // namespace

TEST_CASE("angle errors wrap to the half-open interval from -pi to pi", "[mpc]") {
  CHECK(ex::wrap_to_pi(-M_PI) == Approx(M_PI));
  CHECK(ex::wrap_to_pi(M_PI) == Approx(M_PI));
  CHECK(ex::wrap_to_pi(2 * M_PI + 0.25) == Approx(0.25));
  CHECK(ex::wrap_to_pi(-4 * M_PI - 0.25) == Approx(-0.25));
  CHECK(ex::output_error(7.0, 0.5, false) == Approx(6.5));
  CHECK(ex::output_error(0.5 + 6 * M_PI + 0.1, 0.5, true) == Approx(0.1));
}

TEST_CASE("joint metrics per region on a table with known errors", "[mpc]") {
  ex::RecordTable t = table_of(801, {"q1", "q2"});
  for (auto& r : t.rows) {
    const double e1 = r.t_s < 2.0 - 1e-9 ? 0.1 : (r.t_s < 4.0 - 1e-9 ? 0.2 : 0.05);
    r.y_ref << 1.0, -1.0;
    r.y << 1.0 + e1, -1.0 + 2 * M_PI - 0.03;  // q2: one turn away, error −0.03 after wrapping
    r.gp_mean = r.y_ref;
    const bool free_swing = r.t_s + 0.2 < 2.0 - 1e-9;
    r.tau_nm << (free_swing ? 0.05 : 5.0), (free_swing ? -0.01 : -1.0);
  }
  t.rows[450].y(0) = 1.0 + 0.3;  // t = 4.5 s: in low, not in low_steady
  const auto m = ex::compute_metrics(joint_spec(), t);
  CHECK(m["rmse_rad"]["static"]["q1"].get<double>() == Approx(0.1));
  CHECK(m["rmse_rad"]["middle"]["q1"].get<double>() == Approx(0.2));
  CHECK(m["rmse_rad"]["low_steady"]["q1"].get<double>() == Approx(0.05));
  CHECK(m["rmse_rad"]["low"]["q1"].get<double>() == Approx(std::sqrt((400 * 0.0025 + 0.09) / 401)));
  CHECK(m["max_err_rad"]["low"]["q1"].get<double>() == Approx(0.3));
  CHECK(m["max_err_rad"]["low_steady"]["q1"].get<double>() == Approx(0.05));
  CHECK(m["rmse_rad"]["static"]["q2"].get<double>() == Approx(0.03));
  CHECK(m["max_err_rad"]["all"]["q2"].get<double>() == Approx(0.03));
  // Horizon end t + 0.2 s before 2 s: steps 0 … 179.
  CHECK(m["free_swing_max_abs_tau"].get<double>() == Approx(0.05));
  CHECK(m["free_swing_steps"].get<int>() == 180);
  CHECK(m["max_abs_tau"].get<double>() == Approx(5.0));
  CHECK(m["max_violation"]["tau_nm"].get<double>() == 0.0);
  CHECK(m["step_us"]["median"].get<double>() == 400.0);
  CHECK(m["step_us"]["p99"].get<double>() == 792.0);  // nearest rank ceil(0.99 · 801) = 793
  CHECK(m["step_us"]["max"].get<double>() == 800.0);
}

TEST_CASE("a row's region is its step's: clock jitter of a real-time run moves no row across a boundary", "[mpc]") {
  ex::RecordTable grid = table_of(801, {"q1", "q2"});
  for (auto& r : grid.rows) {
    r.y << 0.01 * r.step, 0.0;  // each step's error is its own: a moved row changes the RMSE
    r.tau_nm << 0.001 * r.step, 0.0;
  }
  ex::RecordTable jittered = grid;
  for (auto& r : jittered.rows) r.t_s += (r.step % 2 == 0 ? -1 : 1) * 1e-4;  // ±0.1 ms, as the daemon's clock
  const auto a = ex::compute_metrics(joint_spec(), grid);
  const auto b = ex::compute_metrics(joint_spec(), jittered);
  for (const char* region : {"static", "middle", "low", "low_steady"})
    CHECK(b["rmse_rad"][region]["q1"].get<double>() == a["rmse_rad"][region]["q1"].get<double>());
  CHECK(b["free_swing_steps"].get<int>() == 180);
  CHECK(b["free_swing_max_abs_tau"].get<double>() == Approx(0.179));  // step 180 (t = 1.7999 s) is out
}

TEST_CASE("task metrics: RMSE and limit violations and counts", "[mpc]") {
  ex::RecordTable t = table_of(100, {"y", "z"});
  for (auto& r : t.rows) {
    r.y_ref << 0.5, 0.5;
    r.y << 0.53, 0.46;  // errors 0.03, −0.04: norm 0.05
    r.yd_ref << 0.1, 0.0;
    r.yd << 0.1, 0.02;
    r.q_rad << 0.0, 1.0;
  }
  t.rows[10].y(0) = 0.8005;   // y ≤ 0.8 by 0.5 mm
  t.rows[20].y(1) = 0.39;     // z ≥ 0.4 by 10 mm
  t.rows[30].q_rad(1) = 2.1;  // q2 ≤ 2 by 0.1 rad
  t.rows[40].tau_nm << -41.0, 0.0;
  t.rows[50].relaxed = true;
  t.rows[60].fallback = core::MpcFallback::kShiftedPlan;
  t.rows[60].qp_status = core::QpStatus::kIterationLimit;
  ex::MetricsSpec s;
  s.task_space = true;
  s.wrap_angle = {false, false};
  s.torque_limit_nm = {40.0, 40.0};
  s.limits = {{"q2_max_rad", ex::Limit::Target::kJoint, 1, true, 2.0},
              {"y_max_m", ex::Limit::Target::kOutput, 0, true, 0.8},
              {"z_min_m", ex::Limit::Target::kOutput, 1, false, 0.4}};
  for (auto& r : t.rows) r.y(0) = r.step == 10 ? r.y(0) : 0.53;
  const auto m = ex::compute_metrics(s, t);
  CHECK(m["max_violation"]["y_max_m"].get<double>() == Approx(0.0005));
  CHECK(m["max_violation"]["z_min_m"].get<double>() == Approx(0.01));
  CHECK(m["max_violation"]["q2_max_rad"].get<double>() == Approx(0.1));
  CHECK(m["max_violation"]["tau_nm"].get<double>() == Approx(1.0));
  CHECK(m["rmse_vel_mps"]["z"].get<double>() == Approx(0.02));
  CHECK(m["rmse_vel_mps"]["y"].get<double>() == Approx(0.0).margin(1e-15));
  CHECK(m["relaxed_steps"].get<int>() == 1);
  CHECK(m["fallback_steps"].get<int>() == 1);
  CHECK(m["qp_not_optimal_steps"].get<int>() == 1);
  // Without the outliers the position RMSE norm is 0.05.
  ex::RecordTable clean = t;
  clean.rows[10].y(0) = 0.53;
  clean.rows[20].y(1) = 0.46;
  CHECK(ex::compute_metrics(s, clean)["rmse_pos_m"]["norm"].get<double>() == Approx(0.05));
}

TEST_CASE("metrics reject an empty table or mismatched sizes", "[mpc]") {
  ex::RecordTable t = table_of(0, {"q1", "q2"});
  CHECK_THROWS_WITH(ex::compute_metrics(joint_spec(), t), Contains("empty"));
  t = table_of(3, {"q1", "q2"});
  ex::MetricsSpec s = joint_spec();
  s.wrap_angle = {true};
  CHECK_THROWS_WITH(ex::compute_metrics(s, t), Contains("wrap_angle"));
}

TEST_CASE("the record CSV reads back what was written", "[mpc]") {
  ex::RecordTable t = table_of(5, {"y", "z"});
  for (auto& r : t.rows) {
    r.q_rad << 0.1 * r.step, -0.2;
    r.tau_nm << 1.5, -2.25;
    r.gp_std << 0.01, 0.02;
    r.relaxed = r.step == 2;
  }
  t.rows[3].fallback = core::MpcFallback::kHold;
  t.rows[3].qp_status = core::QpStatus::kInfeasible;
  std::stringstream csv;
  ex::write_csv(t, csv);
  const ex::RecordTable back = ex::read_csv(csv);
  REQUIRE(back.rows.size() == 5);
  CHECK(back.num_joints == 2);
  CHECK(back.output_names == t.output_names);
  CHECK(back.rows[4].q_rad(0) == Approx(0.4));
  CHECK(back.rows[1].tau_nm(1) == -2.25);
  CHECK(back.rows[0].gp_std(1) == 0.02);
  CHECK(back.rows[2].relaxed);
  CHECK(back.rows[3].fallback == core::MpcFallback::kHold);
  CHECK(back.rows[3].qp_status == core::QpStatus::kInfeasible);
  std::stringstream bad("step,t_s,q1_rad\n0,0,0\n");
  CHECK_THROWS_WITH(ex::read_csv(bad), Contains("record CSV"));
}

TEST_CASE("region entry: the first step at the torque limit and the convergence after the low region enters", "[mpc]") {
  ex::RecordTable t = table_of(801, {"q1", "q2"});
  for (auto& r : t.rows) {
    r.y_ref << 1.0, 1.0;
    // Error 0.5 rad until 4.3 s, 0.01 after, except one excursion at 5 s.
    const double e = r.t_s < 4.3 - 1e-9 ? 0.5 : 0.01;
    r.y << 1.0 + e, 1.0;
    r.gp_mean = r.y_ref;
    r.tau_nm << 10.0, 0.0;
  }
  t.rows[500].y(0) = 1.2;             // t = 5 s: above the threshold once
  t.rows[300].tau_nm << 40.0, 0.0;    // before the entry at 3.8 s: not counted
  t.rows[382].tau_nm << 0.0, -39.98;  // 3.82 s: at the limit within 0.1 %
  ex::MetricsSpec s = joint_spec();
  s.low_variance_start_s = 4.0;
  const auto m = ex::compute_metrics(s, t);
  const auto& e = m["region_entry"];
  CHECK(e["entry_s"].get<double>() == Approx(3.8));
  CHECK(e["first_max_torque_s"].get<double>() == Approx(3.82));
  CHECK(e["first_max_torque_after_entry_s"].get<double>() == Approx(0.02));
  CHECK(e["first_converged_s"].get<double>() == Approx(4.3));
  CHECK(e["first_converged_after_start_s"].get<double>() == Approx(0.3));
  CHECK(e["stays_converged_s"].get<double>() == Approx(5.01));
  CHECK(e["stays_converged_after_start_s"].get<double>() == Approx(1.01));

  // Never at the limit, never converged: null, not a number.
  for (auto& r : t.rows) {
    r.tau_nm << 1.0, 1.0;
    r.y(0) = 1.5;
  }
  const auto never = ex::compute_metrics(s, t)["region_entry"];
  CHECK(never["first_max_torque_s"].is_null());
  CHECK(never["first_converged_s"].is_null());
  CHECK(never["stays_converged_s"].is_null());
  // Without a low-variance start, no region_entry.
  CHECK_FALSE(ex::compute_metrics(joint_spec(), t).contains("region_entry"));
}

TEST_CASE("steps on a limit and the velocity correlation of a task run", "[mpc]") {
  ex::RecordTable t = table_of(100, {"y", "z"});
  for (auto& r : t.rows) {
    const double s = std::sin(0.1 * r.step);
    r.y_ref << 0.5, 0.5;
    r.y << 0.79, 0.5;  // 10 mm inside y <= 0.8: not on it
    r.yd_ref << s, 2.0 * s;
    r.yd << 3.0 * s + 1.0, -s;  // y: a scaled, shifted copy (correlation 1); z: mirrored (−1)
    r.q_rad << 0.0, 1.0;
  }
  for (int k : {5, 6, 7}) t.rows[static_cast<std::size_t>(k)].y(0) = 0.7995;  // within 1 mm
  t.rows[8].y(0) = 0.81;                                                      // beyond
  ex::MetricsSpec s;
  s.task_space = true;
  s.wrap_angle = {false, false};
  s.limits = {{"y_max_m", ex::Limit::Target::kOutput, 0, true, 0.8},
              {"z_min_m", ex::Limit::Target::kOutput, 1, false, 0.4}};
  const auto m = ex::compute_metrics(s, t);
  CHECK(m["limit_active_steps"]["y_max_m"].get<int>() == 4);
  CHECK(m["limit_active_steps"]["z_min_m"].get<int>() == 0);
  CHECK(m["velocity_correlation"]["y"].get<double>() == Approx(1.0));
  CHECK(m["velocity_correlation"]["z"].get<double>() == Approx(-1.0));
  CHECK(m["velocity_correlation"]["all"].get<double>() < 1.0);
  // A constant velocity has no correlation: null.
  for (auto& r : t.rows) r.yd << 0.2, 0.2;
  CHECK(ex::compute_metrics(s, t)["velocity_correlation"]["y"].is_null());
}
