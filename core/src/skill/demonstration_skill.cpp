#include "gpmpc/core/skill/demonstration_skill.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>

#include <Eigen/Dense>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"

namespace gpmpc::core {
namespace {

template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  throw_setup_error("demonstration skill", parts...);
}

std::string format(const Vector3& v) {
  std::ostringstream s;
  s.precision(17);
  s << "(" << v(0) << ", " << v(1) << ", " << v(2) << ")";
  return s.str();
}

bool finite(const Vector3& v) { return v.allFinite(); }

// How close to unit length and to orthogonal the plane's axes must be.
constexpr double kAxisTolerance = 1e-9;
constexpr double kIkToleranceM = 1e-7;

// The shortest built horizon for (joints, outputs); 20 when none is built
// (validate() then names the built shapes).
int shortest_built_horizon(int joints, int outputs) {
  int shortest = 0;
  for (const ControllerShape& shape : built_controller_shapes())
    if (shape.joints == joints && shape.outputs == outputs && (shortest == 0 || shape.horizon < shortest))
      shortest = shape.horizon;
  return shortest == 0 ? 20 : shortest;
}

void check_settings(const World& world, const DemonstrationStatistics& stats, const DemonstrationSkillSettings& s) {
  const int nq = joint_count(world);
  const int nc = stats.coordinates();
  if (stats.times_s.size() < 2) fail(stats.name, ": fewer than two samples");
  if (s.space == DemonstrationSpace::kJoint) {
    if (nc != nq)
      fail(stats.name, ": joint space needs one coordinate per joint: the arm has ", nq, " joints, the demonstrations ",
           nc, " coordinates");
    if (!(s.joint_scale_rad_per_unit > 0.0) || !std::isfinite(s.joint_scale_rad_per_unit))
      fail("the joint unit's scale must be finite and > 0, got ", s.joint_scale_rad_per_unit, " rad per unit");
  } else {
    if (nc != 2 && nc != 3) fail(stats.name, ": task space needs 2-D or 3-D demonstrations, got ", nc, " coordinates");
    if (nc == 3 && world.arm == ArmKind::kPlanar2)
      fail(stats.name, ": 3-D demonstrations on the planar arm, which moves in its y-z plane: give 2-D ones");
    if (!(s.task_scale_m_per_unit > 0.0) || !std::isfinite(s.task_scale_m_per_unit))
      fail("the task unit's scale must be finite and > 0, got ", s.task_scale_m_per_unit, " m per unit");
    if (nc == 2) {
      if (!finite(s.plane_origin_m)) fail("the plane's origin must be finite, got ", format(s.plane_origin_m));
      if (!finite(s.plane_axis_x) || !finite(s.plane_axis_y))
        fail("the plane's axes must be finite, got ", format(s.plane_axis_x), " and ", format(s.plane_axis_y));
      for (const Vector3* axis : {&s.plane_axis_x, &s.plane_axis_y})
        if (std::abs(axis->norm() - 1.0) > kAxisTolerance)
          fail("the plane's axes must be unit vectors, ", format(*axis), " has length ", axis->norm());
      if (std::abs(s.plane_axis_x.dot(s.plane_axis_y)) > kAxisTolerance)
        fail("the plane's axes must be orthogonal, ", format(s.plane_axis_x), " · ", format(s.plane_axis_y), " = ",
             s.plane_axis_x.dot(s.plane_axis_y));
      if (world.arm == ArmKind::kPlanar2 &&
          (s.plane_axis_x(0) != 0.0 || s.plane_axis_y(0) != 0.0 || s.plane_origin_m(0) != 0.0))
        fail("the planar arm moves in its y-z plane: the plane's origin and axes need x = 0, got origin ",
             format(s.plane_origin_m), ", axes ", format(s.plane_axis_x), " and ", format(s.plane_axis_y));
      if (!(s.normal_std_m > 0.0) || !std::isfinite(s.normal_std_m))
        fail("the normal's noise std must be finite and > 0, got ", s.normal_std_m, " m");
    } else if (!finite(s.origin_m)) {
      fail("the demonstrations' origin must be finite, got ", format(s.origin_m));
    }
  }
  const std::size_t outputs =
      s.space == DemonstrationSpace::kJoint ? static_cast<std::size_t>(nq) : demonstration_task_rows(world).size();
  if (!s.noise_floor_std.empty() && s.noise_floor_std.size() != outputs)
    fail("noise floors: ", s.noise_floor_std.size(), " given, the skill has ", outputs, " outputs");
  for (std::size_t i = 0; i < s.noise_floor_std.size(); ++i)
    if (!(s.noise_floor_std[i] > 0.0) || !std::isfinite(s.noise_floor_std[i]))
      fail("noise floor ", i, " must be finite and > 0, got ", s.noise_floor_std[i]);
}

// The mean's sample k as a point of the demonstrations.
std::vector<double> mean_sample(const DemonstrationStatistics& stats, std::size_t k) {
  std::vector<double> p;
  for (const auto& coordinate : stats.mean) p.push_back(coordinate[k]);
  return p;
}

// Noise variance of world row r at sample k, floored.
double task_variance(const DemonstrationStatistics& stats, const DemonstrationSkillSettings& s, bool normal_row,
                     int row, std::size_t k, double floor_std) {
  const double scale = s.task_scale_m_per_unit;
  double v = 0.0;
  if (stats.coordinates() == 2) {
    const Vector3 axes[2] = {s.plane_axis_x, s.plane_axis_y};
    for (int c = 0; c < 2; ++c) {
      const double a = scale * axes[c](row);
      v += a * a * stats.variance[static_cast<std::size_t>(c)][k];
    }
    if (normal_row) {
      const double n = s.plane_axis_x.cross(s.plane_axis_y)(row);
      v += n * n * s.normal_std_m * s.normal_std_m;
    }
  } else {
    v = scale * scale * stats.variance[static_cast<std::size_t>(row)][k];
  }
  return std::max(v, floor_std * floor_std);
}

template <int Nq>
TaskInverseKinematics solve_ik(const SerialArm<Nq>& arm, const JointChain& chain, const std::vector<int>& rows,
                               const Eigen::VectorXd& target, const std::vector<double>& seed_rad) {
  constexpr int kIterations = 300;
  constexpr double kDamping = 0.02;  // λ, m: bounds the step near singularities
  constexpr double kNullGain = 0.1;  // pull toward the seed in the null space
  using JointVec = JointVector<Nq>;
  const int nr = static_cast<int>(rows.size());
  JointVec qmin, qmax, seed;
  for (int j = 0; j < Nq; ++j) {
    qmin(j) = chain.joints[static_cast<std::size_t>(j)].position_min_rad;
    qmax(j) = chain.joints[static_cast<std::size_t>(j)].position_max_rad;
    seed(j) = seed_rad[static_cast<std::size_t>(j)];
  }
  const auto error_at = [&](const JointVec& q) {
    const Vector3 p = arm.tool_position(q);
    Eigen::VectorXd e(nr);
    for (int r = 0; r < nr; ++r) e(r) = target(r) - p(rows[static_cast<std::size_t>(r)]);
    return e;
  };
  JointVec q = seed.cwiseMax(qmin).cwiseMin(qmax);
  for (int it = 0; it < kIterations; ++it) {
    const Eigen::VectorXd e = error_at(q);
    // The last third refines without the null-space pull, so it converges.
    const bool refine = it >= 2 * kIterations / 3;
    if (refine && e.norm() < 1e-10) break;
    const Eigen::Matrix<double, 3, Nq> full = arm.tool_jacobian(q);
    Eigen::MatrixXd J(nr, Nq);
    for (int r = 0; r < nr; ++r) J.row(r) = full.row(rows[static_cast<std::size_t>(r)]);
    const Eigen::MatrixXd JJt = J * J.transpose() + kDamping * kDamping * Eigen::MatrixXd::Identity(nr, nr);
    const Eigen::MatrixXd J_pinv = J.transpose() * JJt.ldlt().solve(Eigen::MatrixXd::Identity(nr, nr));
    q += J_pinv * e;
    if (!refine) q += kNullGain * (Eigen::MatrixXd::Identity(Nq, Nq) - J_pinv * J) * (seed - q);
    q = q.cwiseMax(qmin).cwiseMin(qmax);
  }
  TaskInverseKinematics r;
  r.q_rad.assign(q.data(), q.data() + Nq);
  r.error_m = error_at(q).norm();
  r.converged = r.error_m < kIkToleranceM;
  return r;
}

// Seeds for the start's inverse kinematics: the WAM's posture over its
// writing plane; for the other arms every joint bent by ±0.5 rad (kept
// within its limits), so that a two-link arm tries both elbows.
std::vector<std::vector<double>> start_seeds(const World& world, const JointChain& chain) {
  if (world.arm == ArmKind::kWam4) {
    const JointVector<4> seed = lasa_wam_seed();
    return {std::vector<double>(seed.data(), seed.data() + 4)};
  }
  std::vector<std::vector<double>> seeds;
  for (double bend : {0.5, -0.5}) {
    std::vector<double> seed;
    for (const ChainJoint& joint : chain.joints) {
      double q = bend;
      if (q < joint.position_min_rad || q > joint.position_max_rad)
        q = std::isfinite(joint.position_min_rad) && std::isfinite(joint.position_max_rad)
                ? 0.5 * (joint.position_min_rad + joint.position_max_rad)
                : std::clamp(q, joint.position_min_rad, joint.position_max_rad);
      seed.push_back(q);
    }
    seeds.push_back(seed);
  }
  return seeds;
}

}  // namespace

