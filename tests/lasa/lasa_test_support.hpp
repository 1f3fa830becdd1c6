// Where the tests find the LASA dataset (read in place, never copied): where
// the programs do, GPMPC_LASA_DIR or the shared data folder.
#pragma once

#include <filesystem>
#include <string>

#include "gpmpc/setup/demonstration_readers.hpp"
#include "support/skip.hpp"

namespace gpmpc::test {

inline std::filesystem::path lasa_directory() { return setup::default_lasa_directory(); }

// True (and the case reported as skipped) when `needed` is not on this machine.
inline bool skip_without_lasa(const std::filesystem::path& needed) {
  if (std::filesystem::exists(needed)) return false;
  skip_test("the LASA dataset is not at " + needed.string());
  return true;
}

}  // namespace gpmpc::test
