// The world apart from the controller: a skill carries only the model the
// controller predicts with, derived from the world's true arm and its model
// error; the world's own settings are checked where it is used.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstddef>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/core/skill/world.hpp"

namespace core = gpmpc::core;
using Catch::Matchers::Contains;

TEST_CASE("the skill's model is the world's arm with the world's model error", "[mpc]") {
  core::World world = core::planar_paper_world();
  const core::PlanarTwoLinkParameters& truth = world.planar;
  SECTION("the paper's 10 % uniform error: both links heavier") {
    const core::SkillSpec skill = core::planar_joint_skill(world);
    CHECK(skill.model.kind == core::ArmKind::kPlanar2);
    CHECK(skill.model.planar.link1_mass_kg == Approx(1.1 * truth.link1_mass_kg));
    CHECK(skill.model.planar.link2_inertia_kgm2 == Approx(1.1 * truth.link2_inertia_kgm2));
    CHECK(skill.model.planar.link1_length_m == truth.link1_length_m);  // kinematics are not scaled
  }
  SECTION("no error: the model is the truth") {
    world.model_error.relative_error = 0.0;
    const core::SkillSpec skill = core::planar_task_skill(1.0, {}, world);
    CHECK(skill.model.planar.link1_mass_kg == truth.link1_mass_kg);
    CHECK(skill.model.planar.link2_mass_kg == truth.link2_mass_kg);
  }
  SECTION("a different true arm: the model follows it") {
    world.planar.link2_mass_kg = 4.0;
    world.model_error = {0.2, core::ModelErrorPattern::kAlternating};
    const core::SkillSpec skill = core::planar_joint_skill(world);
    CHECK(skill.model.planar.link1_mass_kg == Approx(1.2 * truth.link1_mass_kg));
    CHECK(skill.model.planar.link2_mass_kg == Approx(0.8 * 4.0));
  }
}

TEST_CASE("the WAM's model carries the error on every link, its kinematics unchanged", "[mpc]") {
  core::World world;
  world.arm = core::ArmKind::kWam4;
  world.model_error = {0.1, core::ModelErrorPattern::kAlternating};
  const core::ArmModel model = core::controller_arm_model(world);
  const auto truth = core::wam4_parameters(world.wam4);
  REQUIRE(model.kind == core::ArmKind::kWam4);
  for (std::size_t i = 0; i < truth.links.size(); ++i) {
    CAPTURE(i);
    const double factor = i % 2 == 0 ? 1.1 : 0.9;  // link i + 1: odd heavier, even lighter
    CHECK(model.wam4.links[i].mass_kg == Approx(factor * truth.links[i].mass_kg));
    CHECK(model.wam4.links[i].com_m == truth.links[i].com_m);
    CHECK(model.wam4.dh[i].a_m == truth.dh[i].a_m);
  }
  CHECK(model.wam4.tool_point_m == truth.tool_point_m);
}

TEST_CASE("a world is checked: integrator step, friction, model error, and the skill's arm", "[mpc]") {
  core::World world = core::planar_paper_world();
  core::validate(world);
  const core::SkillSpec skill = core::planar_joint_skill(world);
  core::validate(world, skill);
  SECTION("step") {
    world.sim_step_s = 0.0;
    CHECK_THROWS_WITH(core::validate(world), Contains("sim_step_s"));
    world.sim_step_s = std::nan("");
    CHECK_THROWS_WITH(core::validate(world), Contains("sim_step_s"));
  }
  SECTION("friction") {
    world.viscous_friction_nms = {0.1, 0.2, 0.3};
    CHECK_THROWS_WITH(core::validate(world), Contains("viscous_friction_nms has 3 entries"));
    world.viscous_friction_nms = {0.1, -0.2};
    CHECK_THROWS_WITH(core::validate(world), Contains("viscous_friction_nms[1]"));
    world.viscous_friction_nms = {0.1, 0.2};
    core::validate(world);
  }
  SECTION("model error") {
    world.model_error.relative_error = 1.0;
    CHECK_THROWS_AS(core::validate(world), core::SetupError);
    CHECK_THROWS_AS(core::controller_arm_model(world), core::SetupError);
  }
  SECTION("a skill made for another arm") {
    world.arm = core::ArmKind::kWam4;
    CHECK_THROWS_WITH(core::validate(world, skill), Contains("planar2") && Contains("wam4"));
    CHECK_THROWS_AS(core::planar_joint_skill(world), core::SetupError);
  }
}
