// Reading a configuration: TOML text into a SystemConfig, every key
// checked (type, range, known name) with the file and line in the message.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include <toml++/toml.h>

#include "gpmpc/core/gp/hyperparameter_fit.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/setup/skill_from_demonstrations.hpp"
#include "gpmpc/setup/urdf_arm.hpp"

namespace gpmpc::setup {
namespace {

// Where a value came from, for messages: "file:line".
std::string where(const std::string& file, const toml::node& node) {
  const auto line = node.source().begin.line;
  if (line == 0) return file;
  return file + ":" + std::to_string(line);
}

const char* type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "nothing";
  }
}

// One TOML table being read: remembers which keys were read, so that the
// rest can be reported as unknown.
class TableReader {
 public:
  TableReader(const std::string& file, const toml::table& table, std::string path)
      : file_(file), table_(table), path_(std::move(path)) {}

  const std::string& file() const { return file_; }
  std::string key_path(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }

  [[noreturn]] void fail_at(const toml::node& node, std::string_view key, const std::string& problem) const {
    throw ConfigError(where(file_, node) + ": " + key_path(key) + ": " + problem);
  }
  [[noreturn]] void fail_missing(std::string_view key, const std::string& expected) const {
    const std::string place = path_.empty() ? std::string("the top level") : "[" + path_ + "]";
    throw ConfigError(where(file_, table_) + ": missing key " + key_path(key) + " in " + place + "; expected " +
                      expected);
  }

  const toml::node* find(std::string_view key) {
    seen_.insert(std::string(key));
    return table_.get(key);
  }

  std::optional<double> number(std::string_view key, const char* expected) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    return to_number(*node, key, expected);
  }

  std::optional<std::int64_t> integer(std::string_view key, const char* expected) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    if (!node->is_integer())
      fail_at(*node, key, std::string("expected ") + expected + " (an integer), got " + type_name(*node));
    return node->as_integer()->get();
  }

  std::optional<bool> boolean(std::string_view key) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    if (!node->is_boolean()) fail_at(*node, key, std::string("expected true or false, got ") + type_name(*node));
    return node->as_boolean()->get();
  }

  std::optional<std::string> string(std::string_view key, const char* expected) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    if (!node->is_string())
      fail_at(*node, key, std::string("expected ") + expected + " (a string), got " + type_name(*node));
    return node->as_string()->get();
  }

  // One of the given names; returns its index.
  std::optional<std::size_t> choice(std::string_view key, const std::vector<std::string>& names) {
    std::string expected = "one of";
    for (std::size_t i = 0; i < names.size(); ++i) expected += (i ? ", \"" : " \"") + names[i] + "\"";
    const auto value = string(key, expected.c_str());
    if (!value) return std::nullopt;
    for (std::size_t i = 0; i < names.size(); ++i)
      if (*value == names[i]) return i;
    fail_at(*find(key), key, "\"" + *value + "\" is not " + expected);
  }

  // An array of exactly `size` numbers (size < 0: any non-empty length).
  std::optional<std::vector<double>> numbers(std::string_view key, int size, const char* expected) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    const std::string form =
        "an array of " + (size >= 0 ? std::to_string(size) + " " : std::string()) + "numbers (" + expected + ")";
    const toml::array* array = node->as_array();
    if (!array) fail_at(*node, key, "expected " + form + ", got " + type_name(*node));
    if (size >= 0 && static_cast<int>(array->size()) != size)
      fail_at(*node, key, "expected " + form + ", got " + std::to_string(array->size()) + " entries");
    if (size < 0 && array->empty()) fail_at(*node, key, "expected " + form + ", got an empty array");
    std::vector<double> out;
    for (const toml::node& element : *array) out.push_back(to_number(element, key, expected));
    return out;
  }

  // An array of rows, each an array of exactly `columns` numbers.
  std::optional<std::vector<std::vector<double>>> number_rows(std::string_view key, int columns, const char* expected) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    const std::string form =
        "an array of arrays of " + std::to_string(columns) + " numbers (" + std::string(expected) + ")";
    const toml::array* array = node->as_array();
    if (!array || array->empty()) fail_at(*node, key, "expected " + form + ", got " + type_name(*node));
    std::vector<std::vector<double>> rows;
    for (const toml::node& row : *array) {
      const toml::array* values = row.as_array();
      if (!values) fail_at(row, key, "expected " + form + ", got a row that is " + type_name(row));
      if (static_cast<int>(values->size()) != columns)
        fail_at(row, key,
                "expected " + form + ", got a row of " + std::to_string(values->size()) + " (row " +
                    std::to_string(rows.size()) + ")");
      rows.emplace_back();
      for (const toml::node& element : *values) rows.back().push_back(to_number(element, key, expected));
    }
    return rows;
  }

  // One number for every entry, or an array of exactly `size` numbers.
  std::optional<std::vector<double>> number_or_numbers(std::string_view key, int size, const char* expected) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    if (node->is_array()) return numbers(key, size, expected);
    if (!node->is_number())
      fail_at(*node, key,
              std::string("expected ") + expected + " (a number, or an array of " + std::to_string(size) +
                  " numbers), got " + type_name(*node));
    return std::vector<double>(static_cast<std::size_t>(size), to_number(*node, key, expected));
  }

  // One of the names for every entry, or an array of exactly `size` of them;
  // returns their indices.
  std::optional<std::vector<std::size_t>> choice_or_choices(std::string_view key, const std::vector<std::string>& names,
                                                            int size) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    const toml::array* array = node->as_array();
    if (!array) {
      const auto one = choice(key, names);
      return std::vector<std::size_t>(static_cast<std::size_t>(size), *one);
    }
    std::string expected = "one of";
    for (std::size_t i = 0; i < names.size(); ++i) expected += (i ? ", \"" : " \"") + names[i] + "\"";
    const std::string form = "a string (" + expected + ") or an array of " + std::to_string(size) + " of them";
    if (static_cast<int>(array->size()) != size)
      fail_at(*node, key, "expected " + form + ", got " + std::to_string(array->size()) + " entries");
    std::vector<std::size_t> out;
    for (const toml::node& element : *array) {
      if (!element.is_string()) fail_at(element, key, "expected " + form + ", got " + type_name(element));
      const std::string& value = element.as_string()->get();
      const auto it = std::find(names.begin(), names.end(), value);
      if (it == names.end()) fail_at(element, key, "\"" + value + "\" is not " + expected);
      out.push_back(static_cast<std::size_t>(it - names.begin()));
    }
    return out;
  }

  std::optional<std::vector<bool>> booleans(std::string_view key, int size) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    const std::string form = "an array of " + std::to_string(size) + " booleans";
    const toml::array* array = node->as_array();
    if (!array) fail_at(*node, key, "expected " + form + ", got " + type_name(*node));
    if (static_cast<int>(array->size()) != size)
      fail_at(*node, key, "expected " + form + ", got " + std::to_string(array->size()) + " entries");
    std::vector<bool> out;
    for (const toml::node& element : *array) {
      if (!element.is_boolean()) fail_at(element, key, "expected " + form + ", got " + type_name(element));
      out.push_back(element.as_boolean()->get());
    }
    return out;
  }

  // A sub-table, or nothing if absent.
  std::optional<TableReader> table(std::string_view key) {
    const toml::node* node = find(key);
    if (!node) return std::nullopt;
    if (!node->is_table())
      fail_at(*node, key, std::string("expected a table [") + key_path(key) + "], got " + type_name(*node));
    return TableReader(file_, *node->as_table(), key_path(key));
  }

  // Unknown keys are errors: a misspelt key must not be silently ignored.
  void finish() const {
    for (const auto& [key, node] : table_) {
      if (seen_.count(std::string(key.str())) == 0) {
        const std::string place = path_.empty() ? std::string("at the top level") : "in [" + path_ + "]";
        throw ConfigError(where(file_, node) + ": unknown key " + key_path(key.str()) + " " + place +
                          "; expected one of: " + known_keys());
      }
    }
  }

 private:
  double to_number(const toml::node& node, std::string_view key, const char* expected) const {
    double value = 0.0;
    if (node.is_integer())
      value = static_cast<double>(node.as_integer()->get());
    else if (node.is_floating_point())
      value = node.as_floating_point()->get();
    else
      fail_at(node, key, std::string("expected ") + expected + " (a number), got " + type_name(node));
    if (std::isnan(value)) fail_at(node, key, std::string("expected ") + expected + ", got nan");
    return value;
  }

  std::string known_keys() const {
    std::string out;
    for (const auto& key : seen_) out += (out.empty() ? "" : ", ") + key;
    return out;
  }

  const std::string& file_;
  const toml::table& table_;
  std::string path_;
  std::set<std::string> seen_;
};

