// The list of compiled controller shapes is the one make_skill_controller
// builds from, and validate() refuses any other shape before training.
#include <catch2/catch.hpp>

#include <string>

#include <Eigen/Core>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/core/skill/world.hpp"

namespace core = gpmpc::core;
using Catch::Matchers::Contains;

TEST_CASE("the built controller shapes are listed, and only they are built", "[mpc]") {
  const auto& shapes = core::built_controller_shapes();
  REQUIRE(shapes.size() == 7);
  for (int n : {20, 45, 90}) {
    CHECK(core::controller_shape_built(core::ArmKind::kPlanar2, n, 2));
    CHECK(core::controller_shape_built(core::ArmKind::kWam4, n, 3));
  }
  CHECK(core::controller_shape_built(core::ArmKind::kWam4, 45, 4));
  CHECK_FALSE(core::controller_shape_built(core::ArmKind::kPlanar2, 30, 2));
  CHECK_FALSE(core::controller_shape_built(core::ArmKind::kPlanar2, 20, 3));
  CHECK_FALSE(core::controller_shape_built(core::ArmKind::kWam4, 20, 4));
  for (const auto& s : shapes) CHECK(core::controller_shape_built(s.arm, s.horizon, s.outputs));
  CHECK(core::supported_controller_shapes() ==
        "planar2: N = 20, 45 or 90 with 2 outputs; wam4: N = 20, 45 or 90 with 3 outputs, N = 45 with 4 outputs");

  // Every planar shape listed builds; the planar arm's skills have 2 outputs.
  for (const auto& s : shapes) {
    if (s.arm != core::ArmKind::kPlanar2) continue;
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
    if (shape.arm != core::ArmKind::kWam4 || shape.outputs != 3) continue;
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
  CHECK(built == 3);
}

TEST_CASE("validate refuses a shape that is not built, naming the built ones", "[mpc]") {
  core::SkillSpec spec = core::planar_task_skill(1.0);
  spec.horizon = 30;
  CHECK_THROWS_WITH(core::validate(spec), Contains("N = 30") && Contains("planar2: N = 20, 45 or 90 with 2 outputs"));
}
