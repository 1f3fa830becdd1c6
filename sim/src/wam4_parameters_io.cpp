#include "gpmpc/sim/wam4_parameters_io.hpp"

#include <cmath>
#include <fstream>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::sim {
namespace {

using nlohmann::json;

// Walks the document, remembering the key path for error messages.
class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    throw core::SetupError("wam4 parameters " + path_ + ": key '" + key + "': " + problem);
  }

  const json& member(const json& object, const std::string& parent, const std::string& name) const {
    const std::string key = parent.empty() ? name : parent + "." + name;
    if (!object.is_object()) fail(parent, "expected an object");
    const auto it = object.find(name);
    if (it == object.end()) fail(key, "missing");
    return *it;
  }

  const json& element(const json& array, const std::string& key, std::size_t index, std::size_t expected_size) const {
    if (!array.is_array() || array.size() != expected_size)
      fail(key, "expected an array of " + std::to_string(expected_size));
    return array[index];
  }

  double number(const json& value, const std::string& key) const {
    if (!value.is_number()) fail(key, "expected a number");
    const double x = value.get<double>();
    if (!std::isfinite(x)) fail(key, "not finite");
    return x;
  }

  double number(const json& object, const std::string& parent, const std::string& name) const {
    return number(member(object, parent, name), parent + "." + name);
  }

  core::Vector3 vector3(const json& value, const std::string& key) const {
    core::Vector3 v;
    for (std::size_t i = 0; i < 3; ++i)
      v(static_cast<Eigen::Index>(i)) = number(element(value, key, i, 3), key + "[" + std::to_string(i) + "]");
    return v;
  }

  core::Matrix3 matrix3(const json& value, const std::string& key) const {
    core::Matrix3 m;
    for (std::size_t r = 0; r < 3; ++r) {
      const std::string row_key = key + "[" + std::to_string(r) + "]";
      const json& row = element(value, key, r, 3);
      for (std::size_t c = 0; c < 3; ++c)
        m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) =
            number(element(row, row_key, c, 3), row_key + "[" + std::to_string(c) + "]");
    }
    return m;
  }

 private:
  std::string path_;
};

}  // namespace

core::SerialArmParameters<core::kWam4Joints> load_wam4_parameters(const std::string& path,
                                                                  const core::Wam4Options& options) {
  const Reader reader(path);
  std::ifstream file(path);
  if (!file) throw core::SetupError("wam4 parameters " + path + ": cannot open the file");
  json document;
  try {
    document = json::parse(file);
  } catch (const json::parse_error& error) {
    throw core::SetupError("wam4 parameters " + path + ": invalid JSON: " + error.what());
  }

  const json& format = reader.member(document, "", "format");
  if (!format.is_string() || format.get<std::string>() != "wam4-params 1")
    reader.fail("format", "expected \"wam4-params 1\"");

  constexpr std::size_t kJoints = static_cast<std::size_t>(core::kWam4Joints);
  core::SerialArmParameters<core::kWam4Joints> p;

  const json& dh = reader.member(document, "", "dh");
  for (std::size_t i = 0; i < kJoints; ++i) {
    const std::string key = "dh[" + std::to_string(i) + "]";
    const json& row = reader.element(dh, "dh", i, kJoints);
    p.dh[i].a_m = reader.number(row, key, "a");
    p.dh[i].alpha_rad = reader.number(row, key, "alpha");
    p.dh[i].d_m = reader.number(row, key, "d");
    p.dh[i].theta_offset_rad = reader.number(row, key, "theta_offset");
  }

  const bool physical = options.products_of_inertia == core::Wam4ProductsOfInertia::kPhysicalTensor;
  const char* tensor_name = physical ? "inertia_tensor_com" : "inertia_tensor_com_as_in_libbarrett";
  const json& links = reader.member(document, "", "links");
  for (std::size_t i = 0; i < kJoints; ++i) {
    const std::string key = "links[" + std::to_string(i) + "]";
    const json& link = reader.element(links, "links", i, kJoints);
    p.links[i].mass_kg = reader.number(link, key, "mass");
    p.links[i].com_m = reader.vector3(reader.member(link, key, "com"), key + ".com");
    p.links[i].inertia_com_kgm2 = reader.matrix3(reader.member(link, key, tensor_name), key + "." + tensor_name);
  }

  // The tool point is the origin of the fixed tool transform
  // Rz(theta) Tz(d) Tx(a) Rx(alpha) after frame 4.
  const json& tool = reader.member(document, "", "tool");
  const double tool_a = reader.number(tool, "tool", "a");
  const double tool_theta = reader.number(tool, "tool", "theta");
  double tool_d = reader.number(tool, "tool", "d");
  if (options.tool == core::Wam4Tool::kLibbarrettToolplate) {
    const json& alternatives = reader.member(tool, "tool", "alternatives");
    tool_d = reader.number(alternatives, "tool.alternatives", "libbarrett_toolplate_d");
  }
  p.tool_point_m = core::Vector3(tool_a * std::cos(tool_theta), tool_a * std::sin(tool_theta), tool_d);

  if (options.rotor_inertia == core::Wam4RotorInertia::kReflectedDiagonal) {
    const std::string key = "transmission.rotor_inertia_joint_space_diagonal";
    const json& transmission = reader.member(document, "", "transmission");
    const json& rotor = reader.member(transmission, "transmission", "rotor_inertia_joint_space_diagonal");
    for (std::size_t i = 0; i < kJoints; ++i)
      p.rotor_inertia_kgm2(static_cast<Eigen::Index>(i)) =
          reader.number(reader.element(rotor, key, i, kJoints), key + "[" + std::to_string(i) + "]");
  }

  const json& conventions = reader.member(document, "", "conventions");
  p.gravity_mps2 = reader.vector3(reader.member(conventions, "conventions", "gravity_vector_in_frame0"),
                                  "conventions.gravity_vector_in_frame0");

  const core::ParameterCheck check = core::check_parameters(p);
  if (!check.ok()) throw core::SetupError("wam4 parameters " + path + ": " + core::describe(check));
  return p;
}

}  // namespace gpmpc::sim
