// gpmpc-experiment-lasa: the LASA experiment on its own
// (the same as `gpmpc-experiment lasa`).
#include <CLI/CLI.hpp>

#include "lasa_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"gpmpc-experiment-lasa: LASA handwriting shapes imitated by the 4-dof WAM"};
  app.require_subcommand(1);
  gpmpc::experiment::lasa::add_lasa_subcommand(app);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
