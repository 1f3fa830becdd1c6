#include "gpmpc/core/skill/paper_skills.hpp"

#include <algorithm>
#include <cmath>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {
namespace {

constexpr double kTrainingPeriod = 0.02;  // 50 Hz
constexpr double kStaticRegion = 2.0;     // s, planar-joint

std::vector<double> training_times(double duration_s) {
  std::vector<double> t;
  for (int i = 0; i * kTrainingPeriod <= duration_s + 1e-9; ++i) t.push_back(i * kTrainingPeriod);
  return t;
}

SkillSpec planar_common(const World& world) {
  if (world.arm != ArmKind::kPlanar2)
    throw_setup_error("planar skill", "the world's arm is ", to_string(world.arm), ", not planar2");
  SkillSpec s;
  s.model = controller_arm_model(world);
  s.horizon = 20;
  s.period_s = 0.01;
  s.torque_weight = {1e-3, 1e-3};
  s.torque_min_nm = {-40.0, -40.0};
  s.torque_max_nm = {40.0, 40.0};
  s.qd0_radps = {0.0, 0.0};
  return s;
}

GpSettings paper_gp() {
  GpSettings g;
  g.sigma_f = 30.0;
  g.length_scale_s = 0.2;  // the paper's "l = 10" in 50 Hz samples
  return g;
}

}  // namespace

std::array<double, 2> planar_reference(double tau_s) noexcept {
  const double t = std::clamp(tau_s, 0.0, kPlanarReferenceDuration);
  return {0.5 * std::sin(2.0 * t) + 0.2 * std::sin(t) + 0.05 * std::sin(10.0 * t) + 1.0,
          0.2 * std::sin(3.0 * t) + 0.1 * std::sin(1.5 * t) + 0.035 * std::sin(7.0 * t) + 1.0};
}

std::array<double, 2> planar_inverse_kinematics(double y, double z, const PlanarTwoLinkParameters& p) noexcept {
  const double l1 = p.link1_length_m, l2 = p.link2_length_m;
  const double c2 = std::clamp((y * y + z * z - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0);
  const double q2 = std::acos(c2);
  const double q1 = std::atan2(z, y) - std::atan2(l2 * std::sin(q2), l1 + l2 * std::cos(q2));
  return {q1, q2};
}

std::array<double, 2> planar_joint_reference(double t_s) noexcept { return planar_reference(t_s - kStaticRegion); }

World planar_paper_world() { return paper_world(ArmKind::kPlanar2); }

SkillSpec planar_joint_skill(const World& world) {
  SkillSpec s = planar_common(world);
  s.name = "planar-joint";
  s.space = TrackingSpace::kJoint;
  s.duration_s = kStaticRegion + kPlanarReferenceDuration;
  const std::vector<double> t = training_times(s.duration_s);
  const std::vector<double> noise = noise_variances_by_region(t, {{0.0, 1e3}, {2.0, 0.75}, {4.0, 0.05}});
  for (int j = 0; j < 2; ++j) {
    OutputSpec o;
    o.name = j == 0 ? "q1" : "q2";
    o.gp = paper_gp();
    o.wrap_angle = true;
    o.training.times_s = t;
    for (double ti : t) o.training.targets.push_back(planar_joint_reference(ti)[static_cast<std::size_t>(j)]);
    o.training.noise_variances = noise;
    s.outputs.push_back(std::move(o));
  }
  const auto start = planar_joint_reference(0.0);
  s.q0_rad = {start[0], start[1]};
  return s;
}

std::array<double, 2> placed_task_reference(double t_s, const PlanarTaskPlacement& placement) noexcept {
  const auto p = planar_reference(t_s);
  return placement.to_arm(p[0], p[1]);
}

std::array<double, 2> planar_task_reference(double t_s) noexcept { return placed_task_reference(t_s, {}); }

SkillSpec planar_task_skill(double velocity_weight, const PlanarTaskPlacement& placement, const World& world) {
  SkillSpec s = planar_common(world);
  s.name = velocity_weight > 1.0 ? "planar-task-vel100" : "planar-task";
  s.space = TrackingSpace::kTask;
  s.task_rows = {1, 2};
  s.duration_s = kPlanarReferenceDuration;
  s.velocity_weight = velocity_weight;
  s.joint_velocity_damping = 0.0;
  s.joint_min_rad = {-MpcSettings<1, 1>::kInf, -MpcSettings<1, 1>::kInf};
  s.joint_max_rad = {MpcSettings<1, 1>::kInf, 2.0};
  const std::vector<double> t = training_times(s.duration_s);
  const double noise_std = 0.05 * placement.scale;
  for (int axis = 0; axis < 2; ++axis) {
    OutputSpec o;
    o.name = axis == 0 ? "y" : "z";
    o.gp = paper_gp();
    o.training.times_s = t;
    for (double ti : t)
      o.training.targets.push_back(placed_task_reference(ti, placement)[static_cast<std::size_t>(axis)]);
    o.training.noise_variances.assign(t.size(), noise_std * noise_std);
    s.outputs.push_back(std::move(o));
  }
  // The printed limits y ≤ 1.6 m, z ≥ 0.8 m, placed with the path.
  s.outputs[0].max = placement.to_arm(1.6, 0.0)[0];
  s.outputs[1].min = placement.to_arm(0.0, 0.8)[1];
  // Start at rest at the path's start, clamped into the limits.
  const auto start = placed_task_reference(0.0, placement);
  const auto q = planar_inverse_kinematics(std::min(start[0], s.outputs[0].max), std::max(start[1], s.outputs[1].min),
                                           world.planar);
  s.q0_rad = {q[0], q[1]};
  return s;
}

}  // namespace gpmpc::core
