// The WAM model against the check values of shared/reference/wam4.md §2, §6
// and §9 (recommended tensor, tool 0.35 m, g = 9.81, no rotor inertia unless
// said otherwise).
#include <cmath>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"

namespace {

using gpmpc::core::SerialArm;
using gpmpc::core::Vector3;
using gpmpc::core::Wam4Options;
using Vec4 = SerialArm<4>::JointVec;
using Mat4 = SerialArm<4>::JointMat;

constexpr double kPi = 3.141592653589793;

// The sheet prints 6 decimals (half a unit: 5e-7), 5 decimals for M at q = 0
// and 4 for the gravity table.
constexpr double kSixDecimals = 6e-7;
constexpr double kFiveDecimals = 6e-6;
constexpr double kFourDecimals = 6e-5;

double max_abs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

}  // namespace

TEST_CASE("WAM full test vector of wam4.md", "[model][wam]") {
  const SerialArm<4> arm(gpmpc::core::wam4_parameters());
  const Vec4 q(0.3, 0.8, -0.4, 1.2);
  const Vec4 qd(0.5, -0.7, 0.9, 1.1);
  const Vec4 qdd(0.2, 0.4, -0.3, 0.6);

  Mat4 mass;
  mass << 0.637536, 0.022593, 0.114541, -0.026619,  //
      0.022593, 0.752821, 0.048152, 0.087777,       //
      0.114541, 0.048152, 0.047085, 0.000002,       //
      -0.026619, 0.087777, 0.000002, 0.041189;
  CHECK(max_abs(arm.mass_matrix(q) - mass) < kSixDecimals);

  const Vec4 gravity(0, -10.617691, -0.510775, -1.434426);
  CHECK(max_abs(arm.gravity_torques(q) - gravity) < kSixDecimals);
  const Vec4 velocity_terms(-0.073211, -0.149636, 0.005840, 0.019834);
  CHECK(max_abs(arm.bias_forces(q, qd) - arm.gravity_torques(q) - velocity_terms) < kSixDecimals);
  const Vec4 tau(0.013000, -10.423459, -0.476890, -1.360093);
  CHECK(max_abs(arm.inverse_dynamics(q, qd, qdd) - tau) < kSixDecimals);

  gpmpc::core::ToolKinematics<4> tool;
  arm.tool_kinematics(q, qd, tool);
  CHECK(max_abs(tool.position_m - Vector3(0.751001, 0.087643, 0.266272)) < kSixDecimals);
  Eigen::Matrix<double, 3, 4> jacobian;
  jacobian << -0.087643, 0.254379, -0.004614, -0.089501,  //
      0.751001, 0.078689, 0.340747, -0.096479,            //
      0.0, -0.743359, -0.099144, -0.327424;
  CHECK(max_abs(tool.jacobian - jacobian) < kSixDecimals);

  SECTION("with libbarrett's sign for the products of inertia") {
    Wam4Options options;
    options.products_of_inertia = gpmpc::core::Wam4ProductsOfInertia::kAsPrintedLibbarrett;
    const SerialArm<4> libbarrett(gpmpc::core::wam4_parameters(options));
    const Vec4 tau_libbarrett(0.002096, -10.415661, -0.481838, -1.356110);
    CHECK(max_abs(libbarrett.inverse_dynamics(q, qd, qdd) - tau_libbarrett) < kSixDecimals);
  }
}

TEST_CASE("WAM gravity torques of wam4.md", "[model][wam]") {
  const SerialArm<4> arm(gpmpc::core::wam4_parameters());
  struct Row {
    Vec4 q, gravity;
  };
  const Row rows[] = {
      {Vec4(0, 0, 0, 0), Vec4(0, -0.1436, 0, 0.3557)},
      {Vec4(0, -2, 0, 3.13), Vec4(0, 10.2963, -0.0003, -1.1763)},
      {Vec4(0, kPi / 2, 0, 0), Vec4(0, -13.8570, 0.0003, -1.4685)},
      {Vec4(0, kPi / 2, 0, kPi / 2), Vec4(0, -12.7443, 0.0003, -0.3557)},
      {Vec4(0, kPi / 2, kPi / 2, kPi / 2), Vec4(0, -12.7443, 2.0579, 0)},
      {Vec4(0.5, 1.0, 0.5, 1.5), Vec4(0, -11.7239, 0.8188, -1.1166)},
  };
  for (const Row& row : rows) {
    CAPTURE(row.q.transpose());
    CHECK(max_abs(arm.gravity_torques(row.q) - row.gravity) < kFourDecimals);
  }
}

