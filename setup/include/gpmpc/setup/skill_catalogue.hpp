// The built-in skills, by name: the one table from which the daemon, the
// simulator, the experiments, the configuration reader and the docs take
// the names, what each one is, and how it is built. A configuration file
// starts from one of them ([skill] base = "..."), or from kLasaWamBase,
// which is learned from demonstrations (skill_from_demonstrations.hpp).
#pragma once

#include <string>
#include <vector>

#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"
#include "gpmpc/setup/config.hpp"

namespace gpmpc::setup {

// Which of the paper's planar experiments (IV.A) a built-in skill is.
enum class PlanarFamily { kJoint, kTask };

struct BuiltinSkill {
  const char* name;
  PlanarFamily family;
  const char* description;                             // one line: the paper's section and what it tracks
  core::World (*world)();                              // the world the skill runs in
  core::SkillSpec (*build)(const core::World& world);  // the skill, for that world
};

// Every built-in skill, the default (kDefaultBuiltinConfig) first.
const std::vector<BuiltinSkill>& builtin_skills();
inline constexpr const char* kDefaultBuiltinConfig = "planar-joint";

// The entry of that name, or nullptr.
const BuiltinSkill* find_builtin_skill(const std::string& name);

// The names, in the table's order.
std::vector<std::string> builtin_config_names();

// "\"planar-joint\", \"planar-task\", ..." for messages.
std::string quoted_builtin_names();

// The configuration of a built-in skill with the default [run]; throws
// ConfigError naming the known names for any other name.
SystemConfig builtin_config(const std::string& name);

// True for the bases built on the placed planar-task path
// ([skill.placement] applies to them).
bool is_planar_task_base(const std::string& base);

}  // namespace gpmpc::setup
