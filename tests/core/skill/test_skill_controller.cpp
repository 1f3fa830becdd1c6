#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "support/allocation_counter.hpp"

namespace core = gpmpc::core;
using Catch::Matchers::Contains;

TEST_CASE("the paper's skills build controllers of the right shape", "[mpc]") {
  for (const core::SkillSpec& spec :
       {core::planar_joint_skill(), core::planar_task_skill(1.0), core::planar_task_skill(100.0)}) {
    CAPTURE(spec.name);
    const auto controller = core::make_skill_controller(spec);
    CHECK(controller->num_joints() == 2);
    CHECK(controller->num_outputs() == 2);
    CHECK(controller->horizon() == 20);
    CHECK(controller->schedule(0).num_steps() == static_cast<int>(std::lround(spec.duration_s / 0.01)) + 1);
  }
}

TEST_CASE("a skill step through the run-time interface allocates nothing", "[mpc][alloc]") {
  const auto controller = core::make_skill_controller(core::planar_task_skill(100.0));
  const core::SkillSpec& spec = controller->spec();
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(spec.q0_rad.data(), 2);
  const Eigen::VectorXd qd = Eigen::VectorXd::Zero(2);
  gpmpc::test::NoAllocationGuard guard;
  const auto& out = controller->step(0.0, q, qd);
  const auto allocations = guard.stop();
  CHECK(allocations == 0);
  CHECK(out.qp_status == core::QpStatus::kOptimal);
  CHECK(out.torque_nm.size() == 2);
  CHECK(out.predicted_y.rows() == 20);
}

TEST_CASE("the planar task start lies within the limits and on the path's start", "[mpc]") {
  const core::SkillSpec spec = core::planar_task_skill(1.0);
  const core::Vector3 tool =
      core::PlanarTwoLinkArm(core::planar_paper_world().planar)
          .tool_position(core::PlanarTwoLinkArm::JointVec(spec.q0_rad[0], spec.q0_rad[1]));  // the true arm
  const Eigen::Vector2d y(tool(spec.task_rows[0]), tool(spec.task_rows[1]));
  const auto start = core::planar_task_reference(0.0);
  CHECK(y(0) <= spec.outputs[0].max + 1e-12);
  CHECK(y(1) >= spec.outputs[1].min - 1e-12);
  CHECK(std::hypot(y(0) - std::min(start[0], spec.outputs[0].max), y(1) - std::max(start[1], spec.outputs[1].min)) <
        1e-9);
}

TEST_CASE("an unsupported skill shape or bad sizes are rejected with a message", "[mpc]") {
  core::SkillSpec spec = core::planar_joint_skill();
  spec.horizon = 33;
  CHECK_THROWS_WITH(core::make_skill_controller(spec),
                    Contains("N = 33") && Contains("built: ") && Contains("GPMPC_CONTROLLER_SHAPES"));
  spec = core::planar_joint_skill();
  spec.torque_min_nm = {-1.0};
  CHECK_THROWS_WITH(core::make_skill_controller(spec), Contains("torque_min_nm has 1 entries"));
  spec = core::planar_joint_skill();
  spec.outputs.pop_back();
  CHECK_THROWS_WITH(core::make_skill_controller(spec), Contains("one output per joint"));
  spec = core::planar_joint_skill();
  spec.outputs[1].training.times_s[3] = spec.outputs[1].training.times_s[2];
  CHECK_THROWS_WITH(core::make_skill_controller(spec), Contains("output 1 (q2)") && Contains("duplicates"));
  // One side of the joint limits without the other (a skill file may say so).
  spec = core::planar_joint_skill();
  spec.joint_min_rad = {-1.0, -1.0};
  spec.joint_max_rad.clear();
  CHECK_THROWS_WITH(core::make_skill_controller(spec), Contains("give both or neither"));
}

namespace {

// What a run of `steps` periods from (q, qd) produced, the arm following the
// planned accelerations exactly: torques and predicted outputs, QP
// iterations, relaxed steps.
struct FollowedPlan {
  std::vector<double> values;
  std::vector<int> iterations;
  int relaxed_steps = 0;
};

FollowedPlan follow_plan(core::SkillController& controller, Eigen::VectorXd q, Eigen::VectorXd qd, int steps) {
  FollowedPlan run;
  const double dt = controller.spec().period_s;
  for (int k = 0; k < steps; ++k) {
    const core::SkillStepOutput& out = controller.step(k * dt, q, qd);
    for (Eigen::Index j = 0; j < out.torque_nm.size(); ++j) run.values.push_back(out.torque_nm(j));
    for (Eigen::Index i = 0; i < out.predicted_y.size(); ++i) run.values.push_back(out.predicted_y.data()[i]);
    run.iterations.push_back(out.qp_iterations);
    run.relaxed_steps += out.relaxed ? 1 : 0;
    qd += dt * out.planned_acceleration;
    q += dt * qd;
  }
  return run;
}

}  // namespace

TEST_CASE("a warmed-up controller answers as a fresh one does", "[mpc]") {
  // planar-joint, planar-task, planar-task from beyond its q2 <= 2 rad limit (relaxed steps)
  const int variant = GENERATE(0, 1, 2);
  const bool task_space = variant > 0;
  const bool start_beyond_limit = variant == 2;
  const core::SkillSpec spec = task_space ? core::planar_task_skill(1.0) : core::planar_joint_skill();
  CAPTURE(spec.name, start_beyond_limit);
  Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(spec.q0_rad.data(), 2);
  const Eigen::VectorXd qd = Eigen::VectorXd::Zero(2);
  if (start_beyond_limit) q(1) = 2.05;
  const auto fresh = core::make_skill_controller(spec);
  const auto warmed = core::make_skill_controller(spec);
  warmed->warm_up();
  const FollowedPlan expected = follow_plan(*fresh, q, qd, 200);
  const FollowedPlan got = follow_plan(*warmed, q, qd, 200);
  CHECK(got.values == expected.values);
  CHECK(got.iterations == expected.iterations);
  CHECK(got.relaxed_steps == expected.relaxed_steps);
  if (start_beyond_limit) CHECK(expected.relaxed_steps > 0);
  // After a run, warm_up() again is as good as new too.
  warmed->warm_up();
  const auto another = core::make_skill_controller(spec);
  CHECK(follow_plan(*warmed, q, qd, 50).values == follow_plan(*another, q, qd, 50).values);
  // So is one that rehearsed its first step while waiting for a state,
  // before a run or after one.
  const auto rehearsed = core::make_skill_controller(spec);
  rehearsed->warm_up();
  for (int k = 0; k < 3; ++k) rehearsed->rehearse_first_step();
  CHECK(follow_plan(*rehearsed, q, qd, 200).values == expected.values);
  rehearsed->rehearse_first_step();
  const auto again = core::make_skill_controller(spec);
  CHECK(follow_plan(*rehearsed, q, qd, 50).values == follow_plan(*again, q, qd, 50).values);
}
