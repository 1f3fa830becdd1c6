#include "gpmpc/core/skill/lasa_skills.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Dense>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {
namespace {

template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  throw_setup_error("lasa skill", parts...);
}

void require_planar(const DemonstrationStatistics& stats) {
  if (stats.coordinates() != 2)
    fail(stats.name, ": needs 2-D demonstrations, got ", stats.coordinates(), " coordinates");
  if (stats.times_s.size() < 2) fail(stats.name, ": fewer than two samples");
}

double sample_at(const std::vector<double>& times, const std::vector<double>& values, double t_s) {
  if (t_s <= times.front()) return values.front();
  if (t_s >= times.back()) return values.back();
  const std::size_t hi = static_cast<std::size_t>(std::upper_bound(times.begin(), times.end(), t_s) - times.begin());
  const double w = (t_s - times[hi - 1]) / (times[hi] - times[hi - 1]);
  return (1.0 - w) * values[hi - 1] + w * values[hi];
}

Vector3 mean_point(const DemonstrationStatistics& s, const LasaWorkspaceMapping& m, std::size_t k) {
  return m.to_world(s.mean[0][k], s.mean[1][k]);
}

// Per-axis exemplar variance in m² at sample k, x y z (world), floored.
Vector3 world_variance(const DemonstrationStatistics& s, const LasaWorkspaceMapping& m, std::size_t k) {
  const double scale2 = m.scale_m_per_unit * m.scale_m_per_unit;
  const double floor2 = kLasaNoiseFloorStdM * kLasaNoiseFloorStdM;
  // Variances of independent dataset coordinates along the two plane axes,
  // plus the normal's.
  Vector3 v = scale2 * (s.variance[0][k] * m.axis_x.cwiseAbs2() + s.variance[1][k] * m.axis_y.cwiseAbs2()) +
              m.normal_std_m * m.normal_std_m * m.normal().cwiseAbs2();
  return v.cwiseMax(floor2);
}

}  // namespace

LasaWorkspaceMapping lasa_wam_mapping() noexcept { return LasaWorkspaceMapping{}; }

const char* to_string(LasaRun run) noexcept {
  switch (run) {
    case LasaRun::kZeroTorqueCost: return "zero-torque-cost";
    case LasaRun::kTorqueCost: return "torque-cost";
    case LasaRun::kTorqueCostVelocity10: return "torque-cost-vel10";
    case LasaRun::kConstrainedDefault: return "constrained-default";
    case LasaRun::kConstrained: return "constrained-vel100";
  }
  return "unknown";
}

JointVector<4> wam4_joint_min_rad() noexcept { return JointVector<4>(-2.6, -2.0, -2.8, -0.9); }
JointVector<4> wam4_joint_max_rad() noexcept { return JointVector<4>(2.6, 2.0, 2.8, 3.1); }
JointVector<4> wam4_continuous_torque_limit_nm() noexcept { return JointVector<4>(62.6, 84.2, 50.1, 26.8); }

JointVector<4> lasa_wam_seed() noexcept { return JointVector<4>(0.0, 1.0, 0.0, 1.85); }

InverseKinematics wam_inverse_kinematics(const SerialArm<4>& arm, const Vector3& target_m, const JointVector<4>& seed) {
  constexpr int kIterations = 300;
  constexpr double kDamping = 0.02;     // λ, m: bounds the step near singularities
  constexpr double kNullGain = 0.1;     // pull toward the seed in the null space
  constexpr double kTolerance = 1e-10;  // m
  InverseKinematics r;
  r.q = seed;
  for (int it = 0; it < kIterations; ++it) {
    const Vector3 e = target_m - arm.tool_position(r.q);
    // The damped inverse leaks a little of the null-space pull into the
    // task; the last third refines without the pull, so it converges.
    const bool refine = it >= 2 * kIterations / 3;
    if (refine && e.norm() < kTolerance) break;
    const Eigen::Matrix<double, 3, 4> J = arm.tool_jacobian(r.q);
    const Matrix3 JJt = J * J.transpose() + kDamping * kDamping * Matrix3::Identity();
    const Eigen::Matrix<double, 4, 3> J_pinv = J.transpose() * JJt.inverse();
    r.q += J_pinv * e;
    if (!refine) r.q += kNullGain * (Eigen::Matrix4d::Identity() - J_pinv * J) * (seed - r.q);
  }
  r.error_m = (target_m - arm.tool_position(r.q)).norm();
  r.converged = r.error_m < 1e-7;
  return r;
}

