// The skill of any arm learned from demonstrations
// (core/skill/demonstration_skill.hpp): joint space on the planar arm and on
// an arm file, the task-space mapping and noise rule on a tilted plane
// against a hand computation, 3-D demonstrations on the WAM, the reduction
// to the LASA rule, and every refusal.
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/demonstration_skill.hpp"
#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/setup/urdf_arm.hpp"

namespace core = gpmpc::core;
using Catch::Matchers::Contains;

namespace {

// Statistics written by hand: n samples at 50 Hz, mean and variance per
// coordinate given as functions of the normalised time u ∈ [0, 1].
template <class Mean, class Variance>
core::DemonstrationStatistics hand_stats(int coordinates, int n, Mean mean, Variance variance) {
  core::DemonstrationStatistics s;
  s.name = "hand";
  for (int c = 0; c < coordinates; ++c) s.coordinate_names.push_back("c" + std::to_string(c));
  s.num_demos = 3;
  s.mean.resize(static_cast<std::size_t>(coordinates));
  s.variance.resize(static_cast<std::size_t>(coordinates));
  for (int k = 0; k < n; ++k) {
    const double u = static_cast<double>(k) / (n - 1);
    s.times_s.push_back(0.02 * k);
    for (int c = 0; c < coordinates; ++c) {
      s.mean[static_cast<std::size_t>(c)].push_back(mean(c, u));
      s.variance[static_cast<std::size_t>(c)].push_back(variance(c, u));
    }
  }
  s.duration_s = s.times_s.back();
  return s;
}

core::World three_link_world() {
  core::World world = core::paper_world(core::ArmKind::kChain);
  world.chain = gpmpc::setup::read_urdf_arm(GPMPC_OWN_ARM_DIR "/three-link-arm.urdf");
  return world;
}

core::SkillSpec build(const core::World& world, const core::DemonstrationStatistics& stats,
                      const core::DemonstrationSkillSettings& settings) {
  return core::demonstration_skill(world, stats, settings);
}

}  // namespace

TEST_CASE("joint space on the planar arm: mean targets, floored variances, rest at the mean's start", "[lasa]") {
  const core::World world = core::paper_world(core::ArmKind::kPlanar2);
  const auto stats = hand_stats(
      2, 101, [](int c, double u) { return c == 0 ? 0.3 + 0.9 * u : 0.5 - 0.9 * u * u; },
      [](int c, double u) { return c == 0 ? 1e-4 * u : 4e-4 * std::sin(M_PI * u); });
  core::DemonstrationSkillSettings settings =
      core::default_demonstration_settings(world, core::DemonstrationSpace::kJoint);
  settings.noise_floor_std = {0.005, 0.001};
  const core::SkillSpec spec = build(world, stats, settings);
  REQUIRE(spec.outputs.size() == 2);
  CHECK(spec.space == core::TrackingSpace::kJoint);
  CHECK(spec.name == "hand");
  CHECK(spec.outputs[0].name == "q1");
  CHECK(spec.horizon == 20);  // the planar arm's shortest built 2-joint, 2-output shape
  CHECK(spec.period_s == 0.01);
  CHECK(spec.duration_s == Approx(2.0 + 1.0));
  CHECK(spec.torque_max_nm == std::vector<double>{40.0, 40.0});
  CHECK(spec.torque_min_nm == std::vector<double>{-40.0, -40.0});
  CHECK(spec.torque_weight == std::vector<double>{1e-3, 1e-3});
  CHECK(spec.joint_velocity_damping == 0.0);
  for (std::size_t i = 0; i < 2; ++i) {
    const core::OutputSpec& o = spec.outputs[i];
    CHECK(o.gp.sigma_f == 1.0);
    CHECK(o.gp.length_scale_s == 0.2);
    CHECK(o.gp.extrapolation == core::GpExtrapolation::kHoldLast);
    double sum = 0.0;
    for (std::size_t k = 0; k < stats.times_s.size(); ++k) {
      CHECK(o.training.targets[k] == stats.mean[i][k]);
      const double floor = settings.noise_floor_std[i];
      CHECK(o.training.noise_variances[k] == std::max(stats.variance[i][k], floor * floor));
      sum += stats.mean[i][k];
    }
    CHECK(o.gp.prior_mean == Approx(sum / 101.0));
  }
  CHECK(spec.q0_rad == std::vector<double>{0.3, 0.5});
  CHECK(spec.qd0_radps == std::vector<double>{0.0, 0.0});

  SECTION("degrees scale the targets and the variances") {
    settings.joint_scale_rad_per_unit = M_PI / 180.0;
    const core::SkillSpec deg = build(world, stats, settings);
    const double s = M_PI / 180.0;
    CHECK(deg.outputs[1].training.targets[50] == s * stats.mean[1][50]);
    CHECK(deg.outputs[1].training.noise_variances[50] == std::max(s * s * stats.variance[1][50], 1e-6));
  }
}

