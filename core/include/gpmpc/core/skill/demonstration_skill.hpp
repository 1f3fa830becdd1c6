// A skill of any arm learned from demonstrations of any dimension, in
// joint space or in task space (docs/demonstrations.md describes the files
// and the settings).
//
// Joint space: one demonstrated coordinate per joint of the world's arm
// (planar2, wam4 or an arm file), in rad or deg (joint_scale_rad_per_unit).
// One output per joint (q1, q2, …; wrap_angle on continuous joints): the
// targets the per-sample mean, the noise variance the demonstrations'
// variance floored at the output's noise floor; the start at rest on the
// mean's first sample.
//
// Task space: the arm's task rows, the tool point's world y, z on the
// planar arm (task_rows {1, 2}) and x, y, z on every other arm.
//   2-D demonstrations are put on a plane:
//     world = plane_origin + scale · (x · plane_axis_x + y · plane_axis_y),
//   the axes unit and orthogonal (else refused); on the planar arm the plane
//   is its own y-z plane (axes and origin with no x component).
//   3-D demonstrations: world = origin + scale · p (not on the planar arm).
// The noise variance of world row r is
//     Σ_c (scale · axis_c[r])² · var_c   (+ normal[r]² · normal_std² for 2-D
//                                          demonstrations on a 3-row arm),
// floored at the output's floor²: for LASA's axis-aligned plane the rule
// of lasa_skills.hpp. The start is the inverse kinematics (damped least
// squares on the true arm, task_inverse_kinematics) of the mean's first
// point, and every mean-path sample must be reachable: the first that is
// not is refused, with its time.
//
// What it sets besides: σf 1 rad (joint) or 0.2 m (task), l = 0.2 s, prior
// mean the output's mean target, held at the last value
// (GpExtrapolation::kHoldLast); N the shortest built controller shape for
// (joints, outputs), Δt = 0.01 s; R_τ = 1e-3 per joint; torque limits the
// arm's actuator limits (an arm file joint without an effort limit is
// refused), joint limits the arm's; null-space damping
// kLasaJointVelocityDamping when there are more joints than outputs; the
// duration the demonstrations' common duration plus
// kDemonstrationSettleS. A configuration overrides any of it like any
// base's.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "gpmpc/core/model/arm_types.hpp"
#include "gpmpc/core/skill/demonstration_statistics.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"

namespace gpmpc::core {

enum class DemonstrationSpace { kJoint, kTask };

const char* to_string(DemonstrationSpace space) noexcept;

inline constexpr double kDemonstrationJointNoiseFloorRad = 1e-3;  // joint space's default floor (std)
inline constexpr double kDemonstrationTaskNoiseFloorM = 1e-3;     // task space's default floor (std), 1 mm
inline constexpr double kDemonstrationNormalStdM = 1e-3;          // 2-D on a 3-row arm: the normal's std
inline constexpr double kDemonstrationJointSignalStdRad = 1.0;    // σf, joint space
inline constexpr double kDemonstrationTaskSignalStdM = 0.2;       // σf, task space
inline constexpr double kDemonstrationLengthScaleS = 0.2;         // l
inline constexpr double kDemonstrationTorqueWeight = 1e-3;        // R_τ, 1/(N·m)²
inline constexpr double kDemonstrationSettleS = 1.0;              // held at the goal after the demos' end

struct DemonstrationSkillSettings {
  DemonstrationSpace space = DemonstrationSpace::kJoint;
  double joint_scale_rad_per_unit = 1.0;  // joint space: 1 (rad) or π/180 (deg)
  double task_scale_m_per_unit = 1.0;     // task space: 1 (m), 1e-3 (mm) or any positive number
  // One floor (a std: rad or m) per output; empty: the space's default for
  // every output.
  std::vector<double> noise_floor_std;
  // Task space, 2-D demonstrations: the plane. Defaults: the planar arm's
  // y-z plane through its base, else the horizontal x-y plane through the
  // base (default_plane()).
  Vector3 plane_origin_m = Vector3::Zero();
  Vector3 plane_axis_x = Vector3::UnitX();
  Vector3 plane_axis_y = Vector3::UnitY();
  double normal_std_m = kDemonstrationNormalStdM;
  // Task space, 3-D demonstrations: where the demonstrations' origin lies.
  Vector3 origin_m = Vector3::Zero();
};

// Settings with the default plane of the world's arm: on the planar arm
// axis_x = world y, axis_y = world z; on the others world x and y.
DemonstrationSkillSettings default_demonstration_settings(const World& world, DemonstrationSpace space);

// The world rows a task-space skill of the world's arm tracks: {1, 2} on
// the planar arm, {0, 1, 2} on the others.
std::vector<int> demonstration_task_rows(const World& world);

// The noise floors in force, one per output (the settings', or the default).
std::vector<double> demonstration_noise_floors(const World& world, const DemonstrationSkillSettings& settings);

// The world point (3 rows) of a task-space demonstration sample p (2 or 3
// coordinates, demonstration units); throws SetupError for another count.
Vector3 demonstration_world_point(const DemonstrationSkillSettings& settings, const std::vector<double>& p);

// Damped least-squares inverse kinematics of the tool point's rows on the
// true arm, from a seed, with a pull toward the seed in the null space of
// a redundant arm and every joint kept within its limits.
struct TaskInverseKinematics {
  std::vector<double> q_rad;
  double error_m = 0.0;  // |target − tool rows| at q
  bool converged = false;
};
TaskInverseKinematics task_inverse_kinematics(const World& world, const std::vector<int>& rows,
                                              const Eigen::VectorXd& target_m, const std::vector<double>& seed_rad);

// The skill; throws SetupError naming the first problem (see the header
// comment: coordinate counts, 3-D on the planar arm, plane axes, floors,
// an unreachable mean path, an arm joint without an effort limit).
SkillSpec demonstration_skill(const World& world, const DemonstrationStatistics& stats,
                              const DemonstrationSkillSettings& settings);

}  // namespace gpmpc::core
