// Text for the reports the tools generate (docs/fitted-hyperparameters.md,
// docs/tuned-weights.md, …): progress lines, numbers and markdown cells,
// and the report files themselves.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

namespace gpmpc::experiment {

// One progress line on stderr: "<program>: <printf text>".
template <typename... Args>
void print_progress(const char* program, const char* format, Args... args) {
  std::fprintf(stderr, "%s: ", program);
  std::fprintf(stderr, format, args...);
  std::fprintf(stderr, "\n");
}

// v by a printf format, "–" for NaN.
std::string format_or_dash(const char* printf_format, double v);
// Text for a markdown table cell: '|' escaped.
std::string markdown_cell(const std::string& text);
std::string join_text(const std::vector<std::string>& parts, const std::string& separator);
// The command as a report's header names it: the program's file name and its arguments.
std::string command_line_text(int argc, char** argv);
// Writes text to path, creating its folder; throws std::runtime_error naming
// the path when it cannot.
void write_text_file(const std::string& path, const std::string& text);

}  // namespace gpmpc::experiment
