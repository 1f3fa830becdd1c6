#include "gpmpc/experiment/python_scripts.hpp"

#include <cstdlib>

namespace gpmpc::experiment {

std::string python_interpreter() {
  if (const char* p = std::getenv("GPMPC_PYTHON")) return p;
  if (std::filesystem::exists("/usr/bin/python3")) return "/usr/bin/python3";
  return "python3";
}

std::string shell_quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string python_command(const std::filesystem::path& script, const std::vector<std::string>& arguments) {
  std::string command = shell_quoted(python_interpreter()) + " " + shell_quoted(script.string());
  for (const auto& a : arguments) command += " " + shell_quoted(a);
  return command;
}

}  // namespace gpmpc::experiment
