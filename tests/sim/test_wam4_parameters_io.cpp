// The wam4.json loader gives exactly the built-in WAM parameters for every
// choice, and its errors name the file and the key.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/sim/wam4_parameters_io.hpp"

namespace {

using gpmpc::core::Wam4Options;
using gpmpc::core::Wam4ProductsOfInertia;
using gpmpc::core::Wam4RotorInertia;
using gpmpc::core::Wam4Tool;

const std::string kWam4Json = std::string(GPMPC_SHARED_DIR) + "/reference/wam4.json";

void require_equal(const gpmpc::core::SerialArmParameters<4>& a, const gpmpc::core::SerialArmParameters<4>& b) {
  for (std::size_t i = 0; i < 4; ++i) {
    CAPTURE(i);
    CHECK(a.dh[i].a_m == b.dh[i].a_m);
    CHECK(a.dh[i].alpha_rad == b.dh[i].alpha_rad);
    CHECK(a.dh[i].d_m == b.dh[i].d_m);
    CHECK(a.dh[i].theta_offset_rad == b.dh[i].theta_offset_rad);
    CHECK(a.links[i].mass_kg == b.links[i].mass_kg);
    CHECK(a.links[i].com_m == b.links[i].com_m);
    CHECK(a.links[i].inertia_com_kgm2 == b.links[i].inertia_com_kgm2);
  }
  CHECK(a.rotor_inertia_kgm2 == b.rotor_inertia_kgm2);
  CHECK(a.tool_point_m == b.tool_point_m);
  CHECK(a.base_rotation == b.base_rotation);
  CHECK(a.base_position_m == b.base_position_m);
  CHECK(a.gravity_mps2 == b.gravity_mps2);
}

// Writes a modified copy of wam4.json and returns its path.
template <class Edit>
std::string write_modified_copy(const std::string& name, Edit edit) {
  std::ifstream in(kWam4Json);
  nlohmann::json document = nlohmann::json::parse(in);
  edit(document);
  const std::string path =
      (std::filesystem::temp_directory_path() /
       ("gpmpc_test_" + name + "_" + std::to_string(::getpid()) + ".json"))  // one per process: builds run side by side
          .string();
  std::ofstream(path) << document.dump();
  return path;
}

std::string load_error(const std::string& path) {
  try {
    gpmpc::sim::load_wam4_parameters(path);
  } catch (const gpmpc::core::SetupError& error) {
    return error.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("wam4.json loads to the built-in WAM parameters for every choice", "[sim][wam]") {
  const auto products = GENERATE(Wam4ProductsOfInertia::kPhysicalTensor, Wam4ProductsOfInertia::kAsPrintedLibbarrett);
  const auto tool = GENERATE(Wam4Tool::kBarrettManual, Wam4Tool::kLibbarrettToolplate);
  const auto rotor = GENERATE(Wam4RotorInertia::kNone, Wam4RotorInertia::kReflectedDiagonal);
  Wam4Options options;
  options.products_of_inertia = products;
  options.tool = tool;
  options.rotor_inertia = rotor;
  CAPTURE(to_string(products), to_string(tool), to_string(rotor));
  require_equal(gpmpc::sim::load_wam4_parameters(kWam4Json, options), gpmpc::core::wam4_parameters(options));
}

TEST_CASE("wam4.json loader errors name the file and the key", "[sim][wam]") {
  SECTION("missing file") {
    const std::string message = load_error("/nonexistent/wam4.json");
    CHECK_THAT(message, Catch::Contains("/nonexistent/wam4.json"));
  }
  SECTION("missing key") {
    const std::string path =
        write_modified_copy("missing_mass", [](nlohmann::json& d) { d["links"][2].erase("mass"); });
    const std::string message = load_error(path);
    CHECK_THAT(message, Catch::Contains(path) && Catch::Contains("links[2].mass") && Catch::Contains("missing"));
    std::remove(path.c_str());
  }
  SECTION("wrong type") {
    const std::string path =
        write_modified_copy("string_alpha", [](nlohmann::json& d) { d["dh"][1]["alpha"] = "pi/2"; });
    const std::string message = load_error(path);
    CHECK_THAT(message, Catch::Contains("dh[1].alpha") && Catch::Contains("expected a number"));
    std::remove(path.c_str());
  }
  SECTION("short tensor") {
    const std::string path =
        write_modified_copy("short_tensor", [](nlohmann::json& d) { d["links"][0]["inertia_tensor_com"][1].erase(2); });
    const std::string message = load_error(path);
    CHECK_THAT(message, Catch::Contains("links[0].inertia_tensor_com[1]"));
    std::remove(path.c_str());
  }
  SECTION("unphysical values") {
    const std::string path =
        write_modified_copy("negative_mass", [](nlohmann::json& d) { d["links"][3]["mass"] = -1.0; });
    const std::string message = load_error(path);
    CHECK_THAT(message, Catch::Contains("link 4") && Catch::Contains("mass"));
    std::remove(path.c_str());
  }
}