TEST_CASE("joint space on a three-joint arm file: its shape, torque and joint limits", "[lasa]") {
  const core::World world = three_link_world();
  const auto stats = hand_stats(
      3, 51, [](int c, double u) { return 0.2 * c + 0.3 * u; }, [](int, double) { return 1e-4; });
  const core::SkillSpec spec =
      build(world, stats, core::default_demonstration_settings(world, core::DemonstrationSpace::kJoint));
  REQUIRE(spec.outputs.size() == 3);
  CHECK(spec.model.kind == core::ArmKind::kChain);
  CHECK(spec.horizon == 20);  // 3:3:20
  CHECK(spec.torque_max_nm == std::vector<double>{60.0, 60.0, 30.0});
  CHECK(spec.joint_min_rad == std::vector<double>{-2.6, -2.0, -2.4});
  CHECK(spec.joint_max_rad == std::vector<double>{2.6, 2.0, 2.4});
  CHECK(spec.outputs[2].training.noise_variances[0] == 1e-4);  // above the default 1 mrad floor
  CHECK(spec.q0_rad == std::vector<double>{0.0, 0.2, 0.4});

  SECTION("a joint without an effort limit is refused") {
    core::World bare = world;
    bare.chain.joints[1].effort_limit_nm = INFINITY;
    CHECK_THROWS_WITH(build(bare, stats, core::DemonstrationSkillSettings{}),
                      Contains("joint 2 (shoulder)") && Contains("no effort limit"));
  }
  SECTION("a column count other than the joint count is refused") {
    const auto two = hand_stats(
        2, 51, [](int, double u) { return u; }, [](int, double) { return 0.0; });
    CHECK_THROWS_WITH(build(world, two, core::DemonstrationSkillSettings{}),
                      Contains("the arm has 3 joints, the demonstrations 2 coordinates"));
  }
}