// Range checks with the key in the message.
struct Check {
  TableReader& reader;
  std::string_view key;

  [[noreturn]] void fail(const std::string& problem) const { reader.fail_at(*reader.find(key), key, problem); }
  double positive_finite(double v, const char* unit) const {
    if (!(v > 0.0) || !std::isfinite(v))
      fail("expected a positive finite number (" + std::string(unit) + "), got " + format(v));
    return v;
  }
  double non_negative_finite(double v, const char* unit) const {
    if (!(v >= 0.0) || !std::isfinite(v))
      fail("expected a finite number >= 0 (" + std::string(unit) + "), got " + format(v));
    return v;
  }
  double finite(double v, const char* unit) const {
    if (!std::isfinite(v)) fail("expected a finite number (" + std::string(unit) + "), got " + format(v));
    return v;
  }
  double positive(double v, const char* unit) const {  // inf allowed
    if (!(v > 0.0)) fail("expected a positive number or inf (" + std::string(unit) + "), got " + format(v));
    return v;
  }
  const std::vector<double>& all_finite(const std::vector<double>& v, const char* unit) const {
    for (double x : v)
      if (!std::isfinite(x)) fail("expected finite numbers (" + std::string(unit) + "), got " + format(x));
    return v;
  }
  const std::vector<double>& all_non_negative(const std::vector<double>& v, const char* unit) const {
    for (double x : v)
      if (!(x >= 0.0) || !std::isfinite(x))
        fail("expected finite numbers >= 0 (" + std::string(unit) + "), got " + format(x));
    return v;
  }
  static std::string format(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
  }
};

const std::vector<std::string> kCovarianceNames = {"full", "diagonal"};
const std::vector<std::string> kPatternNames = {"uniform", "alternating", "random"};
const std::vector<std::string> kExtrapolationNames = {"hold_last", "revert_to_prior"};

std::vector<std::string> lasa_run_names() {
  std::vector<std::string> names;
  for (core::LasaRun run : core::kAllLasaRuns) names.emplace_back(core::to_string(run));
  return names;
}

// A path as written, relative to the configuration's folder (a built-in
// configuration's: the working directory).
std::string resolve_path(const TableReader& t, const std::string& written) {
  std::filesystem::path path(written);
  if (path.is_relative() && t.file().rfind("builtin:", 0) != 0)
    path = std::filesystem::path(t.file()).parent_path() / path;
  return path.lexically_normal().string();
}

// [demonstrations] lasa_shape or file, and alignment: where the
// demonstrations are and how they are put on one time axis. Returns the
// key that named the file (the anchor of the file's errors).
const char* read_demonstration_source(TableReader& t, DemonstrationsConfig& d) {
  const auto shape = t.string("lasa_shape", "a LASA shape name, e.g. \"GShape\"");
  const auto file = t.string("file", "a demonstration file, .mat (LASA layout) or .csv");
  if (shape && file) t.fail_at(*t.find("file"), "file", "give lasa_shape or file, not both");
  if (!shape && !file) t.fail_missing("lasa_shape", "lasa_shape = \"GShape\" or file = \"demos.csv\"");
  if (shape) {
    d.lasa_shape = *shape;
    d.resolved_file = (default_lasa_directory() / (*shape + ".mat")).string();
  } else {
    d.file = *file;
    d.resolved_file = resolve_path(t, *file);
  }
  if (auto v = t.choice("alignment", {"normalised", "dtw"}))
    d.alignment = *v == 0 ? core::TimeAlignment::kNormalised : core::TimeAlignment::kDynamicTimeWarping;
  return shape ? "lasa_shape" : "file";
}

// A demonstration file that cannot be read or gives no skill: missing on
// this machine (MissingInputError), else an error at its key.
[[noreturn]] void fail_demonstrations(TableReader& t, const DemonstrationsConfig& d, const char* key,
                                      const ConfigError& e) {
  if (!std::filesystem::exists(d.resolved_file))
    throw MissingInputError(where(t.file(), *t.find(key)) + ": " + t.key_path(key) + ": " + e.what());
  t.fail_at(*t.find(key), key, e.what());
}

// The keys of base = "demonstrations" that a table may not carry for its
// space or the demonstrations' dimension.
void refuse_keys(TableReader& t, std::initializer_list<const char*> keys, const std::string& why) {
  for (const char* key : keys)
    if (t.find(key)) t.fail_at(*t.find(key), key, why);
}

core::Vector3 vector3(const std::vector<double>& v) { return core::Vector3(v[0], v[1], v[2]); }

