// The subcommands of gpmpc-skill, in groups: each group is one .cpp of
// this folder with one function that adds its subcommands to the program,
// and main.cpp calls every group's function (kCommandGroups there). A
// subcommand registers what runs it; main runs the one the command line
// chose. Nothing here is shared with other programs.
#pragma once

#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace gpmpc::tools::skill {

// The program's name, for messages: "gpmpc-skill: ...".
inline constexpr const char* kProgram = "gpmpc-skill";

// Exit codes: 0 done, 1 a bad command line (CLI11's own), 2 the command failed.
inline constexpr int kExitFailure = 2;

// One subcommand: its CLI11 app (owned by the program's app) and what runs
// it once the command line has been parsed; run returns the exit code.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};
using Commands = std::vector<Command>;

// A group's function: adds its subcommands to `program` and their runners
// to `commands`.
using AddCommands = void (*)(CLI::App& program, Commands& commands);

// train, info (file_commands.cpp): skill files only, no bus.
void add_file_commands(CLI::App& program, Commands& commands);

// load, start, stop, select (request_commands.cpp): requests to a running
// gpmpc-daemon over LCM, each waited for in its status.
void add_request_commands(CLI::App& program, Commands& commands);

}  // namespace gpmpc::tools::skill