TEST_CASE("2-D on a tilted plane on the WAM: mapping and noise against a hand computation", "[lasa]") {
  const core::World world = core::paper_world(core::ArmKind::kWam4);
  // A 100 mm stroke, in mm; variance 4 mm² along x and 1 mm² along y in
  // the middle, 0 at the ends.
  const auto stats = hand_stats(
      2, 151, [](int c, double u) { return c == 0 ? -50.0 + 100.0 * u : 20.0 * std::sin(M_PI * u); },
      [](int c, double u) { return (c == 0 ? 4.0 : 1.0) * std::sin(M_PI * u); });
  core::DemonstrationSkillSettings s = core::default_demonstration_settings(world, core::DemonstrationSpace::kTask);
  const double a = M_PI / 6.0;  // the plane tilted 30° about world y
  s.task_scale_m_per_unit = 1e-3;
  s.plane_origin_m = core::Vector3(0.55, 0.0, 0.1);
  s.plane_axis_x = core::Vector3(std::cos(a), 0.0, std::sin(a));
  s.plane_axis_y = core::Vector3(0.0, 1.0, 0.0);
  s.normal_std_m = 0.002;
  s.noise_floor_std = {1e-3, 1e-3, 1e-3};
  const core::SkillSpec spec = build(world, stats, s);
  REQUIRE(spec.outputs.size() == 3);
  CHECK(spec.task_rows == std::vector<int>{0, 1, 2});
  // The shortest horizon the build has for 4 joints and 3 outputs.
  int shortest = 0;
  for (const gpmpc::core::ControllerShape& shape : gpmpc::core::built_controller_shapes())
    if (shape.joints == 4 && shape.outputs == 3 && (shortest == 0 || shape.horizon < shortest))
      shortest = shape.horizon;
  CHECK(spec.horizon == shortest);
  CHECK(spec.joint_velocity_damping == 0.1);  // 4 joints, 3 outputs
  CHECK(spec.outputs[0].gp.sigma_f == 0.2);
  // Hand computation at the middle sample (u = 0.5): x = 0, y = 20 mm,
  // var_x = 4 mm², var_y = 1 mm²; normal = axis_x × axis_y = (−sin a, 0, cos a).
  const std::size_t k = 75;
  const double x_mm = stats.mean[0][k], y_mm = stats.mean[1][k];
  const double vx = 4e-6 * std::sin(M_PI * 0.5), vy = 1e-6 * std::sin(M_PI * 0.5);  // m²
  const double expected_target[3] = {0.55 + 1e-3 * x_mm * std::cos(a), 1e-3 * y_mm, 0.1 + 1e-3 * x_mm * std::sin(a)};
  const double normal[3] = {-std::sin(a), 0.0, std::cos(a)};
  const double expected_variance[3] = {
      std::cos(a) * std::cos(a) * vx + normal[0] * normal[0] * 4e-6,
      vy,  // the normal has no y: 1 mm² is exactly the floor
      std::sin(a) * std::sin(a) * vx + normal[2] * normal[2] * 4e-6,
  };
  for (int r = 0; r < 3; ++r) {
    CAPTURE(r);
    CHECK(spec.outputs[static_cast<std::size_t>(r)].training.targets[k] == Approx(expected_target[r]).margin(1e-15));
    CHECK(spec.outputs[static_cast<std::size_t>(r)].training.noise_variances[k] ==
          Approx(std::max(expected_variance[r], 1e-6)).epsilon(1e-12));
  }
  // At the start the variance is 0: only the normal's share, floored.
  CHECK(spec.outputs[1].training.noise_variances[0] == 1e-6);
  CHECK(spec.outputs[2].training.noise_variances[0] == Approx(std::cos(a) * std::cos(a) * 4e-6));
  // The start is the IK of the mean's first point on the true arm.
  const core::SerialArm<4> truth(core::wam4_parameters(world.wam4));
  core::JointVector<4> q0;
  for (int j = 0; j < 4; ++j) q0(j) = spec.q0_rad[static_cast<std::size_t>(j)];
  const core::Vector3 tool = truth.tool_position(q0);
  for (int r = 0; r < 3; ++r)
    CHECK(tool(r) == Approx(spec.outputs[static_cast<std::size_t>(r)].training.targets[0]).margin(1e-7));
  // The WAM's joint range (wam4.md) bounds the skill, and the start lies in it.
  const core::JointVector<4> lower = core::wam4_joint_min_rad(), upper = core::wam4_joint_max_rad();
  REQUIRE(spec.joint_min_rad.size() == 4);
  REQUIRE(spec.joint_max_rad.size() == 4);
  for (int j = 0; j < 4; ++j) {
    CHECK(spec.joint_min_rad[static_cast<std::size_t>(j)] == lower(j));
    CHECK(spec.joint_max_rad[static_cast<std::size_t>(j)] == upper(j));
    CHECK((q0(j) >= lower(j) && q0(j) <= upper(j)));
  }
}