// [demonstrations] of base = "demonstrations": the source, the space, the
// unit, the noise floors and, in task space, where the demonstrations lie;
// builds the skill into config.skill (the world's arm comes from [skill]
// arm).
void read_demonstration_skill(TableReader& t, SystemConfig& config) {
  DemonstrationsConfig& d = config.demonstrations;
  const char* source_key = read_demonstration_source(t, d);
  refuse_keys(t, {"lasa_run", "observer"},
              std::string("goes with base = \"") + kLasaWamBase + "\"; with base = \"" + kDemonstrationsBase +
                  "\" set [skill.weights], [skill.outputs] and [skill.observer] instead");
  const auto space = t.choice("space", {"joint", "task"});
  if (!space) t.fail_missing("space", "space = \"joint\" (one coordinate per joint) or space = \"task\" (2-D or 3-D)");
  const bool joint_space = *space == 0;
  d.settings = core::default_demonstration_settings(
      config.world, joint_space ? core::DemonstrationSpace::kJoint : core::DemonstrationSpace::kTask);
  core::DemonstrationSkillSettings& s = d.settings;
  const bool lasa_file = !d.lasa_shape.empty() || std::filesystem::path(d.resolved_file).extension() == ".mat";
  if (joint_space) {
    refuse_keys(t, {"scale_m_per_unit", "plane_origin_m", "plane_axis_x", "plane_axis_y", "normal_std_m", "origin_m"},
                "goes with space = \"task\"");
    d.position_unit = "rad";
    if (auto v = t.choice("position_unit", {"rad", "deg"})) d.position_unit = *v == 0 ? "rad" : "deg";
    s.joint_scale_rad_per_unit = d.position_unit == "deg" ? std::acos(-1.0) / 180.0 : 1.0;
  } else {
    d.position_unit = lasa_file ? "mm" : "m";
    const auto unit = t.choice("position_unit", {"m", "mm"});
    const auto scale = t.number("scale_m_per_unit", "metres per demonstration unit, > 0");
    if (unit && scale)
      t.fail_at(*t.find("scale_m_per_unit"), "scale_m_per_unit", "give position_unit or scale_m_per_unit, not both");
    if (unit) d.position_unit = *unit == 0 ? "m" : "mm";
    s.task_scale_m_per_unit = d.position_unit == "mm" ? 1e-3 : 1.0;
    if (scale) {
      s.task_scale_m_per_unit = Check{t, "scale_m_per_unit"}.positive_finite(*scale, "m per unit");
      d.position_unit.clear();
    }
  }
  const int outputs = joint_space ? core::joint_count(config.world)
                                  : static_cast<int>(core::demonstration_task_rows(config.world).size());
  if (auto v =
          t.number_or_numbers("noise_floor", outputs, joint_space ? "per output, rad, > 0" : "per output, m, > 0")) {
    for (double x : *v) Check{t, "noise_floor"}.positive_finite(x, joint_space ? "rad" : "m");
    s.noise_floor_std = *v;
  }
  if (!joint_space) {
    if (auto v = t.numbers("plane_origin_m", 3, "the plane's origin in the world, m"))
      s.plane_origin_m = vector3(Check{t, "plane_origin_m"}.all_finite(*v, "m"));
    for (const char* key : {"plane_axis_x", "plane_axis_y"})
      if (auto v = t.numbers(key, 3, "a unit vector in the world")) {
        const core::Vector3 axis = vector3(Check{t, key}.all_finite(*v, "unit vector"));
        if (std::abs(axis.norm() - 1.0) > 1e-9)
          Check{t, key}.fail("expected a unit vector, got one of length " + Check::format(axis.norm()));
        (std::string(key) == "plane_axis_x" ? s.plane_axis_x : s.plane_axis_y) = axis;
      }
    if (std::abs(s.plane_axis_x.dot(s.plane_axis_y)) > 1e-9) {
      const char* key = t.find("plane_axis_y") ? "plane_axis_y" : "plane_axis_x";
      Check{t, key}.fail("expected plane_axis_x and plane_axis_y orthogonal, their dot product is " +
                         Check::format(s.plane_axis_x.dot(s.plane_axis_y)));
    }
    if (auto v = t.number("normal_std_m", "the noise std along the plane's normal, m"))
      s.normal_std_m = Check{t, "normal_std_m"}.positive_finite(*v, "m");
    if (auto v = t.numbers("origin_m", 3, "where the 3-D demonstrations' origin lies in the world, m"))
      s.origin_m = vector3(Check{t, "origin_m"}.all_finite(*v, "m"));
  }
  t.finish();

  core::DemonstrationStatistics stats;
  try {
    stats = demonstration_statistics(d);
  } catch (const ConfigError& e) {
    fail_demonstrations(t, d, source_key, e);
  }
  d.coordinates = stats.coordinates();
  if (!joint_space) {
    if (d.coordinates == 3)
      refuse_keys(t, {"plane_origin_m", "plane_axis_x", "plane_axis_y", "normal_std_m"},
                  "goes with 2-D demonstrations; these are 3-D (place them with origin_m)");
    if (d.coordinates == 2)
      refuse_keys(t, {"origin_m"}, "goes with 3-D demonstrations; these are 2-D (place them with plane_origin_m)");
    if (d.coordinates == 2 && outputs == 2)
      refuse_keys(t, {"normal_std_m"}, "goes with an arm of 3 task rows; the planar arm has 2");
  }
  try {
    config.skill = core::demonstration_skill(config.world, stats, s);
  } catch (const core::SetupError& e) {
    t.fail_at(*t.find(source_key), source_key, d.resolved_file + ": " + e.what());
  }
}

// [demonstrations] of base = "lasa-wam4": where the demonstrations are and
// how the LASA skill is set up; builds the skill into config.skill.
void read_demonstrations(TableReader& t, SystemConfig& config) {
  DemonstrationsConfig& d = config.demonstrations;
  const char* source_key = read_demonstration_source(t, d);
  if (auto v = t.choice("lasa_run", lasa_run_names())) d.lasa_run = core::kAllLasaRuns[*v];
  if (auto v = t.boolean("observer")) d.disturbance_observer = *v;
  t.finish();

  try {
    config.world = core::lasa_wam_world();
    config.skill = skill_from_demonstrations(d, config.world);
  } catch (const ConfigError& e) {
    fail_demonstrations(t, d, source_key, e);
  }
  config.from_demonstrations = true;
}

