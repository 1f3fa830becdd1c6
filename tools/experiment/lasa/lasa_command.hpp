// The `lasa` subcommand of the experiment runners (gpmpc-experiment and
// gpmpc-experiment-lasa): its options, and the LASA experiment of
// gpmpc/experiment/lasa_experiment.hpp run with them.
#pragma once

#include <CLI/CLI.hpp>

namespace gpmpc::experiment::lasa {

void add_lasa_subcommand(CLI::App& app);

}  // namespace gpmpc::experiment::lasa
