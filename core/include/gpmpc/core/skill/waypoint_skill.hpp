// A joint-space skill of any arm, written as waypoints: the arm passes
// through each joint pose at its time, with a minimum-jerk blend between
// consecutive waypoints (zero velocity and acceleration at each), holds the
// first before its time and the last after it. The GPs are trained on that
// path sampled every sample_period_s, with a noise std interpolated
// linearly between the waypoints' own: a small std where the arm must pass
// closely, a large one where it is free to save torque.
//
// What it sets: one output per joint (q1, q2, …; wrap_angle on continuous
// joints), GP sigma_f 1 rad around the waypoints' mean, l = 0.2 s (the
// paper's), holding the last value; N = 20 at 100 Hz (or the shortest
// built horizon for the arm when N = 20 is not built); R_τ = 1e-3; torque
// limits the arm's actuator limits, joint limits its position limits;
// start at rest on the first waypoint; duration the last waypoint's time
// plus 1 s. A configuration overrides any of it like any base's.
#pragma once

#include <vector>

#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"

namespace gpmpc::core {

struct JointWaypoints {
  std::vector<double> times_s;             // strictly increasing, >= 0
  std::vector<std::vector<double>> q_rad;  // one pose per waypoint, one entry per joint
  std::vector<double> noise_std_rad;       // one per waypoint (> 0)
  double sample_period_s = 0.02;           // the training samples' spacing (50 Hz, the paper's)
};

inline constexpr double kWaypointHoldAfterLastS = 1.0;

// The blended path at time t, one entry per joint.
std::vector<double> waypoint_path(const JointWaypoints& waypoints, double t_s);

// The skill; throws SetupError naming the first problem (sizes that
// disagree with the world's arm, times not increasing, a non-positive or
// non-finite std or sample period, an arm whose actuators have no finite
// torque limit: the skill's torque limits start from them).
SkillSpec joint_waypoint_skill(const World& world, const JointWaypoints& waypoints);

}  // namespace gpmpc::core
