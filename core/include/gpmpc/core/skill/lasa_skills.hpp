// The LASA handwriting motions as task-space skills of the 4-dof WAM
// (Joukov & Kulić, section IV.B: GShape, Angle, Trapezoid, PShape; any of
// the dataset's 30 shapes works the same way).
//
// Mapping into the workspace (lasa_wam_mapping()). The dataset's
// coordinates are nominally mm; every shape spans about 50 units along its
// main axis, all end at (0, 0), and all 30 together lie within
// x ∈ [−50, 48.4], y ∈ [−44.8, 49.8]. One mapping serves every shape:
//   world = origin + scale · (x · e_x + y · e_y),
//   scale  = 0.004 m per dataset unit (a 50-unit shape is 0.20 m across),
//   plane  = the horizontal plane z = 0 m through the shoulder (frame 0 at
//            the shoulder, z up: writing on a table at shoulder height),
//            dataset x along world x (forward), dataset y along world y,
//   origin = (0.55, 0, 0) m, where every shape's goal lands.
// The union of the shapes then spans x ∈ [0.35, 0.75] m, y ∈ [−0.18, 0.20]
// m: 0.35–0.78 m from the shoulder against the arm's 0.90 m reach.
// lasa_reachability() checks every demonstrated point with the true model:
// inverse kinematics converges, every joint keeps a margin to its limit, and
// the Jacobian keeps a margin to singularity.
//
// The GPs (one per world axis x, y, z; 50 Hz training from the statistics):
//   x, y  targets: the demonstrations' mean, mapped; noise variance: the
//         demonstrations' variance at that sample, scaled to m², floored at
//         kLasaNoiseFloorStdM² (the demos all end exactly at (0, 0), where
//         the variance is 0 and the GP and its cost would be ill-posed);
//   z     (the plane's normal) target 0 with noise std mapping.normal_std_m,
//         kLasaNormalStdM by default: the paper's "variance of 10⁻³" read
//         as a standard deviation (1 mm), as its planar noise values are;
//         read as 10⁻³ m² (3.2 cm) it lets the tool sag along the normal
//         under the model's gravity error;
//   σf = kLasaSignalStdM, l = kLasaLengthScaleS (the paper's "10 samples"
//   at 50 Hz), prior mean the axis' mean target, held at the goal after
//   the end (GpExtrapolation::kHoldLast).
//
// Controller: N = 45, Δt = 0.01 s, 10 % uniform model error; joint limits
// of wam4.md (Barrett manual Table 6); torque limits the "continuous, from
// motor spec" column of wam4.md (62.6, 84.2, 50.1, 26.8) N·m, the tightest
// set derived from the hardware (the J2/J3 differential's joint limit is
// not modelled, the box is); null-space damping kLasaJointVelocityDamping
// (3 task coordinates on 4 joints: without it the arm drifts along its null
// space and, with zero torque cost, the QP's Hessian is singular). At 0.01
// the torque cost, whose V is frozen over the horizon, still lets the arm
// fall along the null space (GShape: J3 rolls 1.4 rad and the mean torque
// rises from 2.7 to 3.5 N·m); 0.1 holds the posture.
// The skill lasts the demos' common duration plus kLasaSettleS at the goal.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/skill/demonstration_statistics.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"

