// Reading a sweep file: its own keys checked like the configuration's
// (type, known name, file and line in every message), then every run's
// configuration built from the base and read by the configuration's reader.
#include <cctype>
#include <cstdint>
#include <fstream>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/setup/sweep.hpp"
#include "toml_text.hpp"

namespace gpmpc::setup {
namespace {

namespace fs = std::filesystem;

constexpr const char* kBuiltinPrefix = "builtin:";

std::string at(const fs::path& file, const toml::node& node) {
  const auto line = node.source().begin.line;
  return line == 0 ? file.string() : file.string() + ":" + std::to_string(line);
}

[[noreturn]] void fail(const fs::path& file, const toml::node& node, const std::string& key,
                       const std::string& problem) {
  throw ConfigError(at(file, node) + ": " + key + ": " + problem);
}

void refuse_unknown_keys(const fs::path& file, const toml::table& table, const std::string& place,
                         const std::set<std::string>& known) {
  for (const auto& [key, node] : table) {
    if (known.count(std::string(key.str())) != 0) continue;
    std::string expected;
    for (const auto& k : known) expected += (expected.empty() ? "" : ", ") + k;
    fail(file, node, place.empty() ? std::string(key.str()) : place + "." + std::string(key.str()),
         "unknown key; expected one of: " + expected);
  }
}

const std::string& required_string(const fs::path& file, const toml::table& table, const std::string& place,
                                   const std::string& key, const char* expected) {
  const toml::node* node = table.get(key);
  if (node == nullptr)
    throw ConfigError(at(file, table) + ": missing key " + place + "." + key + "; expected " + expected);
  if (!node->is_string()) fail(file, *node, place + "." + key, std::string("expected ") + expected + " (a string)");
  return node->as_string()->get();
}

// A value as the run ids and the tables show it: strings as they are,
// numbers in their shortest exact form, arrays as [a, b].
std::string label_of(const toml::node& value) {
  if (const auto* s = value.as_string()) return s->get();
  if (const auto* d = value.as_floating_point()) return format_double(d->get());
  if (const auto* i = value.as_integer()) return std::to_string(i->get());
  if (const auto* b = value.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* a = value.as_array()) {
    std::string out = "[";
    for (std::size_t k = 0; k < a->size(); ++k) out += (k ? ", " : "") + label_of(*a->get(k));
    return out + "]";
  }
  std::ostringstream out;
  value.visit([&](const auto& v) { out << v; });
  return out.str();
}

// Writes value at the dotted key of root, making the tables on the way;
// a key on the way that holds a value (not a table) is an error.
void assign(toml::table& root, const std::string& dotted, const toml::node& value, const fs::path& file,
            const toml::node& where_node) {
  toml::table* table = &root;
  std::size_t begin = 0;
  for (;;) {
    const std::size_t dot = dotted.find('.', begin);
    const std::string part = dotted.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin);
    if (part.empty()) fail(file, where_node, "key", "\"" + dotted + "\" is not a dotted configuration key");
    if (dot == std::string::npos) {
      table->insert_or_assign(part, value);
      return;
    }
    toml::node* next = table->get(part);
    if (next == nullptr) next = &table->insert_or_assign(part, toml::table{}).first->second;
    if (!next->is_table())
      fail(file, where_node, "key", "\"" + dotted + "\": " + part + " is a value in the base, not a table");
    table = next->as_table();
    begin = dot + 1;
  }
}

// Merges every key of overrides into root, table into table.
void merge(toml::table& root, const toml::table& overrides) {
  for (const auto& [key, node] : overrides) {
    toml::node* mine = root.get(key.str());
    if (node.is_table() && mine != nullptr && mine->is_table())
      merge(*mine->as_table(), *node.as_table());
    else
      root.insert_or_assign(key.str(), node);
  }
}

// A file a configuration names relative to its own folder (a demonstration
// file, an arm file, the bus key's file), made absolute: the run's
// configuration lives in the run's own folder.
void anchor_file_key(toml::table& root, const char* key, const fs::path& folder) {
  toml::node* file = root.at_path(key).node();
  if (file == nullptr || !file->is_string()) return;
  const fs::path path(file->as_string()->get());
  if (!path.empty() && path.is_relative()) *file->as_string() = fs::absolute(folder / path).lexically_normal().string();
}

void anchor_relative_files(toml::table& root, const fs::path& folder) {
  anchor_file_key(root, "demonstrations.file", folder);
  anchor_file_key(root, "run.key_file", folder);
  // [skill] arm names a built-in arm or an arm file.
  const toml::node* arm = root.at_path("skill.arm").node();
  if (arm != nullptr && arm->is_string() && arm->value_or(std::string()) != "planar2" &&
      arm->value_or(std::string()) != "wam4")
    anchor_file_key(root, "skill.arm", folder);
}

// The gpmpc-experiment subcommand that runs a configuration of a base
// (SweepRun::experiment): "lasa" for the LASA base, a planar base's own
// name, kOwnConfigExperiment for every other base (run without a
// subcommand, which reads the base from the configuration).
std::string experiment_of_base(const std::string& base) {
  if (base == kLasaWamBase) return "lasa";
  if (find_builtin_skill(base) != nullptr) return base;
  return kOwnConfigExperiment;
}

toml::table parse_file(const fs::path& file, const char* what) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ConfigError(file.string() + ": cannot open the " + what + " (missing or unreadable)");
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return toml::parse(text.str(), file.string());
  } catch (const toml::parse_error& e) {
    const auto& begin = e.source().begin;
    throw ConfigError(file.string() + ":" + std::to_string(begin.line) + ":" + std::to_string(begin.column) +
                      ": not valid TOML: " + std::string(e.description()));
  }
}

