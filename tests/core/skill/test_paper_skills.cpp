// The paper's planar skills: its eq. (26), the task-space placement and
// start, and the Fig. 5 rule that raises the velocity cost near the limits.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "support/allocation_counter.hpp"

namespace core = gpmpc::core;

TEST_CASE("the reference is eq. (26): start value, start velocity and ranges as printed", "[mpc]") {
  const auto start = core::planar_reference(0.0);
  CHECK(start[0] == Approx(1.0).margin(1e-15));
  CHECK(start[1] == Approx(1.0).margin(1e-15));
  // Velocities at 0 from the formula's derivative: 0.5·2 + 0.2 + 0.05·10, 0.2·3 + 0.1·1.5 + 0.035·7.
  const double h = 1e-6;
  const auto ahead = core::planar_reference(h);
  CHECK((ahead[0] - start[0]) / h == Approx(1.7).epsilon(1e-5));
  CHECK((ahead[1] - start[1]) / h == Approx(0.995).epsilon(1e-5));
  // A value away from the start, evaluated by hand from the printed sums.
  const auto mid = core::planar_reference(2.5);
  CHECK(mid[0] == Approx(0.5 * std::sin(5.0) + 0.2 * std::sin(2.5) + 0.05 * std::sin(25.0) + 1.0).epsilon(1e-14));
  CHECK(mid[1] == Approx(0.2 * std::sin(7.5) + 0.1 * std::sin(3.75) + 0.035 * std::sin(17.5) + 1.0).epsilon(1e-14));
  double lo1 = 1e9, hi1 = -1e9, lo2 = 1e9, hi2 = -1e9;
  for (int k = 0; k <= 6000; ++k) {
    const auto p = core::planar_reference(k * 1e-3);
    lo1 = std::min(lo1, p[0]), hi1 = std::max(hi1, p[0]);
    lo2 = std::min(lo2, p[1]), hi2 = std::max(hi2, p[1]);
  }
  CHECK(lo1 >= 0.25);
  CHECK(hi1 <= 1.75);
  CHECK(lo2 >= 0.665);
  CHECK(hi2 <= 1.335);
  // Held at its end value after 6 s.
  CHECK(core::planar_reference(7.0) == core::planar_reference(core::kPlanarReferenceDuration));
}

TEST_CASE("planar-joint holds eq. (26)'s start for 2 s, then runs eq. (26) of t - 2", "[mpc]") {
  for (double t : {0.0, 1.0, 1.99}) CHECK(core::planar_joint_reference(t) == core::planar_reference(0.0));
  for (double t : {2.0, 3.3, 7.9}) CHECK(core::planar_joint_reference(t) == core::planar_reference(t - 2.0));
  const core::SkillSpec spec = core::planar_joint_skill();
  CHECK(spec.q0_rad == std::vector<double>{1.0, 1.0});
  CHECK(spec.duration_s == 8.0);
}

TEST_CASE("planar-task places eq. (26) by its placement and starts on the elbow branch q2 > 0", "[mpc]") {
  const core::PlanarTaskPlacement half;
  const core::SkillSpec spec = core::planar_task_skill(1.0);
  CHECK(spec.outputs[0].max == Approx(0.8));
  CHECK(spec.outputs[1].min == Approx(0.4));
  CHECK(spec.velocity_weight == 1.0);
  REQUIRE(spec.q0_rad.size() == 2);
  CHECK(spec.q0_rad[1] > 0.0);
  // The start is the tip on the path's start point (0.5, 0.5) m.
  const core::PlanarTwoLinkArm arm(core::planar_paper_world().planar);
  const auto tip = arm.tool_position(Eigen::Vector2d(spec.q0_rad[0], spec.q0_rad[1]));
  CHECK(tip(1) == Approx(0.5).margin(1e-12));
  CHECK(tip(2) == Approx(0.5).margin(1e-12));
  CHECK(core::planar_task_reference(1.3) ==
        half.to_arm(core::planar_reference(1.3)[0], core::planar_reference(1.3)[1]));

  // Another placement moves the path, its limits and its noise with it.
  core::PlanarTaskPlacement shifted;
  shifted.scale = 0.4;
  shifted.base_y_m = 0.5;
  const core::SkillSpec moved = core::planar_task_skill(1.0, shifted);
  CHECK(moved.outputs[0].max == Approx(0.4 * (1.6 - 0.5)));
  CHECK(moved.outputs[1].min == Approx(0.4 * 0.8));
  CHECK(moved.outputs[0].training.noise_variances.front() == Approx(0.02 * 0.02));
  CHECK(moved.outputs[0].training.targets.front() == Approx(0.4 * (1.0 - 0.5)));
}

TEST_CASE("planar inverse kinematics returns q2 >= 0 and reaches the target", "[mpc]") {
  const core::PlanarTwoLinkParameters p;
  const core::PlanarTwoLinkArm arm(p);
  for (const auto& target : {std::array<double, 2>{0.5, 0.5}, {0.2, 0.7}, {-0.3, 0.4}, {0.9, 0.1}}) {
    const auto q = core::planar_inverse_kinematics(target[0], target[1], p);
    CAPTURE(target[0], target[1]);
    CHECK(q[1] >= 0.0);
    const auto tip = arm.tool_position(Eigen::Vector2d(q[0], q[1]));
    CHECK(tip(1) == Approx(target[0]).margin(1e-12));
    CHECK(tip(2) == Approx(target[1]).margin(1e-12));
  }
}

