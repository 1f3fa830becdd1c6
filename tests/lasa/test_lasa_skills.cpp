#include <cmath>
#include <optional>
#include <string>

#include <catch2/catch.hpp>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"
#include "gpmpc/experiment/lasa_closed_loop.hpp"
#include "lasa_test_support.hpp"
#include "support/sanitizers.hpp"

namespace core = gpmpc::core;
namespace fs = std::filesystem;
using gpmpc::experiment::lasa::run_lasa_closed_loop;

namespace {

// Three noise-free strokes toward (0, 0) from nearby starts, in dataset
// units (mm): enough for a skill without the dataset.
core::DemonstrationStatistics synthetic_stats() {
  core::DemonstrationSet set;
  set.name = "Synthetic";
  set.coordinate_names = {"x", "y"};
  for (int d = 0; d < 3; ++d) {
    core::Demonstration demo;
    demo.positions.resize(2);
    const double duration = 3.0 + 0.4 * d;
    for (int k = 0; k < 300; ++k) {
      const double u = k / 299.0, fade = (1.0 - u) * (1.0 - u);
      demo.times_s.push_back(u * duration);
      demo.positions[0].push_back((-40.0 - d) * fade + 30.0 * std::sin(M_PI * u));
      demo.positions[1].push_back((20.0 + 2.0 * d) * fade);
    }
    set.demos.push_back(std::move(demo));
  }
  return core::demonstration_statistics(set);
}

}  // namespace

TEST_CASE("IK of the WAM reaches the writing plane's points and the seed is near the goal", "[lasa][skill]") {
  const core::SerialArm<4> arm(core::wam4_parameters());
  const auto mapping = core::lasa_wam_mapping();
  for (const auto& [x, y] :
       std::vector<std::pair<double, double>>{{0, 0}, {-50, -45}, {48, 50}, {-50, 50}, {48, -45}}) {
    const core::Vector3 target = mapping.to_world(x, y);
    const auto ik = core::wam_inverse_kinematics(arm, target, core::lasa_wam_seed());
    INFO("dataset point (" << x << ", " << y << "), IK error " << ik.error_m << " m");
    REQUIRE(ik.converged);
    CHECK((arm.tool_position(ik.q) - target).norm() < 1e-7);
    CHECK(
        ((ik.q - core::wam4_joint_min_rad()).minCoeff() > 0.0 && (core::wam4_joint_max_rad() - ik.q).minCoeff() > 0.0));
  }
  CHECK((arm.tool_position(core::lasa_wam_seed()) - mapping.origin_m).norm() < 0.15);
}

TEST_CASE("the LASA skill: GPs per world axis, floored noise, the plane normal, per-setting weights", "[lasa][skill]") {
  const auto stats = synthetic_stats();
  core::LasaSetting setting;
  setting.run = core::LasaRun::kZeroTorqueCost;
  const core::SkillSpec zero = core::lasa_wam_skill(stats, setting);
  core::validate(zero);
  CHECK(zero.model.kind == core::ArmKind::kWam4);
  CHECK(zero.horizon == 45);
  CHECK(zero.period_s == 0.01);
  // The controller's model: the world's WAM with every link 10 % heavier.
  CHECK(core::lasa_wam_world().model_error.relative_error == Approx(0.10));
  for (int i = 0; i < 4; ++i)
    CHECK(zero.model.wam4.links[static_cast<std::size_t>(i)].mass_kg ==
          Approx(1.1 * core::wam4_parameters().links[static_cast<std::size_t>(i)].mass_kg));
  CHECK(zero.task_rows == std::vector<int>{0, 1, 2});
  CHECK(zero.duration_s == Approx(stats.duration_s + core::kLasaSettleS));
  CHECK(zero.torque_weight == std::vector<double>(4, 0.0));
  CHECK(zero.joint_velocity_damping > 0.0);  // else the zero-cost Hessian is singular
  CHECK(zero.torque_max_nm[1] == Approx(84.2));
  CHECK(zero.joint_max_rad[3] == Approx(3.1));
  CHECK(zero.disturbance_observer);
  REQUIRE(zero.outputs.size() == 3);
  const auto mapping = core::lasa_wam_mapping();
  // Training at 50 Hz on the statistics' grid; x, y the mapped mean.
  const auto& x = zero.outputs[0];
  REQUIRE(x.training.times_s.size() == stats.times_s.size());
  CHECK(x.training.times_s[1] == Approx(0.02));
  CHECK(x.training.targets.front() == Approx(mapping.to_world(stats.mean[0][0], stats.mean[1][0])(0)));
  CHECK(x.training.targets.back() == Approx(mapping.origin_m(0)));
  // All demos end at the goal: there the variance is 0 and the floor holds.
  const double floor2 = core::kLasaNoiseFloorStdM * core::kLasaNoiseFloorStdM;
  CHECK(x.training.noise_variances.back() == Approx(floor2));
  double largest = 0.0;
  for (double v : x.training.noise_variances) {
    CHECK(v >= floor2);
    largest = std::max(largest, v);
  }
  const double s2 = mapping.scale_m_per_unit * mapping.scale_m_per_unit;
  CHECK(largest == Approx(s2 * *std::max_element(stats.variance[0].begin(), stats.variance[0].end())));
  // z: the plane's normal, constant at the plane with noise std 1 mm.
  const auto& z = zero.outputs[2];
  for (std::size_t k = 0; k < z.training.targets.size(); ++k) {
    CHECK(z.training.targets[k] == Approx(0.0).margin(1e-15));
    CHECK(z.training.noise_variances[k] == Approx(core::kLasaNormalStdM * core::kLasaNormalStdM));
  }
  // The start: at rest at the IK of the mean start point.
  const core::SerialArm<4> arm(core::wam4_parameters());
  const Eigen::Map<const core::JointVector<4>> q0(zero.q0_rad.data());
  CHECK((arm.tool_position(q0) - mapping.to_world(stats.mean[0][0], stats.mean[1][0])).norm() < 1e-7);

  setting.run = core::LasaRun::kTorqueCost;
  CHECK(core::lasa_wam_skill(stats, setting).torque_weight == std::vector<double>(4, core::kLasaTorqueWeight));
  setting.run = core::LasaRun::kTorqueCostVelocity10;
  const auto vel = core::lasa_wam_skill(stats, setting);
  CHECK(vel.velocity_weight == Approx(10.0));
  CHECK(vel.torque_weight == std::vector<double>(4, core::kLasaTorqueWeight));
  setting.disturbance_observer = false;
  CHECK_FALSE(core::lasa_wam_skill(stats, setting).disturbance_observer);
}

