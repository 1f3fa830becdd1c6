// The run-time joint chain: what validate() refuses, SerialArm's joint
// count, with_serial_arm's dispatch, the model error on a chain, and a
// chain that lines nothing up (axes off the coordinate axes, rotated
// origins, full inertia tensors) against the Jacobian-built mass matrix
// and the potential energy's gradient.
#include <cmath>
#include <string>
#include <type_traits>

#include <catch2/catch.hpp>

#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/model_error.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "model_checks.hpp"

namespace {

namespace core = gpmpc::core;
using Catch::Matchers::Contains;
using gpmpc::test::skew_chain;

}  // namespace

TEST_CASE("a chain that lines nothing up has the mass matrix of its Jacobians and the gravity of its energy",
          "[model]") {
  const core::SerialArm<5> arm(skew_chain());
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const auto s = gpmpc::test::random_state<5>(seed);
    const core::JointMatrix<5> mass = arm.mass_matrix(s.q);
    const core::JointMatrix<5> by_jacobians = gpmpc::test::mass_matrix_by_jacobians(arm, s.q);
    CHECK((mass - by_jacobians).cwiseAbs().maxCoeff() < 1e-12 * by_jacobians.cwiseAbs().maxCoeff());
    const core::JointVector<5> gravity = arm.gravity_torques(s.q);
    CHECK((gravity - gpmpc::test::gravity_by_differences(arm, s.q)).cwiseAbs().maxCoeff() <
          1e-6 * gravity.cwiseAbs().maxCoeff());
    // The tool Jacobian is the tool position's derivative.
    core::ToolKinematics<5> tool;
    arm.tool_kinematics(s.q, s.qd, tool);
    for (int j = 0; j < 5; ++j) {
      const core::JointVector<5> dq = 1e-6 * core::JointVector<5>::Unit(j);
      const core::Vector3 column = (arm.tool_position(s.q + dq) - arm.tool_position(s.q - dq)) / 2e-6;
      CHECK((column - tool.jacobian.col(j)).norm() < 1e-8);
    }
  }
}

TEST_CASE("validate refuses a chain that is not a physical arm, naming the joint", "[model]") {
  const auto refuses = [](core::JointChain chain, const std::string& what) {
    CHECK_THROWS_WITH(core::validate(chain), Contains("test:skew") && Contains(what));
  };
  core::JointChain c = skew_chain();
  c.joints.resize(1);
  refuses(c, "1 revolute joints; the controller is built for 2 to 7");
  c = skew_chain();
  const core::JointChain extra = skew_chain();
  c.joints.insert(c.joints.end(), extra.joints.begin(), extra.joints.begin() + 3);
  refuses(c, "8 revolute joints");
  c = skew_chain();
  c.joints[2].axis = core::Vector3(0.0, 0.0, 2.0);
  refuses(c, "joint 3 (j3): its axis must have unit length");
  c = skew_chain();
  c.joints[1].origin_rotation(0, 0) = -c.joints[1].origin_rotation(0, 0);
  refuses(c, "joint 2 (j2): its origin rotation is not proper");
  c = skew_chain();
  c.joints[4].link.mass_kg = 0.0;
  refuses(c, "joint 5 (j5): link l5: mass must be > 0");
  c = skew_chain();
  c.joints[0].position_min_rad = 1.0;
  c.joints[0].position_max_rad = -1.0;
  refuses(c, "joint 1 (j1): its position limits must satisfy lower <= upper");
  c = skew_chain();
  c.joints[3].effort_limit_nm = 0.0;
  refuses(c, "joint 4 (j4): its effort limit must be > 0");
  CHECK_NOTHROW(core::validate(skew_chain()));
}

TEST_CASE("SerialArm takes a chain of its own joint count, with_serial_arm any from 2 to 7", "[model]") {
  CHECK_THROWS_WITH(core::SerialArm<4>(skew_chain()), Contains("test:skew has 5 joints"));
  CHECK(core::with_serial_arm(skew_chain(), [](const auto& arm) { return std::decay_t<decltype(arm)>::kNq; }) == 5);
  core::JointChain seven = skew_chain();
  seven.joints.push_back(seven.joints[0]);
  seven.joints.push_back(seven.joints[1]);
  CHECK(core::with_serial_arm(seven, [](const auto& arm) { return std::decay_t<decltype(arm)>::kNq; }) == 7);
  seven.joints.push_back(seven.joints[2]);
  CHECK_THROWS_WITH(core::with_serial_arm(seven, [](const auto& arm) { return std::decay_t<decltype(arm)>::kNq; }),
                    Contains("8 revolute joints"));
}

TEST_CASE("the model error scales a chain's masses, inertias and rotors, not its kinematics", "[model]") {
  const core::JointChain truth = skew_chain();
  const core::JointChain model = core::controller_model_chain(truth, {0.10, core::ModelErrorPattern::kUniform});
  const core::SerialArm<5> truth_arm(truth), model_arm(model);
  const auto s = gpmpc::test::random_state<5>(3);
  CHECK((model_arm.mass_matrix(s.q) - 1.1 * truth_arm.mass_matrix(s.q)).cwiseAbs().maxCoeff() < 1e-14);
  CHECK((model_arm.tool_position(s.q) - truth_arm.tool_position(s.q)).norm() == 0.0);
  for (std::size_t i = 0; i < truth.joints.size(); ++i) CHECK(model.joints[i].link.com_m == truth.joints[i].link.com_m);
}

TEST_CASE("a DH arm and its chain are the same arm", "[model]") {
  // The WAM with rotors through DH and through its chain form, frame by frame.
  gpmpc::core::Wam4Options options;
  options.rotor_inertia = gpmpc::core::Wam4RotorInertia::kReflectedDiagonal;
  const core::SerialArm<4> from_dh(gpmpc::core::wam4_parameters(options));
  const core::SerialArm<4> from_chain(gpmpc::core::wam4_chain(options));
  const auto s = gpmpc::test::random_state<4>(11);
  CHECK((from_dh.mass_matrix(s.q) - from_chain.mass_matrix(s.q)).cwiseAbs().maxCoeff() < 1e-15);
  CHECK((from_dh.bias_forces(s.q, s.qd) - from_chain.bias_forces(s.q, s.qd)).cwiseAbs().maxCoeff() < 1e-14);
  CHECK((from_dh.tool_position(s.q) - from_chain.tool_position(s.q)).norm() < 1e-15);
  CHECK((from_chain.mass_matrix(s.q) - gpmpc::test::mass_matrix_by_jacobians(from_chain, s.q)).cwiseAbs().maxCoeff() <
        1e-12);
}