TEST_CASE("planar-task-vel100 raises the velocity cost x100 for the whole run", "[mpc]") {
  const core::SkillSpec spec = core::planar_task_skill(100.0);
  CHECK(spec.name == "planar-task-vel100");
  CHECK(spec.velocity_weight == 100.0);
  CHECK(spec.velocity_weight_outside_limits == 1.0);
  const auto controller = core::make_skill_controller(spec);
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(spec.q0_rad.data(), 2);
  for (int k = 0; k < 600; k += 7)
    CHECK_FALSE(controller->step(k * 0.01, q, Eigen::VectorXd::Zero(2)).velocity_weight_raised);
}

// The Fig. 5 rule, judged from the GP itself rather than the schedule's
// windows: step k is raised when the GP mean at t_{k+1} … t_{k+N} (forward)
// or at the N control times ending at t_k (backward; near the start the
// first horizon) leaves a task limit.
TEST_CASE("the velocity cost is raised on exactly the steps whose horizon, forward or backward, leaves a limit",
          "[mpc]") {
  core::SkillSpec spec = core::planar_task_skill(1.0);
  spec.velocity_weight_outside_limits = 100.0;
  const auto controller = core::make_skill_controller(spec);
  const int n = spec.horizon;
  const double dt = spec.period_s;
  const auto outside = [&](double t) {
    for (int i = 0; i < 2; ++i) {
      const double m = controller->gp(i).mean(t);
      if (m < spec.outputs[static_cast<std::size_t>(i)].min || m > spec.outputs[static_cast<std::size_t>(i)].max)
        return true;
    }
    return false;
  };
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(spec.q0_rad.data(), 2);
  const int steps = static_cast<int>(std::lround(spec.duration_s / dt));
  int raised = 0, forward_only = 0, backward_only = 0;
  for (int k = 0; k < steps; ++k) {
    bool forward = false, backward = false;
    const int b = std::max(0, k - n);
    for (int j = 1; j <= n; ++j) {
      forward = forward || outside((k + j) * dt);
      backward = backward || outside((b + j) * dt);
    }
    const auto& out = controller->step(k * dt, q, Eigen::VectorXd::Zero(2));
    CAPTURE(k);
    CHECK(out.velocity_weight_raised == (forward || backward));
    raised += out.velocity_weight_raised ? 1 : 0;
    forward_only += forward && !backward ? 1 : 0;
    backward_only += backward && !forward ? 1 : 0;
  }
  // The path leaves the limits and comes back: both directions matter.
  CHECK(raised > 0);
  CHECK(raised < steps);
  CHECK(forward_only > 0);
  CHECK(backward_only > 0);
}

// What "raised" does: on a raised step the whole horizon's velocity cost is
// x100, so the step equals one of a controller with the velocity weight x100
// everywhere; on any other step it equals the default controller's.
TEST_CASE("a raised step solves the x100 velocity cost over its whole horizon, another the default", "[mpc]") {
  core::SkillSpec rule_spec = core::planar_task_skill(1.0);
  rule_spec.velocity_weight_outside_limits = 100.0;
  const auto rule = core::make_skill_controller(rule_spec);
  const auto x1 = core::make_skill_controller(core::planar_task_skill(1.0));
  const auto x100 = core::make_skill_controller(core::planar_task_skill(100.0));
  REQUIRE(core::planar_task_skill(100.0).velocity_weight == 100.0);
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(rule_spec.q0_rad.data(), 2);
  const Eigen::VectorXd qd = Eigen::VectorXd::Zero(2);
  int raised = 0, differing = 0;
  for (int k = 0; k < 800; k += 5) {
    for (const auto* c : {&rule, &x1, &x100}) (*c)->reset();  // cold: no warm start between the samples
    const double t = k * 0.01;
    const auto& out = rule->step(t, q, qd);
    const Eigen::VectorXd tau = out.torque_nm;
    const bool is_raised = out.velocity_weight_raised;
    const Eigen::VectorXd expected = (is_raised ? x100 : x1)->step(t, q, qd).torque_nm;
    const Eigen::VectorXd other = (is_raised ? x1 : x100)->step(t, q, qd).torque_nm;
    CAPTURE(k, is_raised, tau.transpose(), expected.transpose(), other.transpose());
    CHECK((tau - expected).cwiseAbs().maxCoeff() <= 1e-9);
    raised += is_raised ? 1 : 0;
    differing += (expected - other).cwiseAbs().maxCoeff() > 1e-6 ? 1 : 0;
  }
  CHECK(raised > 0);
  CHECK(differing > 0);  // the weights change the torque, so the comparison can tell them apart
}

TEST_CASE("a step with the raised velocity cost allocates nothing", "[mpc][alloc]") {
  core::SkillSpec spec = core::planar_task_skill(1.0);
  spec.velocity_weight_outside_limits = 100.0;
  const auto controller = core::make_skill_controller(spec);
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(spec.q0_rad.data(), 2);
  const Eigen::VectorXd qd = Eigen::VectorXd::Zero(2);
  // A step on which the rule fires: some horizon of the run leaves y <= 0.8 m.
  int k = 0;
  for (; k < 600; ++k)
    if (controller->step(k * 0.01, q, qd).velocity_weight_raised) break;
  REQUIRE(k < 600);
  gpmpc::test::NoAllocationGuard guard;
  const auto& out = controller->step((k + 1) * 0.01, q, qd);
  CHECK(guard.stop() == 0);
  CHECK(out.velocity_weight_raised);
}
