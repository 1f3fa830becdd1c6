// The list of compiled controller shapes is the one make_skill_controller
// builds from, and validate() refuses any other shape before training.
#include <catch2/catch.hpp>

#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/core/skill/world.hpp"

namespace core = gpmpc::core;
using Catch::Matchers::Contains;

// The shapes of the build option, "joints:outputs:N,..." (tests/core/skill/CMakeLists.txt).
std::vector<core::ControllerShape> configured_shapes() {
  std::vector<core::ControllerShape> shapes;
  std::istringstream list(GPMPC_TEST_CONTROLLER_SHAPES);
  std::string entry;
  while (std::getline(list, entry, ',')) {
    core::ControllerShape shape;
    char colon1 = 0, colon2 = 0;
    std::istringstream fields(entry);
    fields >> shape.joints >> colon1 >> shape.outputs >> colon2 >> shape.horizon;
    REQUIRE(colon1 == ':');
    REQUIRE(colon2 == ':');
    shapes.push_back(shape);
  }
  return shapes;
}

TEST_CASE("the built controller shapes are the build option's, and only they are built", "[mpc]") {
  const auto& shapes = core::built_controller_shapes();
  const std::vector<core::ControllerShape> configured = configured_shapes();
  REQUIRE(shapes.size() == configured.size());
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    CHECK(shapes[i].joints == configured[i].joints);
    CHECK(shapes[i].outputs == configured[i].outputs);
    CHECK(shapes[i].horizon == configured[i].horizon);
  }
  for (const auto& s : shapes) CHECK(core::controller_shape_built(s.joints, s.horizon, s.outputs));
  // Next to each listed shape, a longer horizon that is not listed is not built.
  for (const auto& s : shapes) {
    const bool listed = std::any_of(shapes.begin(), shapes.end(), [&](const core::ControllerShape& t) {
      return t.joints == s.joints && t.outputs == s.outputs && t.horizon == s.horizon + 1;
    });
    if (!listed) CHECK_FALSE(core::controller_shape_built(s.joints, s.horizon + 1, s.outputs));
  }
  CHECK_FALSE(core::controller_shape_built(8, 20, 2));
  CHECK_THAT(core::supported_controller_shapes(), Contains("GPMPC_CONTROLLER_SHAPES"));
  if (std::string(GPMPC_TEST_CONTROLLER_SHAPES) == "2:2:20,2:2:45,2:2:90,4:3:20,4:3:45,4:3:90,4:4:45,3:3:20")
    CHECK(core::supported_controller_shapes() ==
          "2 joints with 2 outputs: N = 20, 45 or 90; 4 joints with 3 outputs: N = 20, 45 or 90; 4 joints with 4 "
          "outputs: N = 45; 3 joints with 3 outputs: N = 20 (the build option GPMPC_CONTROLLER_SHAPES adds shapes as "
          "\"joints:outputs:N\")");

  // Every planar shape listed builds; the planar arm's skills have 2 outputs.
  for (const auto& s : shapes) {
    if (s.joints != 2 || s.outputs != 2) continue;
    CAPTURE(s.horizon);
    core::SkillSpec spec = core::planar_joint_skill();
    spec.horizon = s.horizon;
    CHECK(core::make_skill_controller(spec)->horizon() == s.horizon);
  }
}

TEST_CASE("every WAM task-space shape listed builds and steps within its torque limits", "[mpc]") {
  // Hold the tool point of q0 while starting 0.1 rad away from it: the
  // QP works, and each horizon's controller answers with bounded torques.
  core::World world = core::paper_world(core::ArmKind::kWam4);
  const Eigen::Vector4d q0(0.0, 0.8, 0.0, 1.6);
  const core::Vector3 hold = core::SerialArm<4>(core::wam4_parameters(world.wam4)).tool_position(q0);
  int built = 0;
  for (const auto& shape : core::built_controller_shapes()) {
    if (shape.joints != 4 || shape.outputs != 3) continue;
    CAPTURE(shape.horizon);
    core::SkillSpec spec;
    spec.name = "wam-hold";
    spec.model = core::controller_arm_model(world);
    spec.space = core::TrackingSpace::kTask;
    spec.task_rows = {0, 1, 2};
    spec.horizon = shape.horizon;
    spec.duration_s = 1.0;
    spec.torque_weight.assign(4, 0.005);
    spec.joint_velocity_damping = 1e-3;
    spec.torque_max_nm = {60.0, 60.0, 45.0, 30.0};
    spec.torque_min_nm = {-60.0, -60.0, -45.0, -30.0};
    spec.q0_rad = {0.0, 0.8, 0.0, 1.6};
    for (int axis = 0; axis < 3; ++axis) {
      core::OutputSpec o;
      o.name = std::string(1, static_cast<char>('x' + axis));
      o.gp.sigma_f = 0.5;
      o.gp.prior_mean = hold(axis);
      for (int i = 0; i <= 10; ++i) {
        o.training.times_s.push_back(0.1 * i);
        o.training.targets.push_back(hold(axis));
        o.training.noise_variances.push_back(1e-6);
      }
      spec.outputs.push_back(o);
    }
    const auto controller = core::make_skill_controller(spec);
    REQUIRE(controller->horizon() == shape.horizon);
    const Eigen::Vector4d q = q0 + Eigen::Vector4d::Constant(0.1);
    const core::SkillStepOutput& out = controller->step(0.0, q, Eigen::Vector4d::Zero());
    CHECK(out.qp_status == core::QpStatus::kOptimal);
    CHECK(out.fallback == core::MpcFallback::kNone);
    for (int j = 0; j < 4; ++j) {
      CHECK(out.torque_nm(j) <= spec.torque_max_nm[static_cast<std::size_t>(j)] + 1e-9);
      CHECK(out.torque_nm(j) >= spec.torque_min_nm[static_cast<std::size_t>(j)] - 1e-9);
    }
    CHECK(out.torque_nm.norm() > 0.0);
    ++built;
  }
  const std::vector<core::ControllerShape> configured = configured_shapes();
  CHECK(built == std::count_if(configured.begin(), configured.end(),
                               [](const core::ControllerShape& s) { return s.joints == 4 && s.outputs == 3; }));
}

TEST_CASE("validate refuses a shape that is not built, naming the built ones", "[mpc]") {
  core::SkillSpec spec = core::planar_task_skill(1.0);
  spec.horizon = 31;
  REQUIRE_FALSE(core::controller_shape_built(2, 31, 2));
  CHECK_THROWS_WITH(core::validate(spec), Contains("planar2") && Contains("N = 31") &&
                                              Contains("2 joints with 2 outputs: N = ") &&
                                              Contains("GPMPC_CONTROLLER_SHAPES"));
}
