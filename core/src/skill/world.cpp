#include "gpmpc/core/skill/world.hpp"

#include <cmath>
#include <cstddef>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {

const char* to_string(PlantEngine engine) noexcept { return engine == PlantEngine::kOde ? "ode" : "rk4"; }

int joint_count(const World& world) noexcept {
  switch (world.arm) {
    case ArmKind::kPlanar2: return 2;
    case ArmKind::kWam4: return kWam4Joints;
    case ArmKind::kChain: return world.chain.num_joints();
  }
  return 0;
}

JointChain true_arm_chain(const World& world) {
  switch (world.arm) {
    case ArmKind::kPlanar2: return planar_two_link_chain(world.planar);
    case ArmKind::kWam4: return wam4_chain(world.wam4);
    case ArmKind::kChain: return world.chain;
  }
  throw_setup_error("world", "unknown arm kind");
}

World paper_world(ArmKind arm) {
  World world;
  world.arm = arm;
  world.model_error = {0.10, ModelErrorPattern::kUniform};
  world.sim_step_s = 1e-3;
  return world;
}

void validate(const World& world) {
  if (!(world.sim_step_s > 0.0) || !std::isfinite(world.sim_step_s))
    throw_setup_error("world", "sim_step_s must be positive, got ", world.sim_step_s);
  if (world.arm == ArmKind::kChain) validate(world.chain);
  const std::size_t nq = static_cast<std::size_t>(joint_count(world));
  const std::vector<double>& friction = world.viscous_friction_nms;
  if (!friction.empty() && friction.size() != nq)
    throw_setup_error("world", "viscous_friction_nms has ", friction.size(), " entries, the arm has ", nq, " joints");
  for (std::size_t i = 0; i < friction.size(); ++i)
    if (!(std::isfinite(friction[i]) && friction[i] >= 0.0))
      throw_setup_error("world", "viscous_friction_nms[", i, "] must be finite and >= 0, got ", friction[i]);
  model_error_factor(world.model_error, 1);  // throws for |e| >= 1
}

void validate(const World& world, const SkillSpec& skill) {
  validate(world);
  if (world.arm != skill.model.kind)
    throw_setup_error("world", "the skill's model is of a ", to_string(skill.model.kind), " arm, the world's arm is ",
                      to_string(world.arm));
  if (world.arm == ArmKind::kChain && joint_count(world) != joint_count(skill.model))
    throw_setup_error("world", "the skill's arm has ", joint_count(skill.model), " joints, the world's has ",
                      joint_count(world));
}

ArmModel controller_arm_model(const World& world) {
  ArmModel model;
  model.kind = world.arm;
  if (world.arm == ArmKind::kPlanar2)
    model.planar = controller_model_parameters(world.planar, world.model_error);
  else if (world.arm == ArmKind::kWam4)
    model.wam4 = controller_model_parameters(wam4_parameters(world.wam4), world.model_error);
  else
    model.chain = controller_model_chain(world.chain, world.model_error);
  return model;
}

}  // namespace gpmpc::core