// [skill.gp] fit: sigma_f and length_scale_s of the chosen outputs fitted
// to their training data, from the values configured (core::fit_hyperparameters).
void fit_gp(TableReader& g, SystemConfig& config, const std::vector<bool>& fit) {
  core::SkillSpec& s = config.skill;
  if (config.skill_base == kJointWaypointsBase)
    g.fail_at(*g.find("fit"), "fit",
              std::string("base = \"") + kJointWaypointsBase +
                  "\" is written, not learned from data: there is nothing to fit sigma_f and length_scale_s to");
  for (std::size_t i = 0; i < s.outputs.size(); ++i) {
    if (!fit[i]) continue;
    core::OutputSpec& o = s.outputs[i];
    core::HyperparameterFit result;
    try {
      result = core::fit_hyperparameters(o.gp, o.training);
    } catch (const core::SetupError& e) {
      g.fail_at(*g.find("fit"), "fit", "output " + o.name + ": the fit failed: " + e.what());
    }
    GpFitRecord record;
    record.output = o.name;
    record.initial_sigma_f = o.gp.sigma_f;
    record.initial_length_scale_s = o.gp.length_scale_s;
    record.sigma_f = result.settings.sigma_f;
    record.length_scale_s = result.settings.length_scale_s;
    record.initial_log_likelihood = result.initial_log_likelihood;
    record.log_likelihood = result.log_likelihood;
    record.iterations = result.iterations;
    record.converged = result.converged;
    record.at_bound = result.at_bound;
    o.gp.sigma_f = record.sigma_f;
    o.gp.length_scale_s = record.length_scale_s;
    config.gp_fits.push_back(record);
  }
}

// [skill.gp]: each key one value for every output, or an array with one
// per output.
void read_gp(TableReader& g, SystemConfig& config) {
  core::SkillSpec& s = config.skill;
  const int ny = static_cast<int>(s.outputs.size());
  const auto each = [&](auto&& assign) {
    for (std::size_t i = 0; i < s.outputs.size(); ++i) assign(s.outputs[i].gp, i);
  };
  if (auto v = g.number_or_numbers("sigma_f", ny, "signal std, unit of the variable")) {
    for (double x : *v) Check{g, "sigma_f"}.positive_finite(x, "unit of the variable");
    each([&](core::GpSettings& gp, std::size_t i) { gp.sigma_f = (*v)[i]; });
  }
  if (auto v = g.number_or_numbers("length_scale_s", ny, "kernel length scale, s")) {
    for (double x : *v) Check{g, "length_scale_s"}.positive_finite(x, "s");
    each([&](core::GpSettings& gp, std::size_t i) { gp.length_scale_s = (*v)[i]; });
  }
  if (auto v = g.number_or_numbers("prior_mean", ny, "prior mean, unit of the variable")) {
    for (double x : *v)
      if (!std::isfinite(x)) Check{g, "prior_mean"}.fail("expected finite numbers, got " + Check::format(x));
    each([&](core::GpSettings& gp, std::size_t i) { gp.prior_mean = (*v)[i]; });
  }
  if (auto v = g.choice_or_choices("extrapolation", kExtrapolationNames, ny))
    each([&](core::GpSettings& gp, std::size_t i) {
      gp.extrapolation = (*v)[i] == 0 ? core::GpExtrapolation::kHoldLast : core::GpExtrapolation::kRevertToPrior;
    });
  std::optional<std::vector<bool>> fit;
  if (const toml::node* node = g.find("fit"); node && node->is_boolean())
    fit = std::vector<bool>(s.outputs.size(), *g.boolean("fit"));
  else if (node && !node->is_array())
    g.fail_at(*node, "fit",
              std::string("expected true, false or an array of ") + std::to_string(ny) +
                  " booleans (fit sigma_f and length_scale_s to the data), got " + type_name(*node));
  else
    fit = g.booleans("fit", ny);
  g.finish();
  if (fit && std::find(fit->begin(), fit->end(), true) != fit->end()) fit_gp(g, config, *fit);
}

// [skill.outputs]
void read_outputs(TableReader& o, core::SkillSpec& s) {
  const int ny = static_cast<int>(s.outputs.size());
  if (auto v = o.booleans("wrap_angle", ny))
    for (int i = 0; i < ny; ++i) s.outputs[static_cast<std::size_t>(i)].wrap_angle = (*v)[static_cast<std::size_t>(i)];
  if (auto v = o.numbers("min", ny, "per output, rad or m; -inf: none"))
    for (int i = 0; i < ny; ++i) s.outputs[static_cast<std::size_t>(i)].min = (*v)[static_cast<std::size_t>(i)];
  if (auto v = o.numbers("max", ny, "per output, rad or m; inf: none"))
    for (int i = 0; i < ny; ++i) s.outputs[static_cast<std::size_t>(i)].max = (*v)[static_cast<std::size_t>(i)];
  o.finish();
}

// [skill.weights]
void read_weights(TableReader& w, core::SkillSpec& s) {
  const int nq = core::joint_count(s.model);
  if (auto v = w.number("position", "w_pos")) s.position_weight = Check{w, "position"}.non_negative_finite(*v, "w_pos");
  if (auto v = w.number("velocity", "w_vel")) s.velocity_weight = Check{w, "velocity"}.non_negative_finite(*v, "w_vel");
  if (auto v = w.number("velocity_outside_limits", "w_vel factor where the GP mean leaves a task limit"))
    s.velocity_weight_outside_limits = Check{w, "velocity_outside_limits"}.non_negative_finite(*v, "factor");
  if (auto v = w.numbers("torque", nq, "diag R_tau per joint, 1/(N m)^2"))
    s.torque_weight = Check{w, "torque"}.all_non_negative(*v, "1/(N m)^2");
  if (auto v = w.number("joint_velocity_damping", "w_qd, 1/(rad/s)^2"))
    s.joint_velocity_damping = Check{w, "joint_velocity_damping"}.non_negative_finite(*v, "1/(rad/s)^2");
  if (auto v = w.number("acceleration_regularisation", "epsilon, 1/(rad/s^2)^2"))
    s.acceleration_regularisation = Check{w, "acceleration_regularisation"}.non_negative_finite(*v, "1/(rad/s^2)^2");
  if (auto v = w.number("slack_linear", "L1 weight of state-limit slacks"))
    s.slack_linear_weight = Check{w, "slack_linear"}.non_negative_finite(*v, "weight");
  if (auto v = w.number("slack_quadratic", "quadratic weight of state-limit slacks"))
    s.slack_quadratic_weight = Check{w, "slack_quadratic"}.non_negative_finite(*v, "weight");
  if (auto v = w.numbers("torque_rate", nq, "diag R_delta per joint, 1/(N m)^2"))
    s.torque_rate_weight = Check{w, "torque_rate"}.all_non_negative(*v, "1/(N m)^2");
  w.finish();
}

// Torque limits beyond the arm's actuators would let the controller plan
// torques the arm cannot give: the file's are refused unless it says it
// means them (a base's are within).
void check_actuator_limits(TableReader& l, const core::SkillSpec& s, bool beyond_actuator_limits) {
  if (beyond_actuator_limits) return;
  const std::vector<double> actuator = core::actuator_torque_limit_nm(s.model);
  const std::pair<const char*, const std::vector<double>*> given[] = {{"torque_min_nm", &s.torque_min_nm},
                                                                      {"torque_max_nm", &s.torque_max_nm}};
  for (const auto& [key, values] : given) {
    if (!l.find(key)) continue;
    const std::vector<double>& limits = *values;
    for (std::size_t j = 0; j < actuator.size() && j < limits.size(); ++j)
      if (std::abs(limits[j]) > actuator[j])
        Check{l, key}.fail("joint " + std::to_string(j) + ": " + Check::format(limits[j]) + " N m is beyond the " +
                           core::describe(s.model) + " actuator's " + Check::format(actuator[j]) +
                           " N m; set beyond_actuator_limits = true to mean it");
  }
}

