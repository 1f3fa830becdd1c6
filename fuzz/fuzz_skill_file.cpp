// gpmpc-fuzz-skill-file: a skill file (".gpskill") through
// gpmpc::setup::read_skill_file, as the daemon reads a skill it is asked to
// load. The input is the whole file, written to a scratch file and read
// from there. A SkillFileError is the expected answer to bad input; any
// other exception escaping, a crash, undefined behaviour or an allocation
// beyond the run's limit is a finding. An accepted file must be for the arm
// its header section names (check_arm against its own model).
//
// A mutated input almost never keeps the payload's XXH3-64 checksum, so
// this target mostly tests the header checks; gpmpc-fuzz-skill-payload
// (fuzz_skill_payload.cpp) fixes the header for the payload to reach the
// section parser and the validation.
#include <cstddef>
#include <cstdint>

#include "gpmpc/setup/skill_file.hpp"
#include "scratch_file.hpp"
#include "skill_file_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const gpmpc::fuzz::ScratchFile file("fuzz.gpskill");
  gpmpc::fuzz::read_and_check(file.write(data, size).string());
  return 0;
}
