#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "gpmpc/setup/demonstration_readers.hpp"

namespace gpmpc::setup {
namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(trim(field));
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

class CsvContext {
 public:
  explicit CsvContext(const std::filesystem::path& file) : file_(file) {}
  void at_line(int line) { line_ = line; }
  [[noreturn]] void fail(const std::string& what) const {
    std::ostringstream m;
    m << file_.string();
    if (line_ > 0) m << ":" << line_;
    m << ": " << what;
    throw DemonstrationReadError(m.str());
  }
  double number(const std::string& text, const std::string& column) const {
    const char* begin = text.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(begin, &end);
    if (text.empty() || end != begin + text.size() || errno == ERANGE || !std::isfinite(v))
      fail("'" + text + "' in column '" + column + "' is not a finite number");
    return v;
  }

 private:
  std::filesystem::path file_;
  int line_ = 0;
};

}  // namespace

core::DemonstrationSet read_demonstrations_csv(const std::filesystem::path& file, const std::string& position_unit) {
  CsvContext ctx(file);
  std::ifstream in(file);
  if (!in) ctx.fail("cannot be opened");
  core::DemonstrationSet set;
  set.name = file.stem().string();
  set.position_unit = position_unit;
  std::vector<std::string> header;
  std::string expected_form;
  std::map<long, core::Demonstration> demos;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    ctx.at_line(number);
    const std::string content = trim(line);
    if (content.empty() || content[0] == '#') continue;
    const std::vector<std::string> fields = split(content);
    if (header.empty()) {
      if (fields.size() < 3 || fields[0] != "demo" || fields[1] != "time_s")
        ctx.fail("expected the header 'demo,time_s,<coordinate>[,<coordinate>...]', got '" + content + "'");
      header = fields;
      for (std::size_t c = 2; c < fields.size(); ++c) {
        if (fields[c].empty()) ctx.fail("coordinate " + std::to_string(c - 1) + " of the header has no name");
        set.coordinate_names.push_back(fields[c]);
      }
      expected_form = content;
      continue;
    }
    if (fields.size() != header.size())
      ctx.fail("expected " + std::to_string(header.size()) + " fields (" + expected_form + "), got " +
               std::to_string(fields.size()));
    const double index_value = ctx.number(fields[0], "demo");
    if (index_value < 0 || index_value != std::floor(index_value) || index_value > 1e9)
      ctx.fail("demo index '" + fields[0] + "' is not an integer >= 0");
    const long index = static_cast<long>(index_value);
    const double t = ctx.number(fields[1], "time_s");
    core::Demonstration& demo = demos[index];
    if (demo.positions.empty()) demo.positions.resize(set.coordinate_names.size());
    if (!demo.times_s.empty() && !(t > demo.times_s.back())) {
      std::ostringstream m;
      m.precision(17);
      m << "time " << t << " s of demo " << index << " is not after its previous time " << demo.times_s.back() << " s";
      ctx.fail(m.str());
    }
    demo.times_s.push_back(t);
    for (std::size_t c = 0; c < set.coordinate_names.size(); ++c)
      demo.positions[c].push_back(ctx.number(fields[c + 2], set.coordinate_names[c]));
  }
  ctx.at_line(0);
  if (header.empty()) ctx.fail("has no header 'demo,time_s,<coordinate>...'");
  if (demos.empty()) ctx.fail("has no data rows");
  long expected = 0;
  for (auto& [index, demo] : demos) {
    if (index != expected)
      ctx.fail("demo " + std::to_string(expected) + " has no rows (indices must run 0, 1, 2, ...)");
    if (demo.times_s.size() < 2) ctx.fail("demo " + std::to_string(index) + " has fewer than two rows");
    set.demos.push_back(std::move(demo));
    ++expected;
  }
  return set;
}

}  // namespace gpmpc::setup
