// Readers that turn demonstration files into core::DemonstrationSet.
//
// LASA handwriting dataset (read in place, never copied: its terms forbid
// redistribution). One MATLAB v5/v7 file per shape, read with libmatio:
// variable `demos`, a 1×n cell array; each cell a 1×1 struct whose field
// `pos` is 2×T (row 1 x, row 2 y, mm) and `t` 1×T (s, from 0). The other
// fields (`vel`, `acc`, `dt`) are finite differences and a period; they are
// not read, since the GP needs positions only.
//
// CSV, for users' own demonstrations (docs/demonstrations.md describes the
// format for joint space and for 2-D and 3-D task space, the units and how a
// configuration uses the file). Plain text, comma-separated, one row per
// sample:
//
//     # lines starting with '#' and blank lines are ignored
//     demo,time_s,x,y
//     0,0.00,-45.1,-1.2
//     0,0.02,-44.8,-1.0
//     ...
//     1,0.00,-46.0,-0.9
//
// The header row comes first: `demo`, `time_s`, then one name per
// coordinate (any number ≥ 1). Every data row has as many fields: the demo
// index (an integer ≥ 0), the time in seconds, then the coordinates (in the
// unit given to the reader, which only records it: the configuration's
// [demonstrations] position_unit scales the values). Rows of one demo need
// not be consecutive, but its times must increase from row to row. Demos are ordered by index; an
// index without rows is an error, as is a demo with fewer than two rows.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "gpmpc/core/skill/demonstration_statistics.hpp"

namespace gpmpc::setup {

// Every reader error: the message names the file, the line (CSV) or the
// variable (MAT), and what was expected.
class DemonstrationReadError : public std::runtime_error {
 public:
  explicit DemonstrationReadError(const std::string& what) : std::runtime_error(what) {}
};

// One LASA shape; the set is named after the file's stem ("GShape").
core::DemonstrationSet read_lasa_mat(const std::filesystem::path& file);

// The .mat files in a LASA folder, by shape name, sorted (case-sensitive).
std::vector<std::string> lasa_shapes(const std::filesystem::path& directory);

// $GPMPC_LASA_DIR if set, else the folder given at build time
// (<source>/../shared/data/lasa/mat).
std::filesystem::path default_lasa_directory();

core::DemonstrationSet read_demonstrations_csv(const std::filesystem::path& file,
                                               const std::string& position_unit = "m");

}  // namespace gpmpc::setup
