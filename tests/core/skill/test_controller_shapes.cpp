// The list of compiled controller shapes is the one make_skill_controller
// builds from, and validate() refuses any other shape before training.
#include <catch2/catch.hpp>

#include <string>

#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"

namespace core = gpmpc::core;
using Catch::Matchers::Contains;

TEST_CASE("the built controller shapes are listed, and only they are built", "[mpc]") {
  const auto& shapes = core::built_controller_shapes();
  REQUIRE(shapes.size() == 4);
  CHECK(core::controller_shape_built(core::ArmKind::kPlanar2, 20, 2));
  CHECK(core::controller_shape_built(core::ArmKind::kPlanar2, 45, 2));
  CHECK(core::controller_shape_built(core::ArmKind::kWam4, 45, 3));
  CHECK(core::controller_shape_built(core::ArmKind::kWam4, 45, 4));
  CHECK_FALSE(core::controller_shape_built(core::ArmKind::kPlanar2, 30, 2));
  CHECK_FALSE(core::controller_shape_built(core::ArmKind::kPlanar2, 20, 3));
  CHECK_FALSE(core::controller_shape_built(core::ArmKind::kWam4, 20, 3));
  for (const auto& s : shapes) CHECK(core::controller_shape_built(s.arm, s.horizon, s.outputs));
  CHECK(core::supported_controller_shapes() ==
        "planar2: N = 20 or 45 with 2 outputs; wam4: N = 45 with 3 or 4 outputs");

  // Every planar shape listed builds; the planar arm's skills have 2 outputs.
  for (const auto& s : shapes) {
    if (s.arm != core::ArmKind::kPlanar2) continue;
    CAPTURE(s.horizon);
    core::SkillSpec spec = core::planar_joint_skill();
    spec.horizon = s.horizon;
    CHECK(core::make_skill_controller(spec)->horizon() == s.horizon);
  }
}

TEST_CASE("validate refuses a shape that is not built, naming the built ones", "[mpc]") {
  core::SkillSpec spec = core::planar_task_skill(1.0);
  spec.horizon = 30;
  CHECK_THROWS_WITH(core::validate(spec), Contains("N = 30") && Contains("planar2: N = 20 or 45 with 2 outputs"));
}
