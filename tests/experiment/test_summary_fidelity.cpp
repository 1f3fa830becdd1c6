// A summary describes the run that was made: an experiment built from a
// configuration carries that configuration's skill, name, limits and
// controller settings, never the built-in skill of its base.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"

namespace ex = gpmpc::experiment;
using Catch::Matchers::Contains;
using gpmpc::setup::load_config;
using gpmpc::setup::parse_config;

namespace {

// tests/experiment/own-task.toml: every setting differs from the built-in
// planar-task's, and its start violates its z limit by 0.15 m.
const std::string kOwnTaskFile = std::string(GPMPC_TEST_EXPERIMENT_DIR) + "/own-task.toml";

}  // namespace

TEST_CASE("a summary from a configuration reports that configuration, not its base's built-in skill", "[mpc]") {
  const auto config = load_config(kOwnTaskFile);
  const ex::Experiment e = ex::experiment_from_config(config);
  CHECK(e.name == "own-task");
  CHECK(e.spec.horizon == 45);
  CHECK(e.metrics.horizon == 45);
  CHECK(e.metrics.torque_limit_nm == std::vector<double>{30.0, 30.0});

  const ex::ClosedLoopRun run = ex::run_closed_loop(e);
  const nlohmann::json s = ex::make_summary(e, run.table, &run);
  CHECK(s["experiment"] == "own-task");
  CHECK(s["base"] == "planar-task");
  CHECK(s["config"] == kOwnTaskFile);
  CHECK(s["steps"].get<int>() == 151);

  const auto& c = s["controller"];
  CHECK(c["horizon"].get<int>() == 45);
  CHECK(c["duration_s"].get<double>() == 1.5);
  CHECK(c["torque_limit_nm"] == nlohmann::json({30.0, 30.0}));
  CHECK(c["torque_min_nm"] == nlohmann::json({-30.0, -30.0}));
  CHECK(c["torque_weight"] == nlohmann::json({0.01, 0.01}));
  CHECK(s["simulator"]["torque_saturation_nm"] == nlohmann::json({30.0, 30.0}));

  // The limit lines of the plots and the violations use the configured limits.
  bool found = false;
  for (const auto& limit : s["limits"]) {
    if (limit["name"] != "z_min_m") continue;
    found = true;
    CHECK(limit["value"].get<double>() == 0.65);
    CHECK(limit["side"] == "min");
  }
  CHECK(found);
  CHECK(s["max_violation"]["z_min_m"].get<double>() >= 0.15 - 1e-9);
  CHECK(s["max_violation_1khz"]["z_min_m"].get<double>() >= 0.15 - 1e-9);
  CHECK(s["max_abs_tau"].get<double>() <= 30.0 + 1e-9);
  CHECK(s["max_violation"]["tau_nm"].get<double>() == 0.0);

  // The start is the base's, outside the configured limit: said, not hidden.
  REQUIRE(s.contains("config_warnings"));
  CHECK_THAT(s["config_warnings"][0].get<std::string>(), Contains("output z") && Contains("below"));
  CHECK(s["reachability"]["grid"].get<std::string>().find("[0, 1.5] s") != std::string::npos);
}

TEST_CASE("a configuration's own start and GP settings reach the summary", "[mpc]") {
  const auto config = parse_config(std::string("config_version = 1\n[skill]\nbase = \"planar-joint\"\n"
                                               "[skill.gp]\nsigma_f = [30.0, 20.0]\n"
                                               "[skill.start]\nq_rad = [0.5, -0.25]\n"),
                                   "own-joint.toml");
  const ex::Experiment e = ex::experiment_from_config(config);
  CHECK(e.description["controller"]["gp_sigma_f"] == nlohmann::json({{"q1", 30.0}, {"q2", 20.0}}));
  CHECK(e.description["controller"]["start_q_rad"] == nlohmann::json({0.5, -0.25}));
  CHECK_THAT(e.description["start"].get<std::string>(), Contains("as configured"));
  CHECK(e.name == "planar-joint");  // no name of its own: the base's
}

TEST_CASE("the built-in experiments are their built-in configurations", "[mpc]") {
  for (const std::string& name : ex::paper_experiment_names()) {
    CAPTURE(name);
    const ex::Experiment builtin = ex::paper_experiment(name, false);
    const ex::Experiment from_config = ex::experiment_from_config(gpmpc::setup::builtin_config(name));
    CHECK(builtin.name == name);
    CHECK(builtin.description == from_config.description);
    CHECK(builtin.metrics.limits.size() == from_config.metrics.limits.size());
    CHECK(builtin.metrics.torque_limit_nm == from_config.metrics.torque_limit_nm);
    CHECK(builtin.spec.horizon == from_config.spec.horizon);
    CHECK_FALSE(builtin.description.contains("config_warnings"));
  }
  // planar-task checks the base's three limits, by the names the plots use.
  const ex::Experiment task = ex::paper_experiment("planar-task", false);
  REQUIRE(task.metrics.limits.size() == 3);
  CHECK(task.metrics.limits[0].name == "q2_max_rad");
  CHECK(task.metrics.limits[1].name == "y_max_m");
  CHECK(task.metrics.limits[2].name == "z_min_m");
  CHECK(ex::paper_experiment("planar-joint", false).metrics.limits.empty());
}

TEST_CASE("a configuration that is not a planar experiment is refused by its base", "[mpc]") {
  auto config = gpmpc::setup::builtin_config("planar-joint");
  config.skill_base = "lasa-wam4";
  CHECK_THROWS_WITH(ex::experiment_from_config(config), Contains("lasa-wam4"));
}

TEST_CASE("a placed planar task is measured against its placed path", "[mpc]") {
  const auto config = parse_config(
      "config_version = 1\n[skill]\nbase = \"planar-task\"\n"
      "[skill.placement]\nscale = 0.4\nbase_y_m = 0.5\n",
      "placed.toml");
  const ex::Experiment e = ex::experiment_from_config(config);
  Eigen::VectorXd y(2), yd(2);
  for (double t : {0.0, 1.7, 4.2}) {
    e.reference(t, y, yd);
    const auto placed = gpmpc::core::placed_task_reference(t, config.placement);
    CHECK(y(0) == Approx(placed[0]));
    CHECK(y(1) == Approx(placed[1]));
  }
  CHECK(e.description["scale"].get<double>() == 0.4);
  CHECK(e.description["base_in_printed_coordinates_m"] == nlohmann::json({0.5, 0.0}));
  // Reachability of the placed path, not of the default one.
  CHECK(e.description["reachability"] != ex::planar_task_reachability(config.world, config.skill));
  CHECK(e.description["reachability"] == ex::planar_task_reachability(config.world, config.skill, config.placement));
}
