// A skill learned from demonstrations: the files of a [demonstrations]
// table read (demonstration_readers.hpp), their statistics computed
// (core::demonstration_statistics) and the skill built from them: the LASA
// skill of the 4-dof WAM (core::lasa_wam_skill, base "lasa-wam4") or a
// joint- or task-space skill of any arm (core::demonstration_skill, base
// "demonstrations").
#pragma once

#include "gpmpc/core/skill/demonstration_skill.hpp"
#include "gpmpc/core/skill/demonstration_statistics.hpp"
#include "gpmpc/core/skill/lasa_skills.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"
#include "gpmpc/setup/config.hpp"

namespace gpmpc::setup {

// The demonstrations' file read (a .csv in mm, else a LASA .mat); throws
// ConfigError naming the file.
core::DemonstrationSet read_demonstration_set(const DemonstrationsConfig& demonstrations);

// The statistics of the demonstrations' file (read again on every call);
// throws ConfigError naming the file.
core::DemonstrationStatistics demonstration_statistics(const DemonstrationsConfig& demonstrations);

// The LASA skill of those demonstrations, as the table sets it up (run and
// observer); throws ConfigError naming the file, also when the skill
// cannot be built from them.
core::SkillSpec skill_from_demonstrations(const DemonstrationsConfig& demonstrations,
                                          const core::World& world = core::lasa_wam_world());

// The skill of base "demonstrations" on the world's arm, with the table's
// settings (demonstrations.settings); throws ConfigError naming the file,
// also when the skill cannot be built from them.
core::SkillSpec demonstration_base_skill(const DemonstrationsConfig& demonstrations, const core::World& world);

}  // namespace gpmpc::setup