TEST_CASE("the constrained run's limit cuts the mean path but not its start or goal", "[lasa][skill]") {
  const auto stats = synthetic_stats();
  const auto mapping = core::lasa_wam_mapping();
  const auto limit = core::lasa_task_limit(stats, mapping);
  REQUIRE(limit.present);
  CHECK(limit.cut_fraction > 0.0);
  core::LasaSetting setting;
  setting.run = core::LasaRun::kConstrained;
  const auto spec = core::lasa_wam_skill(stats, setting);
  CHECK(spec.velocity_weight_outside_limits == Approx(100.0));
  const auto& o = spec.outputs[static_cast<std::size_t>(limit.axis)];
  CHECK((limit.upper ? o.max : o.min) == Approx(limit.value_m));
  const auto inside = [&](double v) { return limit.upper ? v < limit.value_m : v > limit.value_m; };
  CHECK(inside(o.training.targets.front()));
  CHECK(inside(o.training.targets.back()));
  int outside = 0;
  for (double v : o.training.targets) outside += inside(v) ? 0 : 1;
  CHECK(outside > 0);
}

TEST_CASE("every LASA shape is reachable with margin in the mapped workspace", "[lasa][skill]") {
  const fs::path dir = gpmpc::test::lasa_directory();
  if (gpmpc::test::skip_without_lasa(dir)) return;
  const auto shapes = gpmpc::setup::lasa_shapes(dir);
  REQUIRE(shapes.size() == 30);
  const auto mapping = core::lasa_wam_mapping();
  // Under ASan every tenth shape: the inverse kinematics of every point run
  // some 40 times slower there, and the default build checks all 30.
  const std::size_t stride = gpmpc::test::kUnderAddressSanitizer ? 10 : 1;
  for (std::size_t i = 0; i < shapes.size(); i += stride) {
    const std::string& shape = shapes[i];
    const auto stats = core::demonstration_statistics(gpmpc::setup::read_lasa_mat(dir / (shape + ".mat")));
    const auto reach = core::lasa_reachability(stats, mapping);
    INFO(shape << ": " << reach.reason << "; joint margin " << reach.min_joint_margin_rad
               << " rad, smallest singular value " << reach.min_singular_value << " m/rad, farthest "
               << reach.max_distance_from_shoulder_m << " m");
    CHECK(reach.reachable);
    CHECK(reach.min_joint_margin_rad >= core::kLasaJointMarginRad);
    CHECK(reach.max_distance_from_shoulder_m < 0.85);
  }
}

namespace {

// GShape's statistics, or none (the case reported as skipped) without the
// dataset.
std::optional<core::DemonstrationStatistics> gshape_statistics() {
  const fs::path file = gpmpc::test::lasa_directory() / "GShape.mat";
  if (gpmpc::test::skip_without_lasa(file)) return std::nullopt;
  return core::demonstration_statistics(gpmpc::setup::read_lasa_mat(file));
}

// The paper's torque-cost setting with the disturbance observer.
core::SkillSpec torque_cost_with_observer(const core::DemonstrationStatistics& stats) {
  core::LasaSetting setting;
  setting.run = core::LasaRun::kTorqueCost;
  setting.disturbance_observer = true;
  return core::lasa_wam_skill(stats, setting);
}

}  // namespace