TEST_CASE("the plane rule reduces to the LASA rule on LASA's plane", "[lasa]") {
  const core::World world = core::lasa_wam_world();
  const auto stats = hand_stats(
      2, 101, [](int c, double u) { return c == 0 ? -40.0 * (1.0 - u) : 20.0 * (1.0 - u) * (1.0 - u); },
      [](int c, double u) { return (c == 0 ? 2.0 : 0.5) * u * (1.0 - u); });
  const core::LasaWorkspaceMapping m = core::lasa_wam_mapping();
  core::DemonstrationSkillSettings s = core::default_demonstration_settings(world, core::DemonstrationSpace::kTask);
  s.task_scale_m_per_unit = m.scale_m_per_unit;
  s.plane_origin_m = m.origin_m;
  s.plane_axis_x = m.axis_x;
  s.plane_axis_y = m.axis_y;
  s.normal_std_m = m.normal_std_m;
  s.noise_floor_std = {core::kLasaNoiseFloorStdM, core::kLasaNoiseFloorStdM, core::kLasaNoiseFloorStdM};
  const core::SkillSpec ours = build(world, stats, s);
  const core::SkillSpec lasa = core::lasa_wam_skill(stats, core::LasaSetting{}, m, world);
  for (std::size_t r = 0; r < 3; ++r) {
    CHECK(ours.outputs[r].training.targets == lasa.outputs[r].training.targets);
    CHECK(ours.outputs[r].training.noise_variances == lasa.outputs[r].training.noise_variances);
    CHECK(ours.outputs[r].gp.prior_mean == lasa.outputs[r].gp.prior_mean);
  }
  for (std::size_t j = 0; j < 4; ++j) CHECK(ours.q0_rad[j] == Approx(lasa.q0_rad[j]).margin(1e-6));
}

TEST_CASE("3-D demonstrations on the WAM: world = origin + scale p", "[lasa]") {
  const core::World world = core::paper_world(core::ArmKind::kWam4);
  const auto stats = hand_stats(
      3, 101, [](int c, double u) { return c == 0   ? 50.0 * u
                                           : c == 1 ? -30.0 * u
                                                    : 40.0 * u * (1.0 - u); },
      [](int c, double u) { return (1.0 + c) * u * (1.0 - u); });
  core::DemonstrationSkillSettings s = core::default_demonstration_settings(world, core::DemonstrationSpace::kTask);
  s.task_scale_m_per_unit = 1e-3;
  s.origin_m = core::Vector3(0.5, 0.1, 0.2);
  const core::SkillSpec spec = build(world, stats, s);
  for (std::size_t k : {std::size_t{0}, std::size_t{37}, std::size_t{100}})
    for (std::size_t r = 0; r < 3; ++r) {
      CHECK(spec.outputs[r].training.targets[k] == Approx(s.origin_m(static_cast<int>(r)) + 1e-3 * stats.mean[r][k]));
      CHECK(spec.outputs[r].training.noise_variances[k] == std::max(1e-6 * stats.variance[r][k], 1e-6));
    }
}

TEST_CASE("the planar arm's task space: 2 outputs on its y-z plane", "[lasa]") {
  const core::World world = core::paper_world(core::ArmKind::kPlanar2);
  const auto stats = hand_stats(
      2, 101, [](int c, double u) { return c == 0 ? 100.0 * u : 50.0 * std::sin(M_PI * u); },
      [](int, double) { return 0.0; });
  core::DemonstrationSkillSettings s = core::default_demonstration_settings(world, core::DemonstrationSpace::kTask);
  s.task_scale_m_per_unit = 1e-3;
  s.plane_origin_m = core::Vector3(0.0, 0.5, 0.3);
  const core::SkillSpec spec = build(world, stats, s);
  CHECK(spec.task_rows == std::vector<int>{1, 2});
  REQUIRE(spec.outputs.size() == 2);
  CHECK(spec.outputs[0].name == "y");
  CHECK(spec.outputs[1].training.targets[50] == Approx(0.3 + 0.05));
  CHECK(spec.outputs[0].training.noise_variances[50] == 1e-6);  // the default 1 mm floor; no normal row
  CHECK(spec.joint_velocity_damping == 0.0);
}

