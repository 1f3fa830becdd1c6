// --print-config round trip: every built-in configuration and every file in
// config/ prints, loads again as the same skill, field by field, and a
// short closed loop of the reloaded skill gives the same numbers, bit for
// bit. The LASA file needs the dataset and is skipped (with a warning)
// without it.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"
#include "lasa/lasa_test_support.hpp"
#include "support/config_files.hpp"

namespace ex = gpmpc::experiment;
namespace core = gpmpc::core;
namespace setup = gpmpc::setup;
namespace fs = std::filesystem;

namespace {

void check_same_gp(const core::GpSettings& a, const core::GpSettings& b) {
  CHECK(a.sigma_f == b.sigma_f);
  CHECK(a.length_scale_s == b.length_scale_s);
  CHECK(a.prior_mean == b.prior_mean);
  CHECK(a.extrapolation == b.extrapolation);
}

void check_same_planar(const core::PlanarTwoLinkParameters& a, const core::PlanarTwoLinkParameters& b) {
  CHECK(a.link1_length_m == b.link1_length_m);
  CHECK(a.link2_length_m == b.link2_length_m);
  CHECK(a.link1_mass_kg == b.link1_mass_kg);
  CHECK(a.link2_mass_kg == b.link2_mass_kg);
  CHECK(a.link1_com_m == b.link1_com_m);
  CHECK(a.link2_com_m == b.link2_com_m);
  CHECK(a.link1_inertia_kgm2 == b.link1_inertia_kgm2);
  CHECK(a.link2_inertia_kgm2 == b.link2_inertia_kgm2);
  CHECK(a.gravity_mps2 == b.gravity_mps2);
}

void check_same_model(const core::ArmModel& a, const core::ArmModel& b) {
  CHECK(a.kind == b.kind);
  check_same_planar(a.planar, b.planar);
  for (std::size_t i = 0; i < a.wam4.links.size(); ++i) {
    CAPTURE(i);
    CHECK(a.wam4.dh[i].a_m == b.wam4.dh[i].a_m);
    CHECK(a.wam4.dh[i].alpha_rad == b.wam4.dh[i].alpha_rad);
    CHECK(a.wam4.dh[i].d_m == b.wam4.dh[i].d_m);
    CHECK(a.wam4.dh[i].theta_offset_rad == b.wam4.dh[i].theta_offset_rad);
    CHECK(a.wam4.links[i].mass_kg == b.wam4.links[i].mass_kg);
    CHECK(a.wam4.links[i].com_m == b.wam4.links[i].com_m);
    CHECK(a.wam4.links[i].inertia_com_kgm2 == b.wam4.links[i].inertia_com_kgm2);
  }
  CHECK(a.wam4.rotor_inertia_kgm2 == b.wam4.rotor_inertia_kgm2);
  CHECK(a.wam4.tool_point_m == b.wam4.tool_point_m);
  CHECK(a.wam4.base_rotation == b.wam4.base_rotation);
  CHECK(a.wam4.base_position_m == b.wam4.base_position_m);
  CHECK(a.wam4.gravity_mps2 == b.wam4.gravity_mps2);
}

// Every field of the skill, so that a field the printer leaves out fails here.
void check_same_skill(const core::SkillSpec& a, const core::SkillSpec& b) {
  CHECK(a.name == b.name);
  check_same_model(a.model, b.model);
  CHECK(a.space == b.space);
  CHECK(a.task_rows == b.task_rows);
  REQUIRE(a.outputs.size() == b.outputs.size());
  for (std::size_t i = 0; i < a.outputs.size(); ++i) {
    CAPTURE(i);
    const core::OutputSpec &x = a.outputs[i], &y = b.outputs[i];
    CHECK(x.name == y.name);
    CHECK(x.training.times_s == y.training.times_s);
    CHECK(x.training.targets == y.training.targets);
    CHECK(x.training.noise_variances == y.training.noise_variances);
    check_same_gp(x.gp, y.gp);
    CHECK(x.wrap_angle == y.wrap_angle);
    CHECK(x.min == y.min);
    CHECK(x.max == y.max);
  }
  CHECK(a.horizon == b.horizon);
  CHECK(a.period_s == b.period_s);
  CHECK(a.duration_s == b.duration_s);
  CHECK(a.covariance == b.covariance);
  CHECK(a.position_weight == b.position_weight);
  CHECK(a.velocity_weight == b.velocity_weight);
  CHECK(a.torque_weight == b.torque_weight);
  CHECK(a.joint_velocity_damping == b.joint_velocity_damping);
  CHECK(a.acceleration_regularisation == b.acceleration_regularisation);
  CHECK(a.torque_min_nm == b.torque_min_nm);
  CHECK(a.torque_max_nm == b.torque_max_nm);
  CHECK(a.joint_min_rad == b.joint_min_rad);
  CHECK(a.joint_max_rad == b.joint_max_rad);
  CHECK(a.velocity_weight_outside_limits == b.velocity_weight_outside_limits);
  CHECK(a.slack_linear_weight == b.slack_linear_weight);
  CHECK(a.slack_quadratic_weight == b.slack_quadratic_weight);
  CHECK(a.disturbance_observer == b.disturbance_observer);
  CHECK(a.disturbance_gain == b.disturbance_gain);
  CHECK(a.qp.max_iterations == b.qp.max_iterations);
  CHECK(a.qp.time_budget_s == b.qp.time_budget_s);
  CHECK(a.qp.primal_tolerance == b.qp.primal_tolerance);
  CHECK(a.qp.dual_tolerance == b.qp.dual_tolerance);
  CHECK(a.qp.dependency_tolerance == b.qp.dependency_tolerance);
  CHECK(a.qp.compute_kkt_residuals == b.qp.compute_kkt_residuals);
  CHECK(a.qp.full_violation_scan == b.qp.full_violation_scan);
  CHECK(a.qp.stale_warm_start_fraction == b.qp.stale_warm_start_fraction);
  CHECK(a.qp.stale_warm_start_min_drops == b.qp.stale_warm_start_min_drops);
  CHECK(a.q0_rad == b.q0_rad);
  CHECK(a.qd0_radps == b.qd0_radps);
}

// Every field of the world.
void check_same_world(const core::World& a, const core::World& b) {
  CHECK(a.arm == b.arm);
  CHECK(a.wam4.products_of_inertia == b.wam4.products_of_inertia);
  CHECK(a.wam4.tool == b.wam4.tool);
  CHECK(a.wam4.rotor_inertia == b.wam4.rotor_inertia);
  check_same_planar(a.planar, b.planar);
  CHECK(a.model_error.relative_error == b.model_error.relative_error);
  CHECK(a.model_error.pattern == b.model_error.pattern);
  CHECK(a.sim_step_s == b.sim_step_s);
  CHECK(a.viscous_friction_nms == b.viscous_friction_nms);
}

// A short closed loop of the skill (its first 0.3 s), against the true arm.
ex::RecordTable short_run(const setup::SystemConfig& config) {
  ex::Experiment e;
  e.name = config.skill.name;
  e.world = config.world;
  e.spec = config.skill;
  e.spec.duration_s = 0.3;
  return ex::run_closed_loop(e).table;
}

void check_same_run(const ex::RecordTable& a, const ex::RecordTable& b) {
  REQUIRE(a.rows.size() == b.rows.size());
  for (std::size_t k = 0; k < a.rows.size(); ++k) {
    CAPTURE(k);
    const ex::StepRecord &x = a.rows[k], &y = b.rows[k];
    // Bit-identical: the same arithmetic on the same numbers.
    CHECK(x.q_rad == y.q_rad);
    CHECK(x.qd_radps == y.qd_radps);
    CHECK(x.tau_nm == y.tau_nm);
    CHECK(x.y == y.y);
    CHECK(x.gp_mean == y.gp_mean);
    CHECK(x.qp_iterations == y.qp_iterations);
  }
}

void check_round_trip(const setup::SystemConfig& config) {
  const std::string text = setup::to_toml(config);
  CAPTURE(text);
  const setup::SystemConfig again = setup::parse_config(text, config.source + " (printed)");
  check_same_world(config.world, again.world);
  check_same_skill(config.skill, again.skill);
  CHECK(again.skill_base == config.skill_base);
  CHECK(again.from_demonstrations == config.from_demonstrations);
  CHECK(again.warnings == config.warnings);
  check_same_run(short_run(config), short_run(again));
}

}  // namespace