// [skill.limits]
void read_limits(TableReader& l, core::SkillSpec& s, bool& beyond_actuator_limits) {
  const int nq = core::joint_count(s.model);
  if (auto v = l.boolean("beyond_actuator_limits")) beyond_actuator_limits = *v;
  if (auto v = l.numbers("torque_min_nm", nq, "per joint, N m"))
    s.torque_min_nm = Check{l, "torque_min_nm"}.all_finite(*v, "N m");
  if (auto v = l.numbers("torque_max_nm", nq, "per joint, N m"))
    s.torque_max_nm = Check{l, "torque_max_nm"}.all_finite(*v, "N m");
  for (int j = 0; j < nq; ++j)
    if (!(s.torque_min_nm[static_cast<std::size_t>(j)] < s.torque_max_nm[static_cast<std::size_t>(j)]))
      Check{l, l.find("torque_max_nm") ? "torque_max_nm" : "torque_min_nm"}.fail(
          "joint " + std::to_string(j) + ": expected torque_min_nm < torque_max_nm");
  if (auto v = l.numbers("torque_rate_nmps", nq, "per joint, N m/s; inf: none")) {
    for (double x : *v)
      if (!(x > 0.0))
        Check{l, "torque_rate_nmps"}.fail("expected positive numbers or inf (N m/s), got " + Check::format(x));
    s.torque_rate_limit_nmps = *v;
  }
  if (auto v = l.numbers("joint_min_rad", nq, "per joint, rad; -inf: none")) s.joint_min_rad = *v;
  if (auto v = l.numbers("joint_max_rad", nq, "per joint, rad; inf: none")) s.joint_max_rad = *v;
  if (!s.joint_min_rad.empty() || !s.joint_max_rad.empty()) {
    if (s.joint_min_rad.empty()) s.joint_min_rad.assign(static_cast<std::size_t>(nq), -INFINITY);
    if (s.joint_max_rad.empty()) s.joint_max_rad.assign(static_cast<std::size_t>(nq), INFINITY);
    for (int j = 0; j < nq; ++j)
      if (!(s.joint_min_rad[static_cast<std::size_t>(j)] <= s.joint_max_rad[static_cast<std::size_t>(j)]))
        Check{l, l.find("joint_max_rad") ? "joint_max_rad" : "joint_min_rad"}.fail(
            "joint " + std::to_string(j) + ": expected joint_min_rad <= joint_max_rad");
  }
  l.finish();
}

// [skill.start]
void read_start(TableReader& st, core::SkillSpec& s) {
  const int nq = core::joint_count(s.model);
  if (auto v = st.numbers("q_rad", nq, "per joint, rad")) s.q0_rad = Check{st, "q_rad"}.all_finite(*v, "rad");
  if (auto v = st.numbers("qd_radps", nq, "per joint, rad/s"))
    s.qd0_radps = Check{st, "qd_radps"}.all_finite(*v, "rad/s");
  st.finish();
}

// [skill.model_error]
void read_model_error(TableReader& m, core::World& w) {
  if (auto v = m.number("relative_error", "e, |e| < 1")) {
    if (!(std::fabs(*v) < 1.0))
      Check{m, "relative_error"}.fail("expected a number with |e| < 1, got " + Check::format(*v));
    w.model_error.relative_error = *v;
  }
  if (auto v = m.choice("pattern", kPatternNames)) w.model_error.pattern = static_cast<core::ModelErrorPattern>(*v);
  if (auto v = m.integer("seed", "the random pattern's draw")) {
    if (*v < 0 || *v > 0xffffffffLL)
      Check{m, "seed"}.fail("expected an integer in [0, 4294967295], got " + std::to_string(*v));
    w.model_error.seed = static_cast<unsigned>(*v);
  }
  m.finish();
}

// [skill.observer]
void read_observer(TableReader& o, core::SkillSpec& s) {
  if (auto v = o.boolean("enabled")) s.disturbance_observer = *v;
  if (auto v = o.number("gain", "disturbance estimate gain in (0, 1]")) {
    if (!(*v > 0.0 && *v <= 1.0)) Check{o, "gain"}.fail("expected a number in (0, 1], got " + Check::format(*v));
    s.disturbance_gain = *v;
  }
  o.finish();
}

// [skill.adaptive]
void read_adaptive(TableReader& a, core::SkillSpec& s) {
  core::ParameterEstimatorSettings& e = s.adaptive;
  if (auto v = a.boolean("enabled")) s.adaptive_model = *v;
  if (auto v = a.number("forgetting", "lambda in (0, 1]")) {
    if (!(*v > 0.0 && *v <= 1.0)) Check{a, "forgetting"}.fail("expected a number in (0, 1], got " + Check::format(*v));
    e.forgetting = *v;
  }
  if (auto v = a.number("torque_noise_nm", "N m"))
    e.torque_noise_nm = Check{a, "torque_noise_nm"}.positive_finite(*v, "N m");
  if (auto v = a.number("prior_relative", "prior std per nominal value"))
    e.prior_relative = Check{a, "prior_relative"}.positive_finite(*v, "relative");
  if (auto v = a.boolean("estimate_rotor")) e.estimate_rotor = *v;
  if (auto v = a.boolean("estimate_friction")) e.estimate_friction = *v;
  if (auto v = a.number("min_speed_radps", "rad/s"))
    e.min_speed_radps = Check{a, "min_speed_radps"}.non_negative_finite(*v, "rad/s");
  if (auto v = a.number("max_step_fraction", "per update, in prior stds"))
    e.max_step_fraction = Check{a, "max_step_fraction"}.positive(*v, "prior stds");
  if (auto v = a.number("min_mass_fraction", "of the nominal mass")) {
    if (!(*v > 0.0 && *v < 1.0))
      Check{a, "min_mass_fraction"}.fail("expected a number in (0, 1), got " + Check::format(*v));
    e.min_mass_fraction = *v;
  }
  if (auto v = a.number("fallback_residual_ratio", "estimate residual over nominal")) {
    if (!(*v > 1.0) || !std::isfinite(*v))
      Check{a, "fallback_residual_ratio"}.fail("expected a finite number > 1, got " + Check::format(*v));
    e.fallback_residual_ratio = *v;
  }
  if (auto v = a.integer("fallback_window_updates", "updates the fallback's residuals average over")) {
    if (*v < 1 || *v > 1000000)
      Check{a, "fallback_window_updates"}.fail("expected an integer in [1, 1000000], got " + std::to_string(*v));
    e.fallback_window_updates = static_cast<int>(*v);
  }
  if (auto v = a.integer("warm_up_updates", "updates before a fallback")) {
    if (*v < 0 || *v > 1000000)
      Check{a, "warm_up_updates"}.fail("expected an integer in [0, 1000000], got " + std::to_string(*v));
    e.warm_up_updates = static_cast<int>(*v);
  }
  a.finish();
}

