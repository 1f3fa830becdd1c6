// gpmpc-fuzz-demonstrations-csv: bytes as a demonstration CSV file through
// read_demonstrations_csv. A DemonstrationReadError is the expected answer
// to bad input; a crash, undefined behaviour or any other exception is a
// finding.
#include <cstddef>
#include <cstdint>

#include "gpmpc/setup/demonstration_readers.hpp"
#include "scratch_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const gpmpc::fuzz::ScratchFile file("demonstrations.csv");
  try {
    gpmpc::setup::read_demonstrations_csv(file.write(data, size), "mm");
  } catch (const gpmpc::setup::DemonstrationReadError&) {
  }
  return 0;
}
