// The true arm on the Open Dynamics Engine (ODE 0.16, Debian's libode,
// double precision): a plant independent of the project's own model, built
// from the same joint chain (core::true_arm_chain) and driven through the
// same SimulatedArm interface as the RK4 plant, so that the controller can
// be run against dynamics it was not derived from.
//
// The chain becomes one ODE body per moving link, its origin at the link's
// COM and its axes those of the link frame (so the link's inertia about the
// COM goes to dMassSetParameters unrotated), and one hinge per joint,
// anchored at the joint origin with its axis in world coordinates, the
// first hinge attached to the static world. Gravity is the chain's. Each
// joint's torque (plus the viscous friction −b·q̇, b from
// world.viscous_friction_nms, q̇ at the start of the ODE step) is applied
// with dJointAddHingeTorque before every ODE step; torque limits stay the
// caller's (clip_torque), as with the RK4 plant.
//
// Stepping: dWorldStep, ODE's exact ("big matrix") constraint solver, not
// the iterative quickstep: a chain of at most 7 bodies is tiny, and
// quickstep's iterations would leave a constraint error that acts like
// joint compliance. One sim step (world.sim_step_s, 1 ms by default) is
// OdeArmSettings::steps_per_sim_step ODE steps; ODE integrates with a
// first-order semi-implicit Euler, so its error falls only linearly with
// the step (sim/README.md, "ODE plant", has the measurements behind the
// default). ERP 0.2, ODE's default: the hinge's position error is
// corrected by a fifth per step (a rigid chain should not drift apart),
// and CFM 1e-10 (nearly hard constraints, still regular). Both also apply
// to the joint stops.
//
// Joint angles: ODE measures a hinge's angle from the configuration it was
// built in and wraps it to (−π, π]. Each joint is built at a centre c_i
// (0, or the middle of its finite position limits), and q_i = c_i + the
// ODE angle + 2π × the turns counted across steps, so continuous joints
// keep counting. Finite limits become the hinge's stops (dParamLoStop,
// dParamHiStop) relative to c_i; ODE's stops work within (−π, π) only, so a
// limited range must be under one turn.
//
// What ODE cannot represent is refused (core::SetupError naming the
// joint): a rotor inertia (the reflected inertia of a geared motor adds to
// diag(M), no rigid body does that), a limited range of one turn or more.
// A link inertia that is singular (the planar arm's links are rods, with
// no inertia about their own axis), which ODE's mass check refuses, has its
// smallest principal moments raised to 1e-6 of its largest: about an axis
// the link never turns about in a planar motion, and negligible otherwise.
//
// The damped hold's gravity torque g(q) comes from the ODE bodies
// themselves: g_i = −a_i · Σ_{j≥i} (c_j − o_i) × m_j g, with the hinge's
// anchor o_i and axis a_i and each body's COM c_j.
//
// Every per-period call (step, substep, hold_substep, reset, the readers)
// is noexcept and allocates nothing, ODE's dWorldStep included once its
// working memory has grown to the chain's size, which the factory does with
// one ODE step (tests/sim/test_ode_arm.cpp counts the C heap). ODE is
// initialised (dInitODE2) once per process, at the first make_ode_arm, and
// closed (dCloseODE) at exit. No collision detection is used, so no
// per-thread ODE data is needed; one arm must be stepped by one thread at
// a time.
#pragma once

#include <memory>

#include "gpmpc/core/skill/world.hpp"
#include "gpmpc/sim/simulated_arm.hpp"

namespace gpmpc::sim {

struct OdeArmSettings {
  // ODE steps per sim step (world.sim_step_s): ODE's step is
  // sim_step_s / steps_per_sim_step. >= 1.
  int steps_per_sim_step = 10;
  double erp = 0.2;    // ODE's error reduction parameter, (0, 1]
  double cfm = 1e-10;  // ODE's constraint force mixing, >= 0
};

// The world's true arm (core::true_arm_chain(world)) on ODE, at rest at
// q = 0, one control period of control_period_s per step(), one sim step
// of world.sim_step_s per substep(). Throws core::SetupError: the world or
// the chain invalid (core::validate), a rotor inertia, a limited range of a
// turn or more, a period that is not a whole number of sim steps, bad
// settings.
std::unique_ptr<SimulatedArm> make_ode_arm(const core::World& world, double control_period_s,
                                           const OdeArmSettings& settings = {});

}  // namespace gpmpc::sim