// [skill.qp]
void read_qp(TableReader& q, core::SkillSpec& s) {
  if (auto v = q.integer("max_iterations", "active-set iterations per solve")) {
    if (*v < 1 || *v > 1000000)
      Check{q, "max_iterations"}.fail("expected an integer in [1, 1000000], got " + std::to_string(*v));
    s.qp.max_iterations = static_cast<int>(*v);
  }
  if (auto v = q.number("time_budget_s", "wall-clock budget per solve, s; inf: none"))
    s.qp.time_budget_s = Check{q, "time_budget_s"}.positive(*v, "s");
  if (auto v = q.number("primal_tolerance", "relative"))
    s.qp.primal_tolerance = Check{q, "primal_tolerance"}.positive_finite(*v, "relative");
  if (auto v = q.number("dual_tolerance", "relative"))
    s.qp.dual_tolerance = Check{q, "dual_tolerance"}.positive_finite(*v, "relative");
  if (auto v = q.number("dependency_tolerance", "relative"))
    s.qp.dependency_tolerance = Check{q, "dependency_tolerance"}.positive_finite(*v, "relative");
  if (auto v = q.boolean("compute_kkt_residuals")) s.qp.compute_kkt_residuals = *v;
  q.finish();
}

// [skill.sim]
void read_sim(TableReader& sim, const core::SkillSpec& s, core::World& w) {
  const int nq = core::joint_count(w);
  if (auto v = sim.number("step_s", "integrator step, s")) {
    w.sim_step_s = Check{sim, "step_s"}.positive_finite(*v, "s");
    if (w.sim_step_s > s.period_s)
      Check{sim, "step_s"}.fail("expected at most the control period (" + Check::format(s.period_s) + " s)");
  }
  if (auto v = sim.numbers("viscous_friction_nms", nq, "per joint, N m s/rad"))
    w.viscous_friction_nms = Check{sim, "viscous_friction_nms"}.all_non_negative(*v, "N m s/rad");
  sim.finish();
}

// [skill] arm, tool_link, tool_offset_m: the arm the skill runs on, read
// before the base that is built on it. Returns whether `arm` was given.
bool read_arm(TableReader& t, SystemConfig& config) {
  ArmConfig& a = config.arm;
  const auto arm = t.string("arm", "\"planar2\", \"wam4\" or an arm file (.urdf)");
  const auto tool_link = t.string("tool_link", "a link of the arm file");
  const auto tool_offset = t.numbers("tool_offset_m", 3, "the tool point in tool_link's frame, m");
  if (!arm) {
    if (tool_link) t.fail_at(*t.find("tool_link"), "tool_link", "goes with arm = \"FILE.urdf\"");
    if (tool_offset) t.fail_at(*t.find("tool_offset_m"), "tool_offset_m", "goes with arm = \"FILE.urdf\"");
    return false;
  }
  a.arm = *arm;
  if (*arm == "planar2" || *arm == "wam4") {
    if (tool_link || tool_offset)
      t.fail_at(*t.find(tool_link ? "tool_link" : "tool_offset_m"), tool_link ? "tool_link" : "tool_offset_m",
                "goes with an arm file, not the built-in \"" + *arm + "\"");
    config.world.arm = *arm == "planar2" ? core::ArmKind::kPlanar2 : core::ArmKind::kWam4;
    return true;
  }
  if (arm->empty()) t.fail_at(*t.find("arm"), "arm", "expected \"planar2\", \"wam4\" or an arm file, got \"\"");
  if (tool_offset) a.tool_offset_m = Check{t, "tool_offset_m"}.all_finite(*tool_offset, "m");
  if (tool_link) a.tool_link = *tool_link;
  a.resolved_file = resolve_path(t, *arm);
  UrdfArmOptions options;
  options.tool_link = a.tool_link;
  if (!a.tool_offset_m.empty())
    options.tool_offset_m = core::Vector3(a.tool_offset_m[0], a.tool_offset_m[1], a.tool_offset_m[2]);
  const toml::node& anchor = *t.find("arm");
  try {
    config.world.chain = read_urdf_arm(a.resolved_file, options);
  } catch (const MissingInputError& e) {
    throw MissingInputError(where(t.file(), anchor) + ": " + t.key_path("arm") + ": " + e.what());
  } catch (const ConfigError& e) {
    t.fail_at(anchor, "arm", e.what());
  }
  config.world.arm = core::ArmKind::kChain;
  return true;
}

// [skill.waypoints] of kJointWaypointsBase.
void read_waypoints(TableReader& w, SystemConfig& config) {
  core::JointWaypoints& p = config.waypoints;
  const int nq = core::joint_count(config.world);
  const auto times = w.numbers("time_s", -1, "the waypoints' times, s, increasing");
  if (!times) w.fail_missing("time_s", "time_s = [0.0, 2.0, 4.0] (one per waypoint)");
  const int n = static_cast<int>(times->size());
  const auto poses = w.number_rows("q_rad", nq, "per waypoint, one angle per joint, rad");
  if (!poses)
    w.fail_missing("q_rad", "q_rad = [[...], ...] (one pose of " + std::to_string(nq) + " angles per waypoint)");
  if (static_cast<int>(poses->size()) != n)
    Check{w, "q_rad"}.fail("expected one pose per waypoint (" + std::to_string(n) + "), got " +
                           std::to_string(poses->size()));
  p.times_s = *times;
  p.q_rad = *poses;
  p.noise_std_rad.assign(static_cast<std::size_t>(n), 0.05);
  if (auto v = w.number_or_numbers("noise_std_rad", n, "GP noise std at each waypoint, rad, > 0")) {
    for (double x : *v) Check{w, "noise_std_rad"}.positive_finite(x, "rad");
    p.noise_std_rad = *v;
  }
  if (auto v = w.number("sample_period_s", "the training samples' spacing, s"))
    p.sample_period_s = Check{w, "sample_period_s"}.positive_finite(*v, "s");
  w.finish();
}