const char* to_string(DemonstrationSpace space) noexcept {
  return space == DemonstrationSpace::kTask ? "task" : "joint";
}

std::vector<int> demonstration_task_rows(const World& world) {
  if (world.arm == ArmKind::kPlanar2) return {1, 2};
  return {0, 1, 2};
}

DemonstrationSkillSettings default_demonstration_settings(const World& world, DemonstrationSpace space) {
  DemonstrationSkillSettings s;
  s.space = space;
  if (world.arm == ArmKind::kPlanar2) {
    s.plane_axis_x = Vector3::UnitY();
    s.plane_axis_y = Vector3::UnitZ();
  }
  return s;
}

std::vector<double> demonstration_noise_floors(const World& world, const DemonstrationSkillSettings& settings) {
  if (!settings.noise_floor_std.empty()) return settings.noise_floor_std;
  if (settings.space == DemonstrationSpace::kJoint)
    return std::vector<double>(static_cast<std::size_t>(joint_count(world)), kDemonstrationJointNoiseFloorRad);
  return std::vector<double>(demonstration_task_rows(world).size(), kDemonstrationTaskNoiseFloorM);
}

Vector3 demonstration_world_point(const DemonstrationSkillSettings& s, const std::vector<double>& p) {
  if (p.size() == 2)
    return s.plane_origin_m + s.task_scale_m_per_unit * (p[0] * s.plane_axis_x + p[1] * s.plane_axis_y);
  if (p.size() == 3) return s.origin_m + s.task_scale_m_per_unit * Vector3(p[0], p[1], p[2]);
  fail("a task-space point has 2 or 3 coordinates, got ", p.size());
}

