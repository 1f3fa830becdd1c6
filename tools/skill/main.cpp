// gpmpc-skill: trained skills as files, and requests to a running daemon.
// `train CONFIG --out SKILL.gpskill` trains a configuration's skill and
// writes it; `info SKILL.gpskill` shows what a file holds, checked
// (docs/skill-files.md). `load FILE`, `start [NAME]`, `stop` and
// `select NAME` ask gpmpc-daemon over LCM (daemon/README.md, "Skills at
// run time") and wait for its answer.
//
// The subcommands come in groups, one .cpp each (skill_commands.hpp); a
// group is added by listing its function in kCommandGroups.
#include <iostream>

#include <CLI/CLI.hpp>

#include "skill_commands.hpp"

namespace {

using gpmpc::tools::skill::AddCommands;

constexpr AddCommands kCommandGroups[] = {
    &gpmpc::tools::skill::add_file_commands,
    &gpmpc::tools::skill::add_request_commands,
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App program{
      "gpmpc-skill: train skills into files (.gpskill), inspect them, and load, start, stop or select "
      "skills in a running gpmpc-daemon"};
  program.require_subcommand(1);
  gpmpc::tools::skill::Commands commands;
  for (AddCommands add : kCommandGroups) add(program, commands);
  CLI11_PARSE(program, argc, argv);
  for (const gpmpc::tools::skill::Command& command : commands)
    if (command.app->parsed()) return command.run();
  std::cerr << gpmpc::tools::skill::kProgram << ": no subcommand ran\n";
  return 1;
}
