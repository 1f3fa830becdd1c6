#include "gpmpc/experiment/report_text.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace gpmpc::experiment {

std::string format_or_dash(const char* printf_format, double v) {
  if (std::isnan(v)) return "–";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, printf_format, v);
  return buffer;
}

std::string markdown_cell(const std::string& text) {
  std::string s;
  for (char c : text) {
    if (c == '|') s += '\\';
    s += c;
  }
  return s;
}

std::string join_text(const std::vector<std::string>& parts, const std::string& separator) {
  std::string s;
  for (std::size_t i = 0; i < parts.size(); ++i) s += (i ? separator : "") + parts[i];
  return s;
}

std::string command_line_text(int argc, char** argv) {
  std::string command = argc > 0 ? std::filesystem::path(argv[0]).filename().string() : std::string();
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  return command;
}

void write_text_file(const std::string& path, const std::string& text) {
  if (const std::filesystem::path parent = std::filesystem::path(path).parent_path(); !parent.empty())
    std::filesystem::create_directories(parent);
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace gpmpc::experiment
