// --command-delay-substeps, as every in-process run of gpmpc-experiment
// takes it (ClosedLoopOptions::command_delay_substeps).
#pragma once

#include <CLI/CLI.hpp>

namespace gpmpc::experiment {

inline CLI::Option* add_command_delay_option(CLI::App* sub, int& command_delay_substeps) {
  return sub
      ->add_option("--command-delay-substeps", command_delay_substeps,
                   "each command acts from this 1 kHz substep of its period, the previous one before it "
                   "(gpmpc-sim's realtime delay model; default 0: the whole period)")
      ->check(CLI::NonNegativeNumber);
}

}  // namespace gpmpc::experiment
