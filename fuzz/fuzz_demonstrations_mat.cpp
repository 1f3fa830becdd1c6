// gpmpc-fuzz-demonstrations-mat: bytes as a MAT file through read_lasa_mat
// (libmatio reads files only, hence the scratch file). A
// DemonstrationReadError is the expected answer to bad input; a crash,
// undefined behaviour or any other exception is a finding. libmatio itself
// is Debian's build, not instrumented: its own reads are checked only where
// ASan intercepts them (malloc, memcpy and the like).
#include <cstddef>
#include <cstdint>

#include "gpmpc/setup/demonstration_readers.hpp"
#include "scratch_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const gpmpc::fuzz::ScratchFile file("demonstrations.mat");
  try {
    gpmpc::setup::read_lasa_mat(file.write(data, size));
  } catch (const gpmpc::setup::DemonstrationReadError&) {
  }
  return 0;
}
