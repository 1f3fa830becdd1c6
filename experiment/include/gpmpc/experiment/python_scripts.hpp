// The plot scripts' command lines: which Python runs them, and their
// arguments quoted for the shell.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace gpmpc::experiment {

// $GPMPC_PYTHON if set, else Debian's /usr/bin/python3 (it carries
// python3-matplotlib; a python3 earlier on PATH, a virtualenv or pyenv,
// may not), else python3.
std::string python_interpreter();

// s as one word of a POSIX shell command line, whatever it holds.
std::string shell_quoted(const std::string& s);

// python_interpreter() running script with the arguments, every word
// quoted, for std::system.
std::string python_command(const std::filesystem::path& script, const std::vector<std::string>& arguments);

}  // namespace gpmpc::experiment