TEST_CASE("GShape with torque cost and the observer ends at the goal on the true WAM", "[lasa][closed-loop]") {
  const auto gshape = gshape_statistics();
  if (!gshape) return;
  const core::DemonstrationStatistics& stats = *gshape;
  const core::World world = core::lasa_wam_world();
  const auto mapping = core::lasa_wam_mapping();
  const auto m = run_lasa_closed_loop(world, torque_cost_with_observer(stats), stats, mapping);
  INFO("goal error " << m.goal_error_m << " m, max err/std " << m.max_err_over_std << ", rmse " << m.rmse_m
                     << " m, mean |tau| " << m.mean_abs_tau_nm);
  // The paper's "goal within 1 mm" (measured 0.04 mm).
  CHECK(m.goal_error_m < 1e-3);
  CHECK(m.max_err_over_std <= 1.0);  // Fig. 4: within the exemplar std (measured 0.04)
  CHECK(m.rmse_m < 3e-4);            // measured 0.18 mm
  CHECK(m.fallback_steps == 0);
  CHECK(m.max_violation <= 1e-6);
  CHECK(m.mean_abs_tau_nm > 1.0);  // holding the arm out against gravity
}

// gpmpc-experiment lasa --command-delay-substeps: the delay model of
// gpmpc-sim in real time reaches the LASA loop. A command that acts 3 ms
// into its period changes the run (the first 3 substeps keep the previous
// torque) without spoiling it; a delay of a whole period is refused.
TEST_CASE("GShape with a command delay: the run changes, the goal is still met", "[lasa][closed-loop]") {
  const auto gshape = gshape_statistics();
  if (!gshape) return;
  const core::DemonstrationStatistics& stats = *gshape;
  const core::World world = core::lasa_wam_world();
  const auto mapping = core::lasa_wam_mapping();
  const core::SkillSpec spec = torque_cost_with_observer(stats);
  const auto prompt = run_lasa_closed_loop(world, spec, stats, mapping);
  const auto delayed = run_lasa_closed_loop(world, spec, stats, mapping, nullptr, core::kDefaultHoldDampingNms, 3);
  INFO("rmse " << prompt.rmse_m << " against " << delayed.rmse_m << " m; goal " << prompt.goal_error_m << " against "
               << delayed.goal_error_m << " m");
  CHECK(delayed.rmse_m != prompt.rmse_m);
  CHECK(delayed.goal_error_m < 1e-3);
  CHECK(delayed.fallback_steps == 0);
  CHECK_THROWS_AS(run_lasa_closed_loop(world, spec, stats, mapping, nullptr, core::kDefaultHoldDampingNms, 10),
                  core::SetupError);
}

// The paper's method (no observer): the model error leaves an offset, mostly
// along the plane's normal, the direction of gravity (measured 8.96 mm, of
// which 1.80 mm in the plane). docs/paper-claims.md reports the miss of the
// 1 mm claim; this test holds the measured figures with a 5 % margin.
TEST_CASE("GShape without the observer: in the plane within 2 mm of the goal", "[lasa][closed-loop]") {
  const auto gshape = gshape_statistics();
  if (!gshape) return;
  const core::DemonstrationStatistics& stats = *gshape;
  const core::World world = core::lasa_wam_world();
  core::LasaSetting setting;
  setting.run = core::LasaRun::kTorqueCost;
  setting.disturbance_observer = false;
  const auto m = run_lasa_closed_loop(world, core::lasa_wam_skill(stats, setting), stats, core::lasa_wam_mapping());
  INFO("goal error " << m.goal_error_m << " m, in the plane " << m.goal_error_plane_m << " m, normal "
                     << m.goal_normal_offset_m << " m");
  CHECK(m.goal_error_plane_m <= 2e-3);
  CHECK(m.goal_error_m < 9.4e-3);
  CHECK(m.max_err_over_std <= 1.0);  // measured 0.28
}

// Fig. 5: the same constrained shape with the default weights (red) and with
// the velocity cost x100 near the limit (green): green leaves the mean more
// and sits on the limit less; the raised weight fires only in green.
TEST_CASE("GShape constrained: velocity x100 leaves the mean and the limit more than the default weights",
          "[lasa][closed-loop]") {
  const auto gshape = gshape_statistics();
  if (!gshape) return;
  const core::DemonstrationStatistics& stats = *gshape;
  const core::World world = core::lasa_wam_world();
  const auto mapping = core::lasa_wam_mapping();
  core::LasaSetting setting;
  setting.disturbance_observer = false;
  setting.run = core::LasaRun::kConstrainedDefault;
  const auto red = run_lasa_closed_loop(world, core::lasa_wam_skill(stats, setting), stats, mapping);
  setting.run = core::LasaRun::kConstrained;
  const auto green = run_lasa_closed_loop(world, core::lasa_wam_skill(stats, setting), stats, mapping);
  INFO("RMSE red " << red.rmse_m << " green " << green.rmse_m << "; on the limit " << red.limit_active_steps << " / "
                   << green.limit_active_steps);
  CHECK(red.velocity_raised_steps == 0);
  CHECK(green.velocity_raised_steps > 0);
  CHECK(green.rmse_m > red.rmse_m);
  CHECK(green.limit_active_steps < red.limit_active_steps);
  CHECK(red.max_task_violation_m < 1e-5);    // measured 1 µm
  CHECK(green.max_task_violation_m < 3e-4);  // measured 0.22 mm: the relaxed state rows
}
