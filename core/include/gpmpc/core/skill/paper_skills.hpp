// The paper's planar-arm experiments (Joukov & Kulić, section IV.A) as
// skills, and the reference path they imitate.
//
// Reference path: the paper's eq. (26), one sum of sinusoids for both
// planar experiments (τ in s; rad in joint space, m in task space):
//   q1(τ) = 0.5 sin 2τ + 0.2 sin τ   + 0.05 sin 10τ  + 1
//   q2(τ) = 0.2 sin 3τ + 0.1 sin 1.5τ + 0.035 sin 7τ + 1
// over 6 s. Both start at 1 with velocities (1.7, 0.995); q1 ∈ [0.25, 1.75],
// q2 ∈ [0.665, 1.335] at most. As a task path (y = q1, z = q2, metres) it
// lies 1.0–2.1 m from the origin, beyond the 1 m arm's reach: planar-task
// places it (PlanarTaskPlacement).
//
// Angles follow shared/reference/planar2.md: q1 from +y toward +z, q2
// relative to link 1; the task space is the tip's (y, z) in metres.
#pragma once

#include <array>

#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"

namespace gpmpc::core {

inline constexpr double kPlanarReferenceDuration = 6.0;  // s

// Eq. (26): (q1, q2)(τ) for τ in [0, 6] s, held at its end values outside.
std::array<double, 2> planar_reference(double tau_s) noexcept;

// The world of both planar experiments: paper_world(ArmKind::kPlanar2).
World planar_paper_world();

// planar-joint (IV.A.1): a 2 s static region holding eq. (26)'s start
// value (1, 1) rad, then eq. (26) of (t − 2), 8 s in all. GP trained at 50 Hz, sigma_f = 30,
// l = 0.2 s, noise std 1e3 on [0, 2) s, 0.75 on [2, 4) s, 0.05 after;
// N = 20; R_τ = 1e-3; |τ| ≤ 40 N·m; both joints continuous (angle errors
// wrapped to (−π, π]); start at rest on the reference's start value. The
// controller models the world's arm (controller_arm_model); throws
// SetupError unless the world's arm is the planar one.
SkillSpec planar_joint_skill(const World& world = planar_paper_world());

// The joint reference of planar-joint at skill time t (with the static
// region), rad.
std::array<double, 2> planar_joint_reference(double t_s) noexcept;

// Where planar-task puts the printed path relative to the arm's base: the
// path and its y/z limits are scaled by `scale` about the base, which sits
// at (base_y_m, base_z_m) in the printed coordinates. The default, ½ about
// a base at the origin, gives y ≤ 0.8 m, z ≥ 0.4 m (printed 1.6 and 0.8).
struct PlanarTaskPlacement {
  double scale = 0.5;
  double base_y_m = 0.0;
  double base_z_m = 0.0;
  // A printed point (y, z) in the arm's frame.
  std::array<double, 2> to_arm(double y, double z) const noexcept {
    return {scale * (y - base_y_m), scale * (z - base_z_m)};
  }
};
inline constexpr double kPlanarTaskScale = 0.5;  // the default placement's

// planar-task (IV.A.2): eq. (26) as a tip path (y, z) in metres, placed by
// `placement`, with the printed limits y ≤ 1.6 m, z ≥ 0.8 m placed with it,
// q2 ≤ 2 rad, |τ| ≤ 40 N·m; GP noise std 0.05 scaled too (0.025 m at ½);
// N = 20; R_τ = 1e-3. velocity_weight multiplies the GP velocity cost for
// the whole run (1 for planar-task, 100 for planar-task-vel100: the
// paper's global ×100). The start is at rest on the path's start point,
// on the elbow branch with q2 > 0 (the sign of the joint-space reference),
// so that the q2 ≤ 2 rad limit can bind.
SkillSpec planar_task_skill(double velocity_weight, const PlanarTaskPlacement& placement = {},
                            const World& world = planar_paper_world());

// The tip path (y, z) of planar-task at skill time t, m: placed by
// `placement`, or by the default placement.
std::array<double, 2> placed_task_reference(double t_s, const PlanarTaskPlacement& placement) noexcept;
std::array<double, 2> planar_task_reference(double t_s) noexcept;

// Inverse kinematics of the planar arm's tip on the elbow branch with
// q2 ≥ 0 (the target clamped into the annulus of reach).
std::array<double, 2> planar_inverse_kinematics(double y, double z, const PlanarTwoLinkParameters& p) noexcept;

}  // namespace gpmpc::core