// [skill] base (a built-in skill, or one learned from [demonstrations]) and
// [skill.placement], which rebuild the skill and so come before the rest.
void read_base(TableReader& t, SystemConfig& config, TableReader* demonstrations) {
  std::string expected = "the skill to start from, one of";
  for (const auto& n : builtin_config_names()) expected += " \"" + n + "\"";
  expected += std::string(", \"") + kLasaWamBase + "\" (with [demonstrations]), \"" + kDemonstrationsBase +
              "\" (with arm and [demonstrations]) or \"" + kJointWaypointsBase + "\" (with arm and [skill.waypoints])";
  const auto base = t.string("base", expected.c_str());
  if (!base) t.fail_missing("base", "base = \"planar-joint\" (" + expected + ")");
  const bool arm_given = read_arm(t, config);
  // The built-in bases bring their own arm; `arm` may only name it.
  const auto arm_must_be = [&](core::ArmKind arm) {
    if (arm_given && config.world.arm != arm)
      t.fail_at(*t.find("arm"), "arm",
                "base = \"" + *base + "\" runs on the built-in " + core::to_string(arm) +
                    "; an arm of one's own goes with base = \"" + kJointWaypointsBase + "\"");
  };
  auto waypoints = t.table("waypoints");
  if (waypoints && *base != kJointWaypointsBase)
    t.fail_at(*t.find("waypoints"), "waypoints",
              "[skill.waypoints] goes with base = \"" + std::string(kJointWaypointsBase) + "\", not \"" + *base + "\"");
  if (*base == kJointWaypointsBase) {
    if (!arm_given) t.fail_missing("arm", "arm = \"arms/planar2.urdf\" (the arm the waypoints are for)");
    if (demonstrations != nullptr)
      t.fail_at(*t.find("base"), "base",
                "[demonstrations] goes with base = \"" + std::string(kLasaWamBase) + "\" or \"" + kDemonstrationsBase +
                    "\", not \"" + *base + "\"");
    if (!waypoints) t.fail_missing("waypoints", "a table [skill.waypoints] with time_s and q_rad");
    const core::ArmKind kind = config.world.arm;
    core::JointChain chain = std::move(config.world.chain);
    config.world = core::paper_world(kind);
    config.world.chain = std::move(chain);
    read_waypoints(*waypoints, config);
    try {
      config.skill = core::joint_waypoint_skill(config.world, config.waypoints);
    } catch (const core::SetupError& e) {
      t.fail_at(*t.find("waypoints"), "waypoints", e.what());
    }
  } else if (*base == kDemonstrationsBase) {
    if (!arm_given) t.fail_missing("arm", "arm = \"planar2\", \"wam4\" or an arm file (the arm the skill is for)");
    if (demonstrations == nullptr)
      t.fail_at(
          *t.find("base"), "base",
          std::string("\"") + kDemonstrationsBase + "\" is learned from demonstrations: add a [demonstrations] table");
    const core::ArmKind kind = config.world.arm;
    core::JointChain chain = std::move(config.world.chain);
    config.world = core::paper_world(kind);
    config.world.chain = std::move(chain);
    read_demonstration_skill(*demonstrations, config);
  } else if (*base == kLasaWamBase) {
    arm_must_be(core::ArmKind::kWam4);
    if (demonstrations == nullptr)
      t.fail_at(*t.find("base"), "base",
                std::string("\"") + kLasaWamBase + "\" is learned from demonstrations: add a [demonstrations] table");
    read_demonstrations(*demonstrations, config);
  } else {
    if (demonstrations != nullptr)
      t.fail_at(*t.find("base"), "base",
                "[demonstrations] goes with base = \"" + std::string(kLasaWamBase) + "\" or \"" + kDemonstrationsBase +
                    "\", not \"" + *base + "\"");
    const BuiltinSkill* entry = find_builtin_skill(*base);
    if (entry == nullptr) t.fail_at(*t.find("base"), "base", "\"" + *base + "\" is not " + expected);
    arm_must_be(core::ArmKind::kPlanar2);
    config.world = entry->world();
    config.skill = entry->build(config.world);
  }
  config.skill_base = *base;
  // The placement rebuilds the base's path, limits and start, so it comes
  // before every other override.
  if (auto p = t.table("placement")) {
    if (!is_planar_task_base(*base))
      t.fail_at(*t.find("placement"), "placement",
                "[skill.placement] goes with base = \"planar-task\" or \"planar-task-vel100\", not \"" + *base + "\"");
    core::PlanarTaskPlacement& placement = config.placement;
    if (auto v = p->number("scale", "scale of the printed path about the base, > 0"))
      placement.scale = Check{*p, "scale"}.positive_finite(*v, "factor");
    if (auto v = p->number("base_y_m", "the base's y in the printed coordinates, m"))
      placement.base_y_m = Check{*p, "base_y_m"}.finite(*v, "m");
    if (auto v = p->number("base_z_m", "the base's z in the printed coordinates, m"))
      placement.base_z_m = Check{*p, "base_z_m"}.finite(*v, "m");
    p->finish();
    config.skill = core::planar_task_skill(config.skill.velocity_weight, placement, config.world);
  }
}

void read_skill(TableReader& t, SystemConfig& config, TableReader* demonstrations) {
  read_base(t, config, demonstrations);
  core::SkillSpec& s = config.skill;
  const int ny = static_cast<int>(s.outputs.size());

  if (auto v = t.string("name", "the skill's name")) s.name = *v;
  if (auto v = t.integer("horizon", "the MPC horizon N, steps")) {
    if (*v < 1 || *v > core::kMaxHorizon)
      Check{t, "horizon"}.fail("expected an integer in [1, " + std::to_string(core::kMaxHorizon) + "], got " +
                               std::to_string(*v) + " (built: " + core::supported_controller_shapes() + ")");
    // The arm and the outputs come with the base, so the shape is known here.
    if (!core::controller_shape_built(core::joint_count(s.model), static_cast<int>(*v), ny))
      Check{t, "horizon"}.fail("no controller is built for " + core::describe(s.model) +
                               " with N = " + std::to_string(*v) + " and " + std::to_string(ny) +
                               " outputs; built: " + core::supported_controller_shapes());
    s.horizon = static_cast<int>(*v);
  }
  if (auto v = t.number("period_s", "control period, s")) {
    s.period_s = Check{t, "period_s"}.positive_finite(*v, "s");
    if (s.period_s > core::kMaxControlPeriodS)
      Check{t, "period_s"}.fail("expected at most " + Check::format(core::kMaxControlPeriodS) + " s, got " +
                                Check::format(s.period_s));
  }
  if (auto v = t.number("duration_s", "skill length, s"))
    s.duration_s = Check{t, "duration_s"}.positive_finite(*v, "s");
  // Before any step count is rounded to an int.
  if (!(s.duration_s / s.period_s <= core::kMaxSkillSteps))
    Check{t, t.find("duration_s") ? "duration_s" : "period_s"}.fail(
        "duration_s / period_s is " + Check::format(s.duration_s / s.period_s) + " control periods; expected at most " +
        Check::format(core::kMaxSkillSteps));
  if (auto v = t.choice("covariance", kCovarianceNames))
    s.covariance = *v == 0 ? core::HorizonCovariance::kFull : core::HorizonCovariance::kDiagonal;

  if (auto g = t.table("gp")) read_gp(*g, config);
  if (auto o = t.table("outputs")) read_outputs(*o, s);
  if (auto w = t.table("weights")) read_weights(*w, s);
  if (auto l = t.table("limits")) {
    read_limits(*l, s, config.beyond_actuator_limits);
    check_actuator_limits(*l, s, config.beyond_actuator_limits);
  }
  if (auto st = t.table("start")) read_start(*st, s);
  if (auto m = t.table("model_error")) read_model_error(*m, config.world);
  if (auto o = t.table("observer")) read_observer(*o, s);
  if (auto a = t.table("adaptive")) read_adaptive(*a, s);
  if (auto q = t.table("qp")) read_qp(*q, s);
  if (auto sim = t.table("sim")) read_sim(*sim, s, config.world);
  t.finish();
  // A period below the default integrator step (a file that sets period_s
  // and not step_s) integrates once per period rather than overshooting it.
  if (config.world.sim_step_s > s.period_s) config.world.sim_step_s = s.period_s;
  // The controller models the world as the file left it (its model error).
  s.model = core::controller_arm_model(config.world);
}

