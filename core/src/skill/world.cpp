#include "gpmpc/core/skill/world.hpp"

#include <cmath>
#include <cstddef>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {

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
  const std::size_t nq = static_cast<std::size_t>(joint_count(world.arm));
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
}

ArmModel controller_arm_model(const World& world) {
  ArmModel model;
  model.kind = world.arm;
  if (world.arm == ArmKind::kPlanar2)
    model.planar = controller_model_parameters(world.planar, world.model_error);
  else
    model.wam4 = controller_model_parameters(wam4_parameters(world.wam4), world.model_error);
  return model;
}

}  // namespace gpmpc::core
