// The planar arm's closed form against shared/reference/planar2.md, and
// against the general RNEA model on the same arm written as DH parameters.
#include <cmath>

#include <catch2/catch.hpp>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "model_checks.hpp"

namespace {

using gpmpc::core::PlanarTwoLinkArm;
using gpmpc::core::PlanarTwoLinkParameters;
using gpmpc::core::SerialArm;
using Vec2 = PlanarTwoLinkArm::JointVec;
using Mat2 = PlanarTwoLinkArm::JointMat;

constexpr double kPi = 3.141592653589793;
// planar2.md prints six significant decimals.
constexpr double kPrinted = 1e-6;

Mat2 mat2(double a, double b, double c, double d) {
  Mat2 m;
  m << a, b, c, d;
  return m;
}

}  // namespace

TEST_CASE("planar arm reproduces the planar2.md test values", "[model][planar]") {
  const PlanarTwoLinkArm arm;
  struct Row {
    Vec2 q;
    Mat2 mass;
    Vec2 gravity;
  };
  const Row rows[] = {
      {Vec2(0, 0), mat2(1.416667, 0.416667, 0.416667, 0.166667), Vec2(22.0725, 4.905)},
      {Vec2(kPi / 2, 0), mat2(1.416667, 0.416667, 0.416667, 0.166667), Vec2(0, 0)},
      {Vec2(0, kPi / 2), mat2(0.916667, 0.166667, 0.166667, 0.166667), Vec2(17.1675, 0)},
      {Vec2(kPi / 4, -kPi / 3), mat2(1.166667, 0.291667, 0.291667, 0.166667), Vec2(16.87712, 4.73787)},
  };
  for (const Row& row : rows) {
    CAPTURE(row.q.transpose());
    CHECK((arm.mass_matrix(row.q) - row.mass).cwiseAbs().maxCoeff() < kPrinted);
    CHECK((arm.gravity_torques(row.q) - row.gravity).cwiseAbs().maxCoeff() < 1e-5);
  }

  const Vec2 q(0.3, kPi / 2);
  const Vec2 qd(1, 1);
  CHECK((arm.coriolis_matrix(q, qd) - mat2(-0.25, -0.5, 0.25, 0)).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((arm.bias_forces(q, qd) - arm.gravity_torques(q) - Vec2(-0.75, 0.25)).cwiseAbs().maxCoeff() < 1e-12);

  // At q = (0, 0) the straight arm points along +y: tip at (y, z) = (1, 0).
  gpmpc::core::TaskKinematics<2, 2> task;
  arm.task_kinematics(Vec2(0, 0), Vec2(0, 0), task);
  CHECK((task.position_m - Vec2(1.0, 0.0)).norm() < 1e-15);
  // Straight up: tip at (0, 1); potential energy 17.1675 + 4.905.
  arm.task_kinematics(Vec2(kPi / 2, 0), Vec2(0, 0), task);
  CHECK((task.position_m - Vec2(0.0, 1.0)).norm() < 1e-15);
  CHECK(arm.potential_energy(Vec2(kPi / 2, 0)) == Approx(17.1675 + 4.905).epsilon(1e-12));
}

TEST_CASE("planar closed form and the DH model agree", "[model][planar]") {
  const PlanarTwoLinkParameters parameters;
  const PlanarTwoLinkArm closed(parameters);
  const SerialArm<2> general(gpmpc::core::planar_two_link_serial_parameters(parameters));

  const auto seed = GENERATE(range(1u, 21u));
  const auto s = gpmpc::test::random_state<2>(seed);
  CAPTURE(seed, s.q.transpose(), s.qd.transpose());
  constexpr double kTight = 1e-12;

  CHECK((closed.mass_matrix(s.q) - general.mass_matrix(s.q)).cwiseAbs().maxCoeff() < kTight);
  CHECK((closed.bias_forces(s.q, s.qd) - general.bias_forces(s.q, s.qd)).cwiseAbs().maxCoeff() < kTight);
  CHECK((closed.gravity_torques(s.q) - general.gravity_torques(s.q)).cwiseAbs().maxCoeff() < kTight);
  CHECK((closed.inverse_dynamics(s.q, s.qd, s.qdd) - general.inverse_dynamics(s.q, s.qd, s.qdd)).cwiseAbs().maxCoeff() <
        kTight);
  const Vec2 tau(3.0, -1.5);
  CHECK((closed.forward_dynamics(s.q, s.qd, tau) - general.forward_dynamics(s.q, s.qd, tau)).cwiseAbs().maxCoeff() <
        1e-10);
  CHECK(closed.kinetic_energy(s.q, s.qd) == Approx(general.kinetic_energy(s.q, s.qd)).margin(kTight));
  CHECK(closed.potential_energy(s.q) == Approx(general.potential_energy(s.q)).margin(kTight));
  // The general model's C comes from differences of M: looser.
  CHECK((closed.coriolis_matrix(s.q, s.qd) - general.coriolis_matrix(s.q, s.qd)).cwiseAbs().maxCoeff() < 1e-10);

  gpmpc::core::ToolKinematics<2> closed_tool, general_tool;
  closed.tool_kinematics(s.q, s.qd, closed_tool);
  general.tool_kinematics(s.q, s.qd, general_tool);
  CHECK((closed_tool.position_m - general_tool.position_m).norm() < kTight);
  CHECK((closed_tool.velocity_mps - general_tool.velocity_mps).norm() < kTight);
  CHECK((closed_tool.jacobian - general_tool.jacobian).cwiseAbs().maxCoeff() < kTight);
  CHECK((closed_tool.jacobian_dot - general_tool.jacobian_dot).cwiseAbs().maxCoeff() < kTight);
  CHECK((closed_tool.jacobian_dot_qd_mps2 - general_tool.jacobian_dot_qd_mps2).norm() < kTight);

  // The 2-D task space: rows (y, z) of the 3-D tool point.
  gpmpc::core::TaskKinematics<2, 2> closed_task, general_task;
  closed.task_kinematics(s.q, s.qd, closed_task);
  general.task_kinematics(s.q, s.qd, gpmpc::core::kPlanarTaskRows, general_task);
  CHECK((closed_task.position_m - general_task.position_m).norm() < kTight);
  CHECK((closed_task.jacobian - general_task.jacobian).cwiseAbs().maxCoeff() < kTight);
  CHECK((closed_task.jacobian_dot - general_task.jacobian_dot).cwiseAbs().maxCoeff() < kTight);
  CHECK((closed_task.jacobian_dot_qd_mps2 - general_task.jacobian_dot_qd_mps2).norm() < kTight);
  CHECK(std::abs(general_tool.position_m.x()) < kTight);  // stays in the y-z plane
}

TEST_CASE("planar arm rejects unphysical parameters", "[model][planar]") {
  PlanarTwoLinkParameters bad;
  bad.link2_mass_kg = 0.0;
  CHECK_THROWS_AS(PlanarTwoLinkArm(bad), gpmpc::core::SetupError);
  bad = PlanarTwoLinkParameters{};
  bad.link1_com_m = 0.7;  // beyond the 0.5 m link
  CHECK_THROWS_AS(PlanarTwoLinkArm(bad), gpmpc::core::SetupError);
}
