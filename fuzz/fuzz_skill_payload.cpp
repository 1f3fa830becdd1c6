// gpmpc-fuzz-skill-payload: a skill file whose header is made to fit its
// payload, through gpmpc::setup::read_skill_file. The input is a whole
// skill file; before it is written to the scratch file, the header's
// payload size (bytes 16..23) and XXH3-64 checksum (bytes 24..31) are set
// to those of the bytes after the 32-byte header, so that every mutation of
// the payload reaches the section parser and the skill's validation (the
// magic, the version and the reserved field stay as the input has them).
// The answers expected are those of gpmpc-fuzz-skill-file: the file loads,
// or SkillFileError.
#include <xxhash.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "gpmpc/setup/skill_file.hpp"
#include "scratch_file.hpp"
#include "skill_file_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const gpmpc::fuzz::ScratchFile file("fuzz.gpskill");
  constexpr std::size_t header = gpmpc::setup::kSkillFileHeaderBytes;
  std::vector<std::uint8_t> bytes(data, data + size);
  if (size >= header) {
    const std::uint64_t payload = size - header;
    const std::uint64_t checksum = XXH3_64bits(bytes.data() + header, static_cast<std::size_t>(payload));
    for (int i = 0; i < 8; ++i) {
      bytes[16 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(payload >> (8 * i));
      bytes[24 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(checksum >> (8 * i));
    }
  }
  gpmpc::fuzz::read_and_check(file.write(bytes.data(), bytes.size()).string());
  return 0;
}
