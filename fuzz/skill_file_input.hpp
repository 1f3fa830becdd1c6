// What the skill file targets do with the file they wrote: read it with
// read_skill_file, which must either accept it or refuse it with
// SkillFileError. Anything else thrown escapes to libFuzzer, which reports
// it as a crash. An accepted file must hold what the reader promises: a
// schedule per output, and the arm it names its spec's.
#pragma once

#include <string>

#include "gpmpc/setup/skill_file.hpp"

namespace gpmpc::fuzz {

inline void read_and_check(const std::string& path) {
  setup::SkillFile skill;
  try {
    skill = setup::read_skill_file(path);
  } catch (const setup::SkillFileError&) {
    return;
  }
  if (skill.schedules.size() != skill.spec.outputs.size()) __builtin_trap();
  if (skill.name != skill.spec.name) __builtin_trap();
  // The same arm as its own model: check_arm must not refuse.
  try {
    setup::check_arm(skill, skill.spec.model);
  } catch (const setup::WrongArmError&) {
    __builtin_trap();
  }
}

}  // namespace gpmpc::fuzz