struct AxisValues {
  SweepAxis axis;
  std::vector<toml::node_view<const toml::node>> values;  // into the sweep's document
  std::vector<toml::table> owned;                         // every_lasa_shape: values made here
  const toml::node* anchor = nullptr;
};

AxisValues read_axis(const fs::path& file, const toml::table& table, std::size_t index) {
  const std::string place = "axis[" + std::to_string(index) + "]";
  refuse_unknown_keys(file, table, place, {"name", "key", "values", "labels", "every_lasa_shape"});
  AxisValues a;
  a.anchor = &table;
  a.axis.line = static_cast<int>(table.source().begin.line);
  a.axis.key = required_string(file, table, place, "key", "a configuration key, e.g. \"skill.weights.velocity\"");
  if (a.axis.key == "config_version")
    fail(file, *table.get("key"), place + ".key", "config_version is not a setting to sweep");
  a.axis.name = a.axis.key.substr(a.axis.key.rfind('.') + 1);
  if (const toml::node* name = table.get("name")) {
    if (!name->is_string() || name->as_string()->get().empty())
      fail(file, *name, place + ".name", "expected a non-empty string");
    a.axis.name = name->as_string()->get();
  }
  for (unsigned char c : a.axis.name)
    if (!std::isalnum(c) && c != '_' && c != '-' && c != '.')
      fail(file, table.get("name") ? *table.get("name") : table, place + ".name",
           "\"" + a.axis.name + "\": an axis name builds the run ids, so it holds letters, digits and \"_-.\" only" +
               (table.get("name") ? "" : "; give the axis a name"));

  const toml::node* values = table.get("values");
  const toml::node* every = table.get("every_lasa_shape");
  if ((values != nullptr) == (every != nullptr))
    throw ConfigError(at(file, table) + ": " + place + ": give values = [...] or every_lasa_shape = true, one of them");
  if (every != nullptr) {
    if (!every->is_boolean() || !every->as_boolean()->get())
      fail(file, *every, place + ".every_lasa_shape", "expected true");
    if (a.axis.key != "demonstrations.lasa_shape")
      fail(file, *every, place + ".every_lasa_shape", "goes with key = \"demonstrations.lasa_shape\"");
    const fs::path dir = default_lasa_directory();
    if (!fs::is_directory(dir))
      fail(file, *every, place + ".every_lasa_shape",
           "the LASA dataset is not at " + dir.string() + " (set GPMPC_LASA_DIR)");
    for (const auto& shape : lasa_shapes(dir)) {
      toml::table holder;
      holder.insert("v", shape);
      a.owned.push_back(std::move(holder));
    }
    if (a.owned.empty()) fail(file, *every, place + ".every_lasa_shape", "no .mat file in " + dir.string());
    for (const auto& holder : a.owned) a.values.push_back(toml::node_view<const toml::node>(holder.get("v")));
  } else {
    const toml::array* array = values->as_array();
    if (array == nullptr || array->empty()) fail(file, *values, place + ".values", "expected a non-empty array");
    for (const toml::node& v : *array) a.values.push_back(toml::node_view<const toml::node>(&v));
  }
  for (const auto& v : a.values) a.axis.labels.push_back(label_of(*v.node()));
  if (const toml::node* labels = table.get("labels")) {
    const toml::array* array = labels->as_array();
    if (array == nullptr || array->size() != a.values.size())
      fail(file, *labels, place + ".labels",
           "expected an array of " + std::to_string(a.values.size()) + " strings, one per value");
    for (std::size_t i = 0; i < array->size(); ++i) {
      const toml::node& l = *array->get(i);
      if (!l.is_string() || l.as_string()->get().empty())
        fail(file, l, place + ".labels", "expected non-empty strings");
      a.axis.labels[i] = l.as_string()->get();
    }
  }
  std::set<std::string> seen;
  for (const auto& label : a.axis.labels)
    if (!seen.insert(sweep_label_for_id(label)).second)
      fail(file, *values, place + ".values",
           "two values give the label \"" + sweep_label_for_id(label) + "\" in the run ids; give labels = [...]");
  return a;
}

}  // namespace

