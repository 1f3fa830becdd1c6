// The true arm behind a run-time choice of kind: one interface over
// ArmIntegrator<PlanarTwoLinkArm> and ArmIntegrator<SerialArm<4>>, on plain
// arrays sized like arm_state_t's (8 joints), so that the simulator process
// picks the arm from its configuration and stays free of templates.
//
// Every per-period call is noexcept and allocates nothing; the factory does
// all that can fail (core::SetupError) or allocate.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"
#include "gpmpc/lcm/protocol.hpp"

namespace gpmpc::sim {

// As many joints as arm_state_t and arm_command_t carry.
inline constexpr int kMaxJoints = protocol::kMaxJoints;
using JointArray = std::array<double, kMaxJoints>;  // first num_joints() used, rest 0

// Per-joint torque limits, N·m (min < max; ±inf where unlimited).
struct TorqueLimits {
  JointArray min_nm{};
  JointArray max_nm{};
};

// A per-joint vector of a configuration as an array: `values` (one per
// joint), or fill_value on every joint when it is empty. Throws
// core::SetupError naming `name` when its size is not num_joints.
JointArray joint_array(const std::vector<double>& values, int num_joints, double fill_value, const char* name);

// The spec's torque limits (±inf where it gives none); throws
// core::SetupError for a vector of the wrong size or min >= max.
TorqueLimits torque_limits(const core::SkillSpec& spec);

// Clamps the first num_joints entries of tau_nm into the limits, zeroes the
// rest; returns whether any entry was changed. The one saturation rule of
// the simulated arm, in the simulator process and in the experiments.
bool clip_torque(const JointArray& tau_nm, const TorqueLimits& limits, int num_joints, JointArray& clipped_nm) noexcept;

class SimulatedArm {
 public:
  virtual ~SimulatedArm() = default;

  virtual int num_joints() const noexcept = 0;
  virtual void reset(const JointArray& q_rad, const JointArray& qd_radps) noexcept = 0;

  // Holds tau_nm (already within the limits) for one control period.
  virtual void step(const JointArray& tau_nm) noexcept = 0;
  // Holds tau_nm for one integration substep (sim_step_s): substeps_per_period()
  // of them are one step(), for a caller that watches every substep.
  virtual void substep(const JointArray& tau_nm) noexcept = 0;

  // One integration substep of damped hold (a driver holds at its servo
  // rate, not at the command rate; held over a whole 10 ms period the
  // damping of a light joint would be unstable):
  //   τ = clamp(g(q) − K_d q̇, limits),  K_d = damping_nms on every joint,
  // g the true gravity torque at the substep's start. Writes the torque
  // applied; returns whether it was clipped.
  virtual bool hold_substep(double damping_nms, const TorqueLimits& limits, JointArray& tau_nm) noexcept = 0;

  virtual const JointArray& q_rad() const noexcept = 0;
  virtual const JointArray& qd_radps() const noexcept = 0;
  // The tool point of the true arm at the current state, m.
  virtual core::Vector3 tool_position() const noexcept = 0;
  // Substeps integrated since reset() (RK4 steps of sim_step_s).
  virtual std::int64_t substeps() const noexcept = 0;
  virtual int substeps_per_period() const noexcept = 0;
};

// The world's true arm (core::PlanarTwoLinkArm(world.planar) or
// core::SerialArm<4>(core::wam4_parameters(world.wam4))), integrated with
// RK4 at world.sim_step_s and the world's viscous friction, one control
// period of control_period_s per step(), at rest at q = 0. Torque limits are
// the caller's (clip_torque), the integrator itself does not saturate.
// Throws core::SetupError (period not a whole number of steps, friction
// vector of the wrong size, ...).
std::unique_ptr<SimulatedArm> make_simulated_arm(const core::World& world, double control_period_s);

}  // namespace gpmpc::sim
