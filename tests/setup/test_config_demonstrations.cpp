// Configurations of base = "demonstrations" ([demonstrations] space, units,
// floors, plane), [skill] name, and [skill.gp] fit: what they load as, their
// errors (file, line, key), and their round trip through to_toml.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/setup/config.hpp"

namespace fs = std::filesystem;
namespace core = gpmpc::core;
using Catch::Matchers::Contains;
using gpmpc::setup::ConfigError;
using gpmpc::setup::load_config;
using gpmpc::setup::parse_config;
using gpmpc::setup::SystemConfig;
using gpmpc::setup::to_toml;

namespace {

const std::string kOwnSkill = GPMPC_OWN_SKILL_DIR;

// Text parsed as if it were a file in docs/own-skill (beside the example CSVs).
SystemConfig parse_beside_examples(const std::string& text) { return parse_config(text, kOwnSkill + "/test.toml"); }

std::string error_of(const std::string& text) {
  try {
    parse_beside_examples(text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

const std::string kReachHead =
    "config_version = 1\n"
    "[skill]\n"
    "base = \"demonstrations\"\n"
    "arm = \"planar2\"\n"
    "[demonstrations]\n"
    "file = \"reach-demos.csv\"\n";

const std::string kTraceHead =
    "config_version = 1\n"
    "[skill]\n"
    "base = \"demonstrations\"\n"
    "arm = \"wam4\"\n"
    "[demonstrations]\n"
    "file = \"trace-demos.csv\"\n"
    "space = \"task\"\n"
    "position_unit = \"mm\"\n";

// The text after the first line (which names the source).
std::string body(const std::string& toml) { return toml.substr(toml.find('\n')); }

void check_round_trip(const SystemConfig& config) {
  const std::string text = to_toml(config);
  const SystemConfig again = parse_config(text, "/elsewhere/printed.toml");
  CHECK(body(to_toml(again)) == body(text));
  REQUIRE(again.skill.outputs.size() == config.skill.outputs.size());
  for (std::size_t i = 0; i < config.skill.outputs.size(); ++i) {
    CHECK(again.skill.outputs[i].training.targets == config.skill.outputs[i].training.targets);
    CHECK(again.skill.outputs[i].training.noise_variances == config.skill.outputs[i].training.noise_variances);
    CHECK(again.skill.outputs[i].gp.sigma_f == config.skill.outputs[i].gp.sigma_f);
    CHECK(again.skill.outputs[i].gp.length_scale_s == config.skill.outputs[i].gp.length_scale_s);
  }
  CHECK(again.skill.q0_rad == config.skill.q0_rad);
  CHECK(again.skill.name == config.skill.name);
}

}  // namespace

TEST_CASE("the example reach.toml: a joint-space skill of the planar arm", "[config][lasa]") {
  const SystemConfig config = load_config(kOwnSkill + "/reach.toml");
  CHECK(config.skill_base == "demonstrations");
  CHECK_FALSE(config.from_demonstrations);  // that flag means the LASA skill
  CHECK(config.skill.name == "reach");
  CHECK(config.world.arm == core::ArmKind::kPlanar2);
  CHECK(config.skill.space == core::TrackingSpace::kJoint);
  REQUIRE(config.skill.outputs.size() == 2);
  CHECK(config.demonstrations.settings.noise_floor_std == std::vector<double>{0.005, 0.005});
  for (const auto& o : config.skill.outputs)
    for (double v : o.training.noise_variances) CHECK(v >= 0.005 * 0.005);
  CHECK(config.skill.q0_rad[0] == config.skill.outputs[0].training.targets[0]);
  CHECK(config.skill.duration_s == Approx(3.6 + 1.0));  // the demos' mean duration (3.0 to 4.2 s) plus 1 s
  check_round_trip(config);
  CHECK(core::make_skill_controller(config.skill)->num_joints() == 2);
}

TEST_CASE("the example trace.toml: 2-D task space on the planar arm's y-z plane", "[config][lasa]") {
  const SystemConfig config = load_config(kOwnSkill + "/trace.toml");
  CHECK(config.skill.space == core::TrackingSpace::kTask);
  CHECK(config.skill.task_rows == std::vector<int>{1, 2});
  REQUIRE(config.skill.outputs.size() == 2);
  CHECK(config.demonstrations.settings.task_scale_m_per_unit == 1e-3);
  CHECK(config.demonstrations.coordinates == 2);
  CHECK(config.demonstrations.alignment == core::TimeAlignment::kDynamicTimeWarping);
  // The arc (150 mm by 100 mm about the drawing's origin at y 0.55, z 0.35).
  for (double y : config.skill.outputs[0].training.targets) CHECK((y > 0.35 && y < 0.75));
  for (double z : config.skill.outputs[1].training.targets) CHECK((z > 0.2 && z < 0.5));
  check_round_trip(config);
}

TEST_CASE("the same 2-D demonstrations on a tilted plane in the WAM's workspace", "[config][lasa]") {
  const SystemConfig config = parse_beside_examples(kTraceHead +
                                                    "plane_origin_m = [0.5, 0.0, 0.1]\n"
                                                    "plane_axis_x = [0.0, 1.0, 0.0]\n"
                                                    "plane_axis_y = [0.6, 0.0, 0.8]\n"
                                                    "normal_std_m = 0.002\n"
                                                    "noise_floor = [0.001, 0.002, 0.003]\n");
  CHECK(config.skill.task_rows == std::vector<int>{0, 1, 2});
  // The shortest horizon the build has for 4 joints and 3 outputs.
  int shortest = 0;
  for (const gpmpc::core::ControllerShape& shape : gpmpc::core::built_controller_shapes())
    if (shape.joints == 4 && shape.outputs == 3 && (shortest == 0 || shape.horizon < shortest))
      shortest = shape.horizon;
  CHECK(config.skill.horizon == shortest);
  CHECK(config.skill.name == "trace-demos");  // the file's stem by default
  CHECK(config.demonstrations.settings.normal_std_m == 0.002);
  check_round_trip(config);
}

TEST_CASE("[skill] name names the skill, also of base lasa-wam4", "[config][lasa]") {
  CHECK(parse_beside_examples(kReachHead + "space = \"joint\"\n").skill.name == "reach-demos");
  const auto named = parse_beside_examples(
      "config_version = 1\n[skill]\nbase = \"demonstrations\"\narm = \"planar2\"\nname = \"mine\"\n"
      "[demonstrations]\nfile = \"reach-demos.csv\"\nspace = \"joint\"\n");
  CHECK(named.skill.name == "mine");
  CHECK_THAT(to_toml(named), Contains("name = \"mine\""));

  // lasa-wam4 from a CSV of its own (2-D, dataset units).
  const fs::path dir = fs::temp_directory_path() / ("gpmpc-demo-name-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {
    std::ofstream csv(dir / "arc.csv");
    csv << "demo,time_s,x,y\n";
    for (int d = 0; d < 3; ++d)
      for (int k = 0; k <= 40; ++k) {
        const double s = 1.0 - k / 40.0;
        csv << d << ',' << 0.05 * k * (1.0 + 0.1 * d) << ',' << -20.0 * s << ',' << 5.0 * std::sin(3.0 * s) + d << '\n';
      }
  }
  const std::string lasa =
      "config_version = 1\n[skill]\nbase = \"lasa-wam4\"\nname = \"my-arc\"\n"
      "[demonstrations]\nfile = \"arc.csv\"\n";
  const SystemConfig config = parse_config(lasa, (dir / "arc.toml").string());
  CHECK(config.skill.name == "my-arc");
  const SystemConfig again = parse_config(to_toml(config), (dir / "printed.toml").string());
  CHECK(again.skill.name == "my-arc");
  fs::remove_all(dir);
}

TEST_CASE("[demonstrations] keys of base demonstrations: errors name the file, line and key", "[config][lasa]") {
  const std::string file = kOwnSkill + "/test.toml";
  CHECK_THAT(error_of(kReachHead), Contains(file + ":5") && Contains("missing key demonstrations.space"));
  CHECK_THAT(error_of(kReachHead + "space = \"both\"\n"),
             Contains(file + ":7") && Contains("demonstrations.space") && Contains("\"joint\", \"task\""));
  CHECK_THAT(error_of(kReachHead + "space = \"joint\"\nposition_unit = \"mm\"\n"),
             Contains(file + ":8") && Contains("demonstrations.position_unit") && Contains("\"rad\", \"deg\""));
  CHECK_THAT(error_of(kReachHead + "space = \"joint\"\nplane_origin_m = [0.0, 0.5, 0.3]\n"),
             Contains(file + ":8") && Contains("demonstrations.plane_origin_m") && Contains("space = \"task\""));
  CHECK_THAT(error_of(kReachHead + "space = \"joint\"\nnoise_floor = [0.01, 0.01, 0.01]\n"),
             Contains("demonstrations.noise_floor") && Contains("an array of 2 numbers"));
  CHECK_THAT(error_of(kReachHead + "space = \"joint\"\nnoise_floor = -0.01\n"),
             Contains(file + ":8") && Contains("demonstrations.noise_floor") && Contains("positive finite"));
  CHECK_THAT(error_of(kReachHead + "space = \"joint\"\nlasa_run = \"torque-cost\"\n"),
             Contains("demonstrations.lasa_run") && Contains("goes with base = \"lasa-wam4\""));
  // The reach demonstrations have 2 columns: task space on the WAM takes them as 2-D.
  CHECK_THAT(error_of(kTraceHead + "scale_m_per_unit = 0.001\n"),
             Contains("demonstrations.scale_m_per_unit") && Contains("not both"));
  CHECK_THAT(error_of(kTraceHead + "plane_axis_x = [1.0, 1.0, 0.0]\n"),
             Contains(file + ":9") && Contains("demonstrations.plane_axis_x") && Contains("unit vector"));
  CHECK_THAT(error_of(kTraceHead + "plane_axis_x = [1.0, 0.0, 0.0]\nplane_axis_y = [0.6, 0.8, 0.0]\n"),
             Contains(file + ":10") && Contains("demonstrations.plane_axis_y") && Contains("orthogonal"));
  CHECK_THAT(error_of(kTraceHead + "plane_origin_m = [0.55, 0.0, 0.0]\norigin_m = [0.5, 0.0, 0.0]\n"),
             Contains(file + ":10") && Contains("demonstrations.origin_m") && Contains("3-D demonstrations"));
  CHECK_THAT(error_of(kTraceHead + "plane_origin_m = [3.0, 0.0, 0.0]\n"),
             Contains(file + ":6") && Contains("demonstrations.file") && Contains("not reachable"));
  // The 2-joint reach demonstrations for a 4-joint arm.
  CHECK_THAT(error_of("config_version = 1\n[skill]\nbase = \"demonstrations\"\narm = \"wam4\"\n"
                      "[demonstrations]\nfile = \"reach-demos.csv\"\nspace = \"joint\"\n"),
             Contains("demonstrations.file") && Contains("the arm has 4 joints, the demonstrations 2 coordinates"));
  CHECK_THAT(error_of("config_version = 1\n[skill]\nbase = \"demonstrations\"\n[demonstrations]\n"
                      "file = \"reach-demos.csv\"\nspace = \"joint\"\n"),
             Contains("missing key skill.arm"));
  CHECK_THAT(error_of("config_version = 1\n[skill]\nbase = \"demonstrations\"\narm = \"planar2\"\n"),
             Contains(file + ":3") && Contains("add a [demonstrations] table"));
  CHECK_THAT(error_of(kReachHead + "space = \"joint\"\nfile_typo = 1\n"),
             Contains("unknown key demonstrations.file_typo"));
}

TEST_CASE("[skill.gp] fit: sigma_f and l fitted to the demonstrations, written back as fitted", "[config][lasa]") {
  const std::string text = kReachHead + "space = \"joint\"\nnoise_floor = 0.005\n[skill.gp]\nfit = true\n";
  const SystemConfig config = parse_beside_examples(text);
  REQUIRE(config.gp_fits.size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& f = config.gp_fits[i];
    CHECK(f.output == config.skill.outputs[i].name);
    CHECK(f.initial_sigma_f == 1.0);
    CHECK(f.initial_length_scale_s == 0.2);
    CHECK(f.sigma_f == config.skill.outputs[i].gp.sigma_f);
    CHECK(f.length_scale_s == config.skill.outputs[i].gp.length_scale_s);
    CHECK(f.log_likelihood >= f.initial_log_likelihood);
    CHECK(f.iterations > 0);
  }
  const std::string printed = to_toml(config);
  CHECK_THAT(printed, Contains("fit = false") && Contains("# fitted q1: sigma_f 1 -> ") &&
                          Contains("# fitted q2: sigma_f 1 -> "));
  const SystemConfig again = parse_config(printed, "/elsewhere/printed.toml");
  CHECK(again.gp_fits.empty());  // nothing fitted again: the values are written
  for (std::size_t i = 0; i < 2; ++i) {
    CHECK(again.skill.outputs[i].gp.sigma_f == config.skill.outputs[i].gp.sigma_f);
    CHECK(again.skill.outputs[i].gp.length_scale_s == config.skill.outputs[i].gp.length_scale_s);
  }

  SECTION("per output, from the configured values") {
    const SystemConfig one = parse_beside_examples(kReachHead +
                                                   "space = \"joint\"\n[skill.gp]\nsigma_f = 0.5\n"
                                                   "fit = [false, true]\n");
    REQUIRE(one.gp_fits.size() == 1);
    CHECK(one.gp_fits[0].output == "q2");
    CHECK(one.gp_fits[0].initial_sigma_f == 0.5);
    CHECK(one.skill.outputs[0].gp.sigma_f == 0.5);
  }
  SECTION("refused where there is nothing to fit to, or of the wrong form") {
    CHECK_THAT(error_of(kReachHead + "space = \"joint\"\n[skill.gp]\nfit = [true]\n"),
               Contains("skill.gp.fit") && Contains("an array of 2 booleans"));
    CHECK_THAT(error_of(kReachHead + "space = \"joint\"\n[skill.gp]\nfit = \"yes\"\n"),
               Contains("skill.gp.fit") && Contains("expected true, false or an array"));
    CHECK_THAT(error_of("config_version = 1\n[skill]\nbase = \"joint-waypoints\"\narm = \"planar2\"\n"
                        "[skill.waypoints]\ntime_s = [0.0, 1.0]\nq_rad = [[0.0, 0.0], [0.5, 0.5]]\n"
                        "[skill.gp]\nfit = true\n"),
               Contains("skill.gp.fit") && Contains("not learned from data"));
  }
  SECTION("the built-in planar bases have training data to fit to") {
    const SystemConfig planar = parse_config(
        "config_version = 1\n[skill]\nbase = \"planar-joint\"\n[skill.gp]\nfit = [true, false]\n", "planar.toml");
    REQUIRE(planar.gp_fits.size() == 1);
    CHECK(planar.gp_fits[0].log_likelihood >= planar.gp_fits[0].initial_log_likelihood);
  }
}

TEST_CASE("joint space on an arm file, in degrees", "[config][lasa]") {
  const fs::path dir = fs::temp_directory_path() / ("gpmpc-demo-arm-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {
    std::ofstream csv(dir / "three.csv");
    csv << "demo,time_s,yaw,shoulder,elbow\n";
    for (int d = 0; d < 3; ++d)
      for (int k = 0; k <= 50; ++k) {
        const double u = k / 50.0;
        csv << d << ',' << 0.04 * k * (1.0 + 0.1 * d) << ',' << 30.0 * u + d << ',' << 20.0 + 10.0 * u << ',' << 35.0
            << '\n';
      }
  }
  const std::string text = "config_version = 1\n[skill]\nbase = \"demonstrations\"\narm = \"" GPMPC_OWN_ARM_DIR
                           "/three-link-arm.urdf\"\n[demonstrations]\nfile = \"three.csv\"\nspace = \"joint\"\n"
                           "position_unit = \"deg\"\n";
  const SystemConfig config = parse_config(text, (dir / "three.toml").string());
  CHECK(config.world.arm == core::ArmKind::kChain);
  REQUIRE(config.skill.outputs.size() == 3);
  CHECK(config.skill.name == "three");
  CHECK(config.skill.horizon == 20);
  CHECK(config.skill.q0_rad[1] == Approx(20.0 * M_PI / 180.0));
  CHECK(config.skill.outputs[2].training.targets.back() == Approx(35.0 * M_PI / 180.0));
  // Demo d's yaw is offset by d degrees: variance 1 deg² at every sample.
  CHECK(config.skill.outputs[0].training.noise_variances[10] == Approx(std::pow(M_PI / 180.0, 2)));
  CHECK(config.skill.torque_max_nm == std::vector<double>{60.0, 60.0, 30.0});
  check_round_trip(config);
  CHECK_THAT(to_toml(config), Contains("position_unit = \"deg\""));
  fs::remove_all(dir);
}