std::string sweep_label_for_id(const std::string& label) {
  std::string out;
  for (unsigned char c : label) {
    const bool kept =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '-' || c == '_';
    out += kept ? static_cast<char>(c) : '_';
  }
  return out;
}

Sweep load_sweep(const fs::path& file) {
  const toml::table root = parse_file(file, "sweep file");
  refuse_unknown_keys(file, root, "", {"sweep_version", "sweep", "set", "axis"});
  Sweep sweep;
  sweep.file = file;

  const toml::node* version = root.get("sweep_version");
  if (version == nullptr)
    throw ConfigError(file.string() +
                      ": missing key sweep_version; expected sweep_version = " + std::to_string(kSweepVersion));
  if (!version->is_integer() || version->as_integer()->get() != kSweepVersion)
    fail(file, *version, "sweep_version", "this program reads version " + std::to_string(kSweepVersion));

  const toml::node* header_node = root.get("sweep");
  if (header_node == nullptr || !header_node->is_table())
    throw ConfigError(file.string() + ": missing table [sweep] with base = \"CONFIG.toml\" or \"builtin:<skill>\"");
  const toml::table& header = *header_node->as_table();
  refuse_unknown_keys(file, header, "sweep", {"name", "base"});
  sweep.name = file.stem().string();
  if (const toml::node* name = header.get("name")) {
    if (!name->is_string() || name->as_string()->get().empty())
      fail(file, *name, "sweep.name", "expected a non-empty string");
    sweep.name = name->as_string()->get();
    // It names the default output folder, out/sweeps/<name>.
    if (sweep.name != sweep_label_for_id(sweep.name) || sweep.name == "." || sweep.name == "..")
      fail(file, *name, "sweep.name", "\"" + sweep.name + "\" names a folder: letters, digits and \"_-.\" only");
  }
  sweep.base = required_string(file, header, "sweep", "base", "a configuration file or \"builtin:<skill>\"");

  // The base document: a file's text (its relative demonstration, arm
  // and key files anchored at its own folder), or the smallest file
  // naming a built-in.
  const fs::path folder = file.parent_path();
  toml::table base;
  if (sweep.base.rfind(kBuiltinPrefix, 0) == 0) {
    const std::string skill = sweep.base.substr(std::string(kBuiltinPrefix).size());
    if (skill.empty()) fail(file, *header.get("base"), "sweep.base", "expected \"builtin:<skill>\"");
    base.insert("config_version", kConfigVersion);
    base.insert("skill", toml::table{{"base", skill}});
  } else {
    const fs::path base_file = folder / sweep.base;
    if (!fs::is_regular_file(base_file))
      fail(file, *header.get("base"), "sweep.base", "no configuration file " + base_file.string());
    base = parse_file(base_file, "configuration file");
    anchor_relative_files(base, base_file.parent_path());
  }
  if (const toml::node* set = root.get("set")) {
    if (!set->is_table()) fail(file, *set, "set", "expected a table [set] of configuration keys");
    merge(base, *set->as_table());
  }

  std::vector<AxisValues> axes;
  if (const toml::node* list = root.get("axis")) {
    const toml::array* array = list->as_array();
    if (array == nullptr || !array->is_array_of_tables()) fail(file, *list, "axis", "expected [[axis]] tables");
    for (std::size_t i = 0; i < array->size(); ++i) axes.push_back(read_axis(file, *array->get(i)->as_table(), i + 1));
  }
  std::set<std::string> names, keys;
  for (const auto& a : axes) {
    if (!names.insert(a.axis.name).second)
      fail(file, *a.anchor, "axis.name", "two axes are called \"" + a.axis.name + "\"; give one a name");
    if (!keys.insert(a.axis.key).second) fail(file, *a.anchor, "axis.key", "two axes set " + a.axis.key);
    sweep.axes.push_back(a.axis);
  }

  // The Cartesian product, the first axis varying slowest.
  std::vector<std::size_t> pick(axes.size(), 0);
  std::set<std::string> ids;
  for (;;) {
    SweepRun run;
    toml::table doc = base;
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const AxisValues& a = axes[i];
      assign(doc, a.axis.key, *a.values[pick[i]].node(), file, *a.anchor);
      const std::string& label = a.axis.labels[pick[i]];
      run.axis_labels.emplace_back(a.axis.name, label);
      run.id += (i ? "+" : "") + a.axis.name + "-" + sweep_label_for_id(label);
    }
    if (axes.empty()) run.id = "base";
    // The base's files are absolute already; one [set] or an axis wrote is
    // relative to the sweep file.
    anchor_relative_files(doc, folder);
    std::ostringstream text;
    text << "# " << sweep.name << ", run " << run.id << ": the configuration of " << sweep.base
         << " with the sweep's values (" << file.filename().string() << ")\n";
    text << toml::toml_formatter(doc) << '\n';
    run.config_toml = text.str();

    const std::string source = sweep.name + "/" + run.id + "/config.toml";
    try {
      const SystemConfig config = parse_config(run.config_toml, source);
      run.experiment = experiment_of_base(config.skill_base);
    } catch (const MissingInputError& e) {
      // A missing demonstration or arm file: the base is as written.
      run.problem = e.what();
      const toml::node* base_key = doc.at_path("skill.base").node();
      run.experiment = experiment_of_base(base_key != nullptr ? base_key->value_or(std::string()) : std::string());
    } catch (const ConfigError& e) {
      // Point at the axis whose key the reader names, or the longest part
      // of it (a misspelt table is named without the rest of the key).
      const AxisValues* culprit = nullptr;
      std::size_t matched = 0;
      const std::string what = e.what();
      for (const auto& a : axes)
        for (std::string prefix = a.axis.key; prefix.find('.') != std::string::npos;
             prefix = prefix.substr(0, prefix.rfind('.')))
          if (prefix.size() > matched && what.find(prefix) != std::string::npos) {
            culprit = &a;
            matched = prefix.size();
          }
      for (const auto& a : axes)  // a key of one part ("name") only as a whole
        if (a.axis.key.find('.') == std::string::npos && matched == 0 && what.find(a.axis.key) != std::string::npos)
          culprit = &a;
      const std::string where = culprit ? at(file, *culprit->anchor) + ": axis " + culprit->axis.name : file.string();
      throw ConfigError(where + ": run " + run.id + " is not a valid configuration: " + what);
    }
    if (!ids.insert(run.id).second) throw ConfigError(file.string() + ": two runs have the id " + run.id);
    sweep.runs.push_back(std::move(run));

    std::size_t i = axes.size();
    while (i > 0) {
      --i;
      if (++pick[i] < axes[i].values.size()) break;
      pick[i] = 0;
      if (i == 0) return sweep;
    }
    if (axes.empty()) return sweep;
  }
}

}  // namespace gpmpc::setup