// A timeout in seconds, capped: a link dead for longer than kMaxTimeoutS
// must not go unnoticed.
double capped_timeout_s(TableReader& t, const char* key, double v) {
  const double s = Check{t, key}.positive_finite(v, "s");
  if (s > kMaxTimeoutS)
    Check{t, key}.fail("expected at most " + Check::format(kMaxTimeoutS) + " s, got " + Check::format(s));
  return s;
}

void read_run(TableReader& t, RunConfig& run, double period_s, int num_joints) {
  auto text = [&](const char* key, std::string& field, const char* expected) {
    if (auto v = t.string(key, expected)) {
      if (v->empty()) Check{t, key}.fail(std::string("expected ") + expected + ", got an empty string");
      field = *v;
    }
  };
  text("lcm_url", run.lcm_url, "an LCM URL such as \"udpm://239.255.76.67:7667?ttl=0\"");
  if (t.find("lcm_url")) {
    const std::string problem = control_lcm_url_problem(run.lcm_url);
    if (!problem.empty()) Check{t, "lcm_url"}.fail(problem);
  }
  text("state_channel", run.state_channel, "a channel name");
  text("command_channel", run.command_channel, "a channel name");
  text("status_channel", run.status_channel, "a channel name");
  if (auto v = t.number("command_timeout_s", "s")) run.command_timeout_s = capped_timeout_s(t, "command_timeout_s", *v);
  if (auto v = t.number("state_timeout_periods", "control periods")) {
    if (!(*v >= 1.0) || !std::isfinite(*v))
      Check{t, "state_timeout_periods"}.fail("expected a finite number >= 1 (control periods), got " +
                                             Check::format(*v));
    if (*v * period_s > kMaxTimeoutS)
      Check{t, "state_timeout_periods"}.fail("expected at most " + Check::format(kMaxTimeoutS) + " s (" +
                                             Check::format(kMaxTimeoutS / period_s) + " periods of " +
                                             Check::format(period_s) + " s), got " + Check::format(*v) + " periods");
    run.state_timeout_periods = *v;
  }
  if (auto v = t.number("hold_damping_nms", "N m s/rad"))
    run.hold_damping_nms = Check{t, "hold_damping_nms"}.non_negative_finite(*v, "N m s/rad");
  if (auto v = t.number("max_abs_position_rad", "rad"))
    run.max_abs_position_rad = Check{t, "max_abs_position_rad"}.positive_finite(*v, "rad");
  if (auto v = t.number("max_abs_velocity_radps", "rad/s"))
    run.max_abs_velocity_radps = Check{t, "max_abs_velocity_radps"}.positive_finite(*v, "rad/s");
  if (auto v = t.number("max_time_jump_s", "s")) run.max_time_jump_s = capped_timeout_s(t, "max_time_jump_s", *v);
  if (auto v = t.booleans("continuous_joints", num_joints)) run.continuous_joints = *v;
  text("key_file", run.key_file, "the bus key's file (gpmpc-keygen writes one)");
  if (!run.key_file.empty()) run.resolved_key_file = resolve_path(t, run.key_file);
  t.finish();
}

SystemConfig read_document(const toml::table& root, const std::string& file) {
  TableReader top(file, root, "");
  SystemConfig config;
  config.source = file;

  const auto version = top.integer("config_version", "the schema version");
  if (!version) top.fail_missing("config_version", "config_version = " + std::to_string(kConfigVersion));
  if (*version != kConfigVersion)
    top.fail_at(
        *top.find("config_version"), "config_version",
        "this program reads version " + std::to_string(kConfigVersion) + ", the file says " + std::to_string(*version));

  auto demonstrations = top.table("demonstrations");
  auto skill = top.table("skill");
  if (!skill) top.fail_missing("skill", "a table [skill] with base = \"planar-joint\"");
  read_skill(*skill, config, demonstrations ? &*demonstrations : nullptr);

  if (auto run = top.table("run"))
    read_run(*run, config.run, config.skill.period_s, static_cast<int>(config.skill.q0_rad.size()));
  top.finish();

  try {
    core::validate(config.skill);
  } catch (const core::SetupError& e) {
    throw ConfigError(file + ": [skill] is not valid: " + e.what());
  }
  config.warnings = config_warnings(config.world, config.skill);
  return config;
}

SystemConfig parse_text(const std::string& text, const std::string& source_name) {
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    const auto& begin = e.source().begin;
    throw ConfigError(source_name + ":" + std::to_string(begin.line) + ":" + std::to_string(begin.column) +
                      ": not valid TOML: " + std::string(e.description()));
  }
  return read_document(root, source_name);
}

}  // namespace

std::string control_lcm_url_problem(const std::string& url) {
  for (const char* scheme : {"udpm://", "memq://"})
    if (url.rfind(scheme, 0) == 0) return {};
  return "expected a udpm:// or memq:// URL, got \"" + url +
         "\" (the arm is driven over UDP multicast, or in process; replay a log with lcm-logplayer)";
}

SystemConfig parse_config(const std::string& toml_text, const std::string& source_name) {
  return parse_text(toml_text, source_name);
}

SystemConfig load_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ConfigError(path + ": cannot open the configuration file (missing or unreadable); expected a TOML file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": cannot read the configuration file");
  return parse_text(text.str(), path);
}

}  // namespace gpmpc::setup
