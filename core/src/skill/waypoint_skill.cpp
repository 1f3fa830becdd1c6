#include "gpmpc/core/skill/waypoint_skill.hpp"

#include <cmath>
#include <string>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"

namespace gpmpc::core {
namespace {

[[noreturn]] void fail_waypoints(const std::string& problem) { throw_setup_error("waypoints", problem); }

void check(const World& world, const JointWaypoints& w) {
  const std::size_t nq = static_cast<std::size_t>(joint_count(world));
  const std::size_t n = w.times_s.size();
  if (n == 0) fail_waypoints("no waypoints");
  if (w.q_rad.size() != n)
    fail_waypoints(std::to_string(n) + " times but " + std::to_string(w.q_rad.size()) + " poses");
  if (w.noise_std_rad.size() != n)
    fail_waypoints(std::to_string(n) + " times but " + std::to_string(w.noise_std_rad.size()) + " noise stds");
  for (std::size_t k = 0; k < n; ++k) {
    const std::string which = "waypoint " + std::to_string(k);
    if (!std::isfinite(w.times_s[k]) || w.times_s[k] < 0.0) fail_waypoints(which + ": time must be finite and >= 0");
    if (k > 0 && !(w.times_s[k] > w.times_s[k - 1])) fail_waypoints(which + ": times must increase strictly");
    if (w.q_rad[k].size() != nq)
      fail_waypoints(which + ": " + std::to_string(w.q_rad[k].size()) + " joint angles, the arm has " +
                     std::to_string(nq) + " joints");
    for (double q : w.q_rad[k])
      if (!std::isfinite(q)) fail_waypoints(which + ": joint angles must be finite");
    if (!(w.noise_std_rad[k] > 0.0) || !std::isfinite(w.noise_std_rad[k]))
      fail_waypoints(which + ": the noise std must be finite and > 0");
  }
  if (!(w.sample_period_s > 0.0) || !std::isfinite(w.sample_period_s))
    fail_waypoints("the sample period must be finite and > 0");
}

// The segment of t and the blend s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ along it; the
// blend of the noise std is linear.
struct Segment {
  std::size_t from = 0;
  double blend = 0.0;
  double fraction = 0.0;
};

Segment segment_at(const JointWaypoints& w, double t_s) {
  const std::vector<double>& t = w.times_s;
  if (t_s <= t.front()) return {0, 0.0, 0.0};
  if (t_s >= t.back()) return {t.size() - 1, 0.0, 0.0};
  std::size_t k = 0;
  while (t_s >= t[k + 1]) ++k;
  const double tau = (t_s - t[k]) / (t[k + 1] - t[k]);
  return {k, tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau), tau};
}

}  // namespace

std::vector<double> waypoint_path(const JointWaypoints& w, double t_s) {
  const Segment s = segment_at(w, t_s);
  std::vector<double> q = w.q_rad[s.from];
  if (s.from + 1 < w.q_rad.size())
    for (std::size_t j = 0; j < q.size(); ++j) q[j] += s.blend * (w.q_rad[s.from + 1][j] - q[j]);
  return q;
}

SkillSpec joint_waypoint_skill(const World& world, const JointWaypoints& waypoints) {
  validate(world);
  check(world, waypoints);
  const std::size_t nq = static_cast<std::size_t>(joint_count(world));
  SkillSpec spec;
  spec.name = "joint-waypoints";
  spec.model = controller_arm_model(world);
  spec.space = TrackingSpace::kJoint;
  // N = 20 where that shape is built, else the shortest built one for this
  // arm (validate() names the built shapes when there is none).
  const int joints = static_cast<int>(nq);
  spec.horizon = 20;
  if (!controller_shape_built(joints, spec.horizon, joints)) {
    int shortest = 0;
    for (const ControllerShape& shape : built_controller_shapes())
      if (shape.joints == joints && shape.outputs == joints && (shortest == 0 || shape.horizon < shortest))
        shortest = shape.horizon;
    if (shortest != 0) spec.horizon = shortest;
  }
  spec.period_s = 0.01;
  spec.duration_s = waypoints.times_s.back() + kWaypointHoldAfterLastS;

  const JointChain chain = true_arm_chain(world);
  for (std::size_t j = 0; j < nq; ++j) {
    OutputSpec o;
    o.name = "q" + std::to_string(j + 1);
    double mean = 0.0;
    for (const auto& pose : waypoints.q_rad) mean += pose[j];
    o.gp.sigma_f = 1.0;
    o.gp.length_scale_s = 0.2;
    o.gp.prior_mean = mean / static_cast<double>(waypoints.q_rad.size());
    o.gp.extrapolation = GpExtrapolation::kHoldLast;
    o.wrap_angle = chain.joints[j].continuous;
    spec.outputs.push_back(o);
  }
  const int samples = static_cast<int>(std::floor(spec.duration_s / waypoints.sample_period_s + 1e-9));
  for (int i = 0; i <= samples; ++i) {
    const double t = i * waypoints.sample_period_s;
    const std::vector<double> q = waypoint_path(waypoints, t);
    const Segment s = segment_at(waypoints, t);
    double std_rad = waypoints.noise_std_rad[s.from];
    if (s.from + 1 < waypoints.noise_std_rad.size())
      std_rad += s.fraction * (waypoints.noise_std_rad[s.from + 1] - std_rad);
    for (std::size_t j = 0; j < nq; ++j) {
      GpTrainingData& d = spec.outputs[j].training;
      d.times_s.push_back(t);
      d.targets.push_back(q[j]);
      d.noise_variances.push_back(std_rad * std_rad);
    }
  }

  set_limits_from_arm(chain, "waypoints", spec);
  spec.torque_weight.assign(nq, 1e-3);
  spec.q0_rad = waypoints.q_rad.front();
  spec.qd0_radps.assign(nq, 0.0);
  validate(spec);
  return spec;
}

}  // namespace gpmpc::core