TEST_CASE("WAM mass matrix of wam4.md", "[model][wam]") {
  const SerialArm<4> arm(gpmpc::core::wam4_parameters());
  Mat4 upright;
  upright << 0.13828, -0.00006, 0.00543, 0.0,  //
      -0.00006, 0.81243, -0.00002, 0.12189,    //
      0.00543, -0.00002, 0.00543, 0.0,         //
      0.0, 0.12189, 0.0, 0.04119;
  const Mat4 mass = arm.mass_matrix(Vec4::Zero());
  CHECK(max_abs(mass - upright) < kFiveDecimals);
  const Eigen::SelfAdjointEigenSolver<Mat4> eigen(mass);
  CHECK(max_abs(eigen.eigenvalues() - Vec4(0.0052, 0.0224, 0.1385, 0.8312)) < kFourDecimals);

  const Mat4 horizontal = arm.mass_matrix(Vec4(0, kPi / 2, 0, 0));
  CHECK(max_abs(horizontal.diagonal() - Vec4(0.93648, 0.81243, 0.00543, 0.04119)) < kFiveDecimals);
  CHECK(horizontal(0, 2) == Approx(0.01311).margin(kFiveDecimals));
  CHECK(horizontal(1, 3) == Approx(0.12189).margin(kFiveDecimals));

  SECTION("libbarrett's sign changes M at q = 0 by at most 0.0036") {
    Wam4Options options;
    options.products_of_inertia = gpmpc::core::Wam4ProductsOfInertia::kAsPrintedLibbarrett;
    const SerialArm<4> libbarrett(gpmpc::core::wam4_parameters(options));
    CHECK(max_abs(libbarrett.mass_matrix(Vec4::Zero()) - mass) == Approx(0.0036).margin(5e-5));
  }
  SECTION("rotor inertia raises diag(M) at q = 0 to (0.343, 1.001, 0.072, 0.076)") {
    Wam4Options options;
    options.rotor_inertia = gpmpc::core::Wam4RotorInertia::kReflectedDiagonal;
    const SerialArm<4> with_rotors(gpmpc::core::wam4_parameters(options));
    const Mat4 rotor_mass = with_rotors.mass_matrix(Vec4::Zero());
    CHECK(max_abs(rotor_mass.diagonal() - Vec4(0.343, 1.001, 0.072, 0.076)) < 6e-4);
    CHECK(max_abs((rotor_mass - mass).diagonal() - Vec4(0.20519, 0.188856, 0.066907, 0.034628)) < 1e-14);
    // Rotor inertia changes neither gravity nor the off-diagonal.
    Mat4 off_diagonal = rotor_mass - mass;
    off_diagonal.diagonal().setZero();
    CHECK(max_abs(off_diagonal) < 1e-15);
  }
}

TEST_CASE("WAM kinematics of wam4.md", "[model][wam]") {
  const SerialArm<4> arm(gpmpc::core::wam4_parameters());
  SerialArm<4>::LinkFrames frames;
  arm.link_frames(Vec4::Zero(), frames);
  // Straight up: the elbow joint (link 4's origin, DH frame 3's: a3 = 0.045
  // out, d3 = 0.55 up) and the tool at 0.90.
  CHECK((frames[4].translation() - Vector3(0.045, 0, 0.55)).norm() < 1e-15);
  CHECK((arm.tool_position(Vec4::Zero()) - Vector3(0, 0, 0.90)).norm() < 1e-15);
  // libbarrett's home pose.
  CHECK(max_abs(arm.tool_position(Vec4(0, -2.0, 0, 3.13)) - Vector3(-0.2215, 0, 0.0021)) < 6e-5);
  // A positive q2 (q1 = 0) leans the arm toward +x.
  CHECK(arm.tool_position(Vec4(0, 0.1, 0, 0)).x() > 0.0);

  Wam4Options options;
  options.tool = gpmpc::core::Wam4Tool::kLibbarrettToolplate;
  const SerialArm<4> longer(gpmpc::core::wam4_parameters(options));
  CHECK((longer.tool_position(Vec4::Zero()) - Vector3(0, 0, 0.91)).norm() < 1e-15);
}