LasaTaskLimit lasa_task_limit(const DemonstrationStatistics& stats, const LasaWorkspaceMapping& mapping) {
  require_planar(stats);
  const std::size_t n = stats.times_s.size();
  LasaTaskLimit best;
  for (int axis = 0; axis < 2; ++axis) {
    double lo = 1e300, hi = -1e300;
    for (std::size_t k = 0; k < n; ++k) {
      const double v = mean_point(stats, mapping, k)(axis);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    const double extent = hi - lo;
    if (!(extent > 0.0)) continue;
    const double start = mean_point(stats, mapping, 0)(axis), goal = mean_point(stats, mapping, n - 1)(axis);
    for (bool upper : {true, false}) {
      const double limit = upper ? hi - kLasaConstraintDepth * extent : lo + kLasaConstraintDepth * extent;
      const double margin = 0.05 * extent;
      const auto inside_by = [&](double v) { return upper ? limit - v : v - limit; };
      if (inside_by(start) < margin || inside_by(goal) < margin) continue;
      int outside = 0;
      for (std::size_t k = 0; k < n; ++k)
        if (inside_by(mean_point(stats, mapping, k)(axis)) < 0.0) ++outside;
      const double fraction = static_cast<double>(outside) / static_cast<double>(n);
      if (fraction > best.cut_fraction) {
        best.present = true;
        best.axis = axis;
        best.upper = upper;
        best.value_m = limit;
        best.cut_fraction = fraction;
      }
    }
  }
  return best;
}

Vector3 lasa_exemplar_mean(const DemonstrationStatistics& stats, const LasaWorkspaceMapping& mapping, double t_s) {
  require_planar(stats);
  return mapping.to_world(sample_at(stats.times_s, stats.mean[0], t_s), sample_at(stats.times_s, stats.mean[1], t_s));
}

Vector3 lasa_exemplar_std(const DemonstrationStatistics& stats, const LasaWorkspaceMapping& mapping, double t_s) {
  require_planar(stats);
  // Variance interpolated between the samples around t, then floored.
  const std::size_t n = stats.times_s.size();
  const double clamped = std::clamp(t_s, stats.times_s.front(), stats.times_s.back());
  std::size_t hi = static_cast<std::size_t>(std::upper_bound(stats.times_s.begin(), stats.times_s.end(), clamped) -
                                            stats.times_s.begin());
  hi = std::clamp<std::size_t>(hi, 1, n - 1);
  const double w =
      std::clamp((clamped - stats.times_s[hi - 1]) / (stats.times_s[hi] - stats.times_s[hi - 1]), 0.0, 1.0);
  const Vector3 v = (1.0 - w) * world_variance(stats, mapping, hi - 1) + w * world_variance(stats, mapping, hi);
  return v.cwiseSqrt();
}

Reachability lasa_reachability(const DemonstrationStatistics& stats, const LasaWorkspaceMapping& mapping) {
  require_planar(stats);
  const SerialArm<4> arm(wam4_parameters());
  const JointVector<4> qmin = wam4_joint_min_rad(), qmax = wam4_joint_max_rad();
  Reachability r;
  const auto note = [&](const std::string& what) {
    if (r.reachable) r.reason = what;
    r.reachable = false;
  };
  std::vector<std::vector<std::vector<double>>> paths = stats.aligned_demos;
  paths.push_back(stats.mean);
  for (std::size_t d = 0; d < paths.size(); ++d) {
    JointVector<4> q = lasa_wam_seed();
    for (std::size_t k = 0; k < paths[d][0].size(); ++k) {
      const Vector3 p = mapping.to_world(paths[d][0][k], paths[d][1][k]);
      const InverseKinematics ik = wam_inverse_kinematics(arm, p, q);
      q = ik.q;
      // The sample's name, built only when something is wrong with it.
      const auto where = [&] {
        return (d + 1 == paths.size() ? std::string("mean") : "demo " + std::to_string(d)) + " sample " +
               std::to_string(k);
      };
      r.max_ik_error_m = std::max(r.max_ik_error_m, ik.error_m);
      r.max_distance_from_shoulder_m = std::max(r.max_distance_from_shoulder_m, p.norm());
      if (!ik.converged) note(where() + ": inverse kinematics did not converge");
      const double margin = std::min((q - qmin).minCoeff(), (qmax - q).minCoeff());
      r.min_joint_margin_rad = std::min(r.min_joint_margin_rad, margin);
      if (margin < kLasaJointMarginRad) note(where() + ": a joint is within the margin of its limit");
      // Smallest singular value of J: the root of the smallest eigenvalue of J Jᵀ.
      const Eigen::Matrix<double, 3, 4> J = arm.tool_jacobian(q);
      const Eigen::SelfAdjointEigenSolver<Matrix3> eig(J * J.transpose(), Eigen::EigenvaluesOnly);
      const double smin = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
      r.min_singular_value = std::min(r.min_singular_value, smin);
      if (smin < kLasaSingularMargin) note(where() + ": near a singularity");
    }
  }
  return r;
}

World lasa_wam_world() { return paper_world(ArmKind::kWam4); }

SkillSpec lasa_wam_skill(const DemonstrationStatistics& stats, const LasaSetting& setting,
                         const LasaWorkspaceMapping& mapping, const World& world) {
  require_planar(stats);
  if (world.arm != ArmKind::kWam4) fail("the world's arm is ", to_string(world.arm), ", not wam4");
  SkillSpec s;
  s.name = "lasa-" + stats.name + "-" + to_string(setting.run) + (setting.disturbance_observer ? "" : "-no-observer");
  s.model = controller_arm_model(world);
  s.space = TrackingSpace::kTask;
  s.task_rows = {0, 1, 2};
  s.horizon = 45;
  s.period_s = 0.01;
  s.duration_s = stats.duration_s + kLasaSettleS;
  s.covariance = HorizonCovariance::kFull;

  const std::size_t n = stats.times_s.size();
  const char* names[3] = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    OutputSpec o;
    o.name = names[axis];
    o.training.times_s = stats.times_s;
    double sum = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      const double target = mean_point(stats, mapping, k)(axis);
      o.training.targets.push_back(target);
      o.training.noise_variances.push_back(world_variance(stats, mapping, k)(axis));
      sum += target;
    }
    o.gp.sigma_f = kLasaSignalStdM;
    o.gp.length_scale_s = kLasaLengthScaleS;
    o.gp.prior_mean = sum / static_cast<double>(n);
    o.gp.extrapolation = GpExtrapolation::kHoldLast;
    s.outputs.push_back(std::move(o));
  }

  s.position_weight = 1.0;
  s.velocity_weight = setting.run == LasaRun::kTorqueCostVelocity10 ? kLasaVelocityWeightRaised : 1.0;
  const double torque_weight = setting.run == LasaRun::kZeroTorqueCost ? 0.0 : kLasaTorqueWeight;
  s.torque_weight.assign(4, torque_weight);
  s.joint_velocity_damping = setting.joint_velocity_damping;
  const JointVector<4> tau = wam4_continuous_torque_limit_nm(), qmin = wam4_joint_min_rad(),
                       qmax = wam4_joint_max_rad();
  for (int j = 0; j < 4; ++j) {
    s.torque_min_nm.push_back(-tau(j));
    s.torque_max_nm.push_back(tau(j));
    s.joint_min_rad.push_back(qmin(j));
    s.joint_max_rad.push_back(qmax(j));
  }
  if (setting.run == LasaRun::kConstrained || setting.run == LasaRun::kConstrainedDefault) {
    const LasaTaskLimit limit = lasa_task_limit(stats, mapping);
    if (limit.present) {
      OutputSpec& o = s.outputs[static_cast<std::size_t>(limit.axis)];
      (limit.upper ? o.max : o.min) = limit.value_m;
    }
    if (setting.run == LasaRun::kConstrained) s.velocity_weight_outside_limits = kLasaVelocityWeightOutsideLimits;
  }
  s.disturbance_observer = setting.disturbance_observer;

  // At rest at the IK solution of the demos' mean start point.
  const SerialArm<4> truth(wam4_parameters(world.wam4));
  const InverseKinematics ik = wam_inverse_kinematics(truth, mean_point(stats, mapping, 0), lasa_wam_seed());
  if (!ik.converged) fail(stats.name, ": the mean start point is not reachable (IK error ", ik.error_m, " m)");
  s.q0_rad.assign(ik.q.data(), ik.q.data() + 4);
  s.qd0_radps.assign(4, 0.0);
  return s;
}

}  // namespace gpmpc::core