TaskInverseKinematics task_inverse_kinematics(const World& world, const std::vector<int>& rows,
                                              const Eigen::VectorXd& target_m, const std::vector<double>& seed_rad) {
  const JointChain chain = true_arm_chain(world);
  if (seed_rad.size() != chain.joints.size())
    fail("an inverse kinematics seed has ", seed_rad.size(), " joints, the arm ", chain.joints.size());
  if (static_cast<std::size_t>(target_m.size()) != rows.size())
    fail("an inverse kinematics target has ", target_m.size(), " rows, expected ", rows.size());
  return with_serial_arm(chain, [&](const auto& arm) { return solve_ik(arm, chain, rows, target_m, seed_rad); });
}

SkillSpec demonstration_skill(const World& world, const DemonstrationStatistics& stats,
                              const DemonstrationSkillSettings& settings) {
  validate(world);
  check_settings(world, stats, settings);
  const int nq = joint_count(world);
  const bool joint_space = settings.space == DemonstrationSpace::kJoint;
  JointChain chain = true_arm_chain(world);
  if (world.arm == ArmKind::kWam4) {
    // wam4_chain() leaves the joints unlimited (the skills carry their
    // limits): the WAM's range (wam4.md) bounds the IK start, the path's
    // reachability check and the skill's joint limits.
    const JointVector<4> lower = wam4_joint_min_rad(), upper = wam4_joint_max_rad();
    for (int j = 0; j < 4; ++j) {
      chain.joints[static_cast<std::size_t>(j)].position_min_rad = lower(j);
      chain.joints[static_cast<std::size_t>(j)].position_max_rad = upper(j);
    }
  }
  const std::vector<double> floors = demonstration_noise_floors(world, settings);

  SkillSpec spec;
  spec.name = stats.name;
  spec.model = controller_arm_model(world);
  spec.space = joint_space ? TrackingSpace::kJoint : TrackingSpace::kTask;
  if (!joint_space) spec.task_rows = demonstration_task_rows(world);
  const int ny = joint_space ? nq : static_cast<int>(spec.task_rows.size());
  spec.horizon = shortest_built_horizon(nq, ny);
  spec.period_s = 0.01;
  spec.duration_s = stats.duration_s + kDemonstrationSettleS;

  const std::size_t n = stats.times_s.size();
  const char* row_names[3] = {"x", "y", "z"};
  for (int i = 0; i < ny; ++i) {
    const std::size_t ui = static_cast<std::size_t>(i);
    OutputSpec o;
    o.training.times_s = stats.times_s;
    if (joint_space) {
      o.name = "q" + std::to_string(i + 1);
      o.wrap_angle = chain.joints[ui].continuous;
      const double scale = settings.joint_scale_rad_per_unit;
      for (std::size_t k = 0; k < n; ++k) {
        o.training.targets.push_back(scale * stats.mean[ui][k]);
        o.training.noise_variances.push_back(std::max(scale * scale * stats.variance[ui][k], floors[ui] * floors[ui]));
      }
      o.gp.sigma_f = kDemonstrationJointSignalStdRad;
    } else {
      const int row = spec.task_rows[ui];
      o.name = row_names[row];
      const bool normal_row = stats.coordinates() == 2 && spec.task_rows.size() == 3;
      for (std::size_t k = 0; k < n; ++k) {
        o.training.targets.push_back(demonstration_world_point(settings, mean_sample(stats, k))(row));
        o.training.noise_variances.push_back(task_variance(stats, settings, normal_row, row, k, floors[ui]));
      }
      o.gp.sigma_f = kDemonstrationTaskSignalStdM;
    }
    double sum = 0.0;
    for (double target : o.training.targets) sum += target;
    o.gp.length_scale_s = kDemonstrationLengthScaleS;
    o.gp.prior_mean = sum / static_cast<double>(n);
    o.gp.extrapolation = GpExtrapolation::kHoldLast;
    spec.outputs.push_back(std::move(o));
  }

  set_limits_from_arm(chain, "demonstrations", spec);
  spec.torque_weight.assign(static_cast<std::size_t>(nq), kDemonstrationTorqueWeight);
  if (nq > ny) spec.joint_velocity_damping = kLasaJointVelocityDamping;

  if (joint_space) {
    for (const OutputSpec& o : spec.outputs) spec.q0_rad.push_back(o.training.targets.front());
  } else {
    // The start by IK of the mean's first point; then every mean sample,
    // each from the previous solution.
    Eigen::VectorXd target(ny);
    const auto target_at = [&](std::size_t k) {
      for (int i = 0; i < ny; ++i) target(i) = spec.outputs[static_cast<std::size_t>(i)].training.targets[k];
    };
    target_at(0);
    TaskInverseKinematics start;
    for (const std::vector<double>& seed : start_seeds(world, chain)) {
      start = task_inverse_kinematics(world, spec.task_rows, target, seed);
      if (start.converged) break;
    }
    if (!start.converged)
      fail(stats.name, ": the mean's start (t = 0 s) is not reachable: inverse kinematics ends ", start.error_m,
           " m away");
    spec.q0_rad = start.q_rad;
    std::vector<double> q = start.q_rad;
    for (std::size_t k = 1; k < n; ++k) {
      target_at(k);
      const TaskInverseKinematics ik = task_inverse_kinematics(world, spec.task_rows, target, q);
      if (!ik.converged)
        fail(stats.name, ": the mean path is not reachable at t = ", stats.times_s[k], " s: inverse kinematics ends ",
             ik.error_m, " m away");
      q = ik.q_rad;
    }
  }
  spec.qd0_radps.assign(static_cast<std::size_t>(nq), 0.0);
  validate(spec);
  return spec;
}

}  // namespace gpmpc::core
