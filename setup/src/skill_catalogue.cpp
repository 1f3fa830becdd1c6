#include "gpmpc/setup/skill_catalogue.hpp"

#include "gpmpc/core/skill/paper_skills.hpp"

namespace gpmpc::setup {

const std::vector<BuiltinSkill>& builtin_skills() {
  static const std::vector<BuiltinSkill> skills = {
      {"planar-joint", PlanarFamily::kJoint, "IV.A.1: joint space, the two joints of eq. (26)",
       core::planar_paper_world, [](const core::World& w) { return core::planar_joint_skill(w); }},
      {"planar-task", PlanarFamily::kTask, "IV.A.2: task space, the tool point on eq. (26) in metres",
       core::planar_paper_world, [](const core::World& w) { return core::planar_task_skill(1.0, {}, w); }},
      {"planar-task-vel100", PlanarFamily::kTask,
       "IV.A.2, Fig. 5: planar-task with the GP velocity cost x100 for the whole run", core::planar_paper_world,
       [](const core::World& w) { return core::planar_task_skill(100.0, {}, w); }},
  };
  return skills;
}

const BuiltinSkill* find_builtin_skill(const std::string& name) {
  for (const BuiltinSkill& skill : builtin_skills())
    if (name == skill.name) return &skill;
  return nullptr;
}

std::vector<std::string> builtin_config_names() {
  std::vector<std::string> names;
  for (const BuiltinSkill& skill : builtin_skills()) names.emplace_back(skill.name);
  return names;
}

std::string quoted_builtin_names() {
  std::string known;
  for (const BuiltinSkill& skill : builtin_skills())
    known += (known.empty() ? "\"" : ", \"") + std::string(skill.name) + "\"";
  return known;
}

SystemConfig builtin_config(const std::string& name) {
  const BuiltinSkill* entry = find_builtin_skill(name);
  if (entry == nullptr)
    throw ConfigError("no built-in configuration \"" + name + "\"; expected one of " + quoted_builtin_names());
  SystemConfig config;
  config.world = entry->world();
  config.skill = entry->build(config.world);
  config.skill_base = name;
  config.source = "builtin:" + name;
  config.warnings = config_warnings(config.world, config.skill);
  return config;
}

bool is_planar_task_base(const std::string& base) {
  const BuiltinSkill* entry = find_builtin_skill(base);
  return entry != nullptr && entry->family == PlanarFamily::kTask;
}

}  // namespace gpmpc::setup