namespace gpmpc::core {

inline constexpr double kLasaNoiseFloorStdM = 1e-3;  // 1 mm
inline constexpr double kLasaNormalStdM = 1e-3;      // z: 1 mm
inline constexpr double kLasaSignalStdM = 0.2;       // σf
inline constexpr double kLasaLengthScaleS = 0.2;     // l
inline constexpr double kLasaTorqueWeight = 0.005;   // R_τ, 1/(N·m)²
inline constexpr double kLasaVelocityWeightRaised = 10.0;
inline constexpr double kLasaVelocityWeightOutsideLimits = 100.0;
inline constexpr double kLasaJointVelocityDamping = 0.1;  // 1/(rad/s)²
inline constexpr double kLasaSettleS = 1.0;
inline constexpr double kLasaConstraintDepth = 0.15;  // fraction of the shape's extent cut off

struct LasaWorkspaceMapping {
  double scale_m_per_unit = 0.004;
  Vector3 origin_m{0.55, 0.0, 0.0};       // the goal (0, 0)
  Vector3 axis_x{1.0, 0.0, 0.0};          // world direction of dataset x
  Vector3 axis_y{0.0, 1.0, 0.0};          // world direction of dataset y
  double normal_std_m = kLasaNormalStdM;  // the normal axis' prescribed noise std
  Vector3 to_world(double x, double y) const noexcept {
    return origin_m + scale_m_per_unit * (x * axis_x + y * axis_y);
  }
  Vector3 normal() const noexcept { return axis_x.cross(axis_y); }
};

LasaWorkspaceMapping lasa_wam_mapping() noexcept;

// The paper's Table I settings and its constrained run (Fig. 5).
enum class LasaRun {
  kZeroTorqueCost,        // R_τ = 0
  kTorqueCost,            // R_τ = 0.005
  kTorqueCostVelocity10,  // R_τ = 0.005, velocity weight ×10
  kConstrainedDefault,    // R_τ = 0.005, a task-space limit cutting the shape (Fig. 5's red line)
  kConstrained,           // the same with the velocity cost ×100 near the limit (Fig. 5's green line)
};
inline constexpr LasaRun kAllLasaRuns[] = {LasaRun::kZeroTorqueCost, LasaRun::kTorqueCost,
                                           LasaRun::kTorqueCostVelocity10, LasaRun::kConstrainedDefault,
                                           LasaRun::kConstrained};

const char* to_string(LasaRun run) noexcept;

struct LasaSetting {
  LasaRun run = LasaRun::kTorqueCost;
  bool disturbance_observer = true;                           // offset-free option; off = the paper's method
  double joint_velocity_damping = kLasaJointVelocityDamping;  // null-space damping, 1/(rad/s)²
};

// The constrained run's limit: one world axis (0 x, 1 y) bounded on one
// side, kLasaConstraintDepth of the mean path's extent inside its extreme.
// Chosen among the four sides as the one that cuts the most of the mean
// path while leaving the start and the goal at least 5 % of the extent
// inside; none when no side qualifies.
struct LasaTaskLimit {
  bool present = false;
  int axis = 0;
  bool upper = true;  // y_axis ≤ value_m when true, ≥ when false
  double value_m = 0.0;
  double cut_fraction = 0.0;  // share of mean-path samples outside
};
LasaTaskLimit lasa_task_limit(const DemonstrationStatistics& stats, const LasaWorkspaceMapping& mapping);

// The world of the LASA runs: paper_world(ArmKind::kWam4).
World lasa_wam_world();

// Builds the skill for the world's WAM (its start by IK on the true arm).
// Throws SetupError when the statistics are not 2-D, the world's arm is
// not the WAM or the start is not reachable.
SkillSpec lasa_wam_skill(const DemonstrationStatistics& stats, const LasaSetting& setting,
                         const LasaWorkspaceMapping& mapping = lasa_wam_mapping(),
                         const World& world = lasa_wam_world());

// The exemplar mean (3-D world, z = plane) at skill time t, m, held at the
// ends; and the exemplar std per axis there (floored like the GP noise).
Vector3 lasa_exemplar_mean(const DemonstrationStatistics& stats, const LasaWorkspaceMapping& mapping, double t_s);
Vector3 lasa_exemplar_std(const DemonstrationStatistics& stats, const LasaWorkspaceMapping& mapping, double t_s);

// Damped least-squares inverse kinematics of the WAM's tool point, with a
// null-space pull toward the seed (which picks the redundant joint).
struct InverseKinematics {
  JointVector<4> q = JointVector<4>::Zero();
  double error_m = 0.0;
  bool converged = false;
};
InverseKinematics wam_inverse_kinematics(const SerialArm<4>& arm, const Vector3& target_m, const JointVector<4>& seed);

// A comfortable posture over the writing plane: the IK seed of a start.
JointVector<4> lasa_wam_seed() noexcept;

struct Reachability {
  bool reachable = true;
  double max_ik_error_m = 0.0;
  double min_joint_margin_rad = 1e9;  // to the nearer limit
  double min_singular_value = 1e9;    // of the 3×4 position Jacobian, m/rad
  double max_distance_from_shoulder_m = 0.0;
  std::string reason;  // the first failure, empty when reachable
};
inline constexpr double kLasaJointMarginRad = 0.1;
inline constexpr double kLasaSingularMargin = 0.05;  // m/rad

// Every sample of every aligned demo, mapped, followed by IK with the true
// model (each from the previous solution).
Reachability lasa_reachability(const DemonstrationStatistics& stats, const LasaWorkspaceMapping& mapping);

// wam4.md limits.
JointVector<4> wam4_joint_min_rad() noexcept;
JointVector<4> wam4_joint_max_rad() noexcept;
JointVector<4> wam4_continuous_torque_limit_nm() noexcept;

}  // namespace gpmpc::core