TEST_CASE("every built-in configuration prints and reloads as the same skill and run", "[mpc][config]") {
  for (const std::string& name : setup::builtin_config_names()) {
    CAPTURE(name);
    check_round_trip(setup::builtin_config(name));
  }
}

TEST_CASE("every file in config/ prints and reloads as the same skill and run", "[mpc][config]") {
  const std::vector<fs::path> files = gpmpc::test::config_files(false);
  REQUIRE(files.size() >= 4);
  for (const fs::path& file : files) {
    CAPTURE(file.string());
    check_round_trip(setup::load_config(file.string()));
  }
}

TEST_CASE("every file in config/ learned from LASA prints and reloads as the same skill and run",
          "[mpc][config][lasa]") {
  const std::vector<fs::path> files = gpmpc::test::config_files(true);
  REQUIRE(!files.empty());
  if (gpmpc::test::skip_without_lasa(gpmpc::test::lasa_directory())) return;
  for (const fs::path& file : files) {
    CAPTURE(file.string());
    check_round_trip(setup::load_config(file.string()));
  }
}

TEST_CASE("a WAM skill learned from LASA keeps its per-axis GP prior means through --print-config", "[mpc][config]") {
  if (gpmpc::test::skip_without_lasa(gpmpc::test::lasa_directory())) return;
  const auto config = setup::load_config(std::string(GPMPC_CONFIG_DIR) + "/lasa-gshape.toml");
  REQUIRE(config.skill.outputs.size() == 3);
  // The axes' prior means differ (each the mean of its demonstrations).
  CHECK(config.skill.outputs[0].gp.prior_mean != config.skill.outputs[1].gp.prior_mean);
  const auto again = setup::parse_config(setup::to_toml(config), "printed.toml");
  for (std::size_t i = 0; i < 3; ++i)
    CHECK(again.skill.outputs[i].gp.prior_mean == config.skill.outputs[i].gp.prior_mean);
}