TEST_CASE("the demonstration skill's refusals", "[lasa]") {
  const core::World planar = core::paper_world(core::ArmKind::kPlanar2);
  const core::World wam = core::paper_world(core::ArmKind::kWam4);
  const auto flat = hand_stats(
      2, 51, [](int c, double u) { return c == 0 ? 50.0 * u : 0.0; }, [](int, double) { return 0.0; });
  core::DemonstrationSkillSettings task = core::default_demonstration_settings(wam, core::DemonstrationSpace::kTask);
  task.task_scale_m_per_unit = 1e-3;
  task.plane_origin_m = core::Vector3(0.55, 0.0, 0.0);

  SECTION("task space needs 2 or 3 coordinates") {
    const auto four = hand_stats(
        4, 51, [](int, double u) { return u; }, [](int, double) { return 0.0; });
    CHECK_THROWS_WITH(build(wam, four, task), Contains("2-D or 3-D demonstrations, got 4"));
  }
  SECTION("3-D demonstrations on the planar arm") {
    const auto three = hand_stats(
        3, 51, [](int, double u) { return u; }, [](int, double) { return 0.0; });
    core::DemonstrationSkillSettings s = core::default_demonstration_settings(planar, core::DemonstrationSpace::kTask);
    CHECK_THROWS_WITH(build(planar, three, s), Contains("3-D demonstrations on the planar arm"));
  }
  SECTION("axes that are not unit, not orthogonal or not finite") {
    task.plane_axis_x = core::Vector3(2.0, 0.0, 0.0);
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("unit vectors"));
    task.plane_axis_x = core::Vector3(std::sqrt(0.5), std::sqrt(0.5), 0.0);
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("orthogonal"));
    task.plane_axis_x = core::Vector3(NAN, 0.0, 0.0);
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("finite"));
  }
  SECTION("a plane off the planar arm's y-z plane") {
    core::DemonstrationSkillSettings s = core::default_demonstration_settings(planar, core::DemonstrationSpace::kTask);
    s.plane_axis_x = core::Vector3(1.0, 0.0, 0.0);
    s.plane_axis_y = core::Vector3(0.0, 0.0, 1.0);
    CHECK_THROWS_WITH(build(planar, flat, s), Contains("y-z plane"));
  }
  SECTION("bad noise floors") {
    task.noise_floor_std = {1e-3, 1e-3};
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("2 given, the skill has 3 outputs"));
    task.noise_floor_std = {1e-3, 0.0, 1e-3};
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("noise floor 1 must be finite and > 0"));
    task.noise_floor_std = {1e-3, 1e-3, INFINITY};
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("noise floor 2"));
  }
  SECTION("a bad unit scale or normal std") {
    task.task_scale_m_per_unit = -1.0;
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("scale must be finite and > 0"));
    task.task_scale_m_per_unit = 1e-3;
    task.normal_std_m = 0.0;
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("normal's noise std"));
  }
  SECTION("an unreachable start, and the first unreachable time of the mean path") {
    task.plane_origin_m = core::Vector3(3.0, 0.0, 0.0);
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("mean's start (t = 0 s) is not reachable"));
    // From 0.55 m out along x, 1 mm per unit: x runs to 0.55 + 0.9 = 1.45 m,
    // past the WAM's 0.90 m reach between sample 0 and the end.
    task.plane_origin_m = core::Vector3(0.55, 0.0, 0.0);
    task.task_scale_m_per_unit = 0.018;
    CHECK_THROWS_WITH(build(wam, flat, task), Contains("the mean path is not reachable at t = "));
  }
}
