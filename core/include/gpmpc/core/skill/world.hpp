// The world a skill runs in, apart from the controller: the arm as it
// really is, how the simulator integrates it, and how the controller's
// model differs from it.
//
// The simulator (sim::make_simulated_arm) and the experiment runner use
// it. The controller never sees it: a SkillSpec carries only the model
// derived from it (controller_arm_model). The daemon builds its controller
// from a SkillSpec and never names the world (tests/architecture checks
// that).
#pragma once

#include <vector>

#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/model_error.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"

namespace gpmpc::core {

// How the simulator moves the true arm: RK4 on the project's own model of
// it, or the Open Dynamics Engine, an independent rigid-body solver, built
// from the same arm (sim/ode_arm.hpp).
enum class PlantEngine { kRk4, kOde };

const char* to_string(PlantEngine engine) noexcept;

struct World {
  ArmKind arm = ArmKind::kPlanar2;
  PlanarTwoLinkParameters planar;            // the true arm when arm == kPlanar2
  Wam4Options wam4;                          // the true arm when arm == kWam4
  JointChain chain;                          // the true arm when arm == kChain (an arm file)
  ModelErrorSettings model_error;            // the controller's model against the true arm
  PlantEngine plant = PlantEngine::kRk4;     // the simulator's plant
  double sim_step_s = 1e-3;                  // the plant's step (RK4's, or ODE's world step)
  std::vector<double> viscous_friction_nms;  // per joint, N·m·s/rad; empty: none
};

// The number of joints of the world's arm.
int joint_count(const World& world) noexcept;

// The world's true arm as a joint chain, whatever its kind: the built-in
// arms through planar_two_link_chain() and wam4_chain(), an arm file as
// read. The plants that are not the project's own model start from it.
JointChain true_arm_chain(const World& world);

// The paper's world for an arm: its reference parameters
// (shared/reference/planar2.md, or wam4.md with the default Wam4Options),
// a controller model 10 % heavier on every link (uniform model error), RK4
// at 1 ms, no friction.
World paper_world(ArmKind arm);

// Throws SetupError naming the first problem: a non-positive or non-finite
// step, a friction vector of the wrong size or with a negative or
// non-finite entry, a model error with |e| >= 1.
void validate(const World& world);

// Throws SetupError when the skill was not made for this world's arm.
void validate(const World& world, const SkillSpec& skill);

// The controller's model of the world's arm: its parameters with the
// model error applied (controller_model_parameters). Throws SetupError for
// an invalid model error.
ArmModel controller_arm_model(const World& world);

}  // namespace gpmpc::core
