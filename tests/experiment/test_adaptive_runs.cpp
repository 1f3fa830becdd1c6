// The closed loop's figures for the beyond-the-paper controllers: the
// torque change per step, and the adaptive model's trace against the true
// arm.
#include <catch2/catch.hpp>

#include <cmath>

#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/experiment/metrics.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"

namespace ex = gpmpc::experiment;
namespace core = gpmpc::core;

TEST_CASE("the torque change per step counts the applied commands only", "[mpc]") {
  ex::RecordTable table;
  table.num_joints = 2;
  table.output_names = {"q1", "q2"};
  const double taus[4][2] = {{0.0, 0.0}, {1.0, -2.0}, {4.0, -2.0}, {100.0, 100.0}};
  for (const auto& tau : taus) {
    ex::StepRecord r = ex::make_record(table);
    r.tau_nm = Eigen::Vector2d(tau[0], tau[1]);
    table.rows.push_back(r);
  }
  // The last row's command is not applied: the changes are (1, -2) and (3, 0).
  const ex::TorqueChange change = ex::torque_change_per_step(table);
  CHECK(change.peak_nm == 3.0);
  CHECK(change.rms_nm == Approx(std::sqrt((1.0 + 4.0 + 9.0) / 4.0)).epsilon(1e-15));
  table.rows.resize(2);
  CHECK(ex::torque_change_per_step(table).peak_nm == 0.0);
}

// planar-joint with a 20 % random model error: the adaptive model learns
// the arm (M and g closer to the truth at the end than the nominal's), and
// its trace and counters reach the summary.
TEST_CASE("planar-joint with the adaptive model: its trace and counters in the summary", "[mpc][adaptive]") {
  gpmpc::setup::SystemConfig config = gpmpc::setup::builtin_config("planar-joint");
  config.world.model_error = {0.2, core::ModelErrorPattern::kRandom, 3};
  config.skill.model = core::controller_arm_model(config.world);
  config.skill.adaptive_model = true;
  const ex::Experiment e = ex::experiment_from_config(config);
  const ex::ClosedLoopRun run = ex::run_closed_loop(e);
  REQUIRE(run.adaptive.enabled);
  CHECK(run.adaptive.samples.size() == 81);  // every 10 steps of 801, and the last
  const nlohmann::json s = ex::make_summary(e, run.table, &run);
  REQUIRE(s.contains("adaptive"));
  const nlohmann::json& a = s["adaptive"];
  INFO(a.dump(2));
  CHECK(a["updates"].get<int>() > 100);
  CHECK(a["resets"].get<int>() == 0);
  const nlohmann::json& end = a["model_error_last_quarter"];
  CHECK(end["nominal_mass_matrix"].get<double>() > 0.05);
  CHECK(end["mass_matrix"].get<double>() < 0.5 * end["nominal_mass_matrix"].get<double>());
  CHECK(end["gravity"].get<double>() < 0.5 * end["nominal_gravity"].get<double>());
  CHECK(s.contains("torque_change_per_step_nm"));
  // Without the adaptive model: no trace, no key.
  config.skill.adaptive_model = false;
  const ex::Experiment plain = ex::experiment_from_config(config);
  const ex::ClosedLoopRun plain_run = ex::run_closed_loop(plain);
  CHECK_FALSE(plain_run.adaptive.enabled);
  CHECK_FALSE(ex::make_summary(plain, plain_run.table, &plain_run).contains("adaptive"));
}
