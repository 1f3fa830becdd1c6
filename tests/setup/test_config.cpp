#include <catch2/catch.hpp>

#include <unistd.h>

#include <algorithm>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"
#include "lasa/lasa_test_support.hpp"
#include "support/config_files.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using gpmpc::setup::ConfigError;
using gpmpc::setup::load_config;
using gpmpc::setup::parse_config;
using gpmpc::test::config_files;
using gpmpc::test::learned_from_lasa;

namespace {

// A file under a fresh temporary folder, removed with the object.
struct TempFile {
  explicit TempFile(const std::string& text) {
    dir = fs::temp_directory_path() / ("gpmpc-config-test-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    path = dir / "broken.toml";
    std::ofstream(path) << text;
  }
  ~TempFile() { fs::remove_all(dir); }
  fs::path dir, path;
};

// The message of the ConfigError a text raises, loaded from a file.
std::string error_of(const std::string& text) {
  TempFile file(text);
  try {
    load_config(file.path.string());
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

const char* kHeader = "config_version = 1\n[skill]\nbase = \"planar-joint\"\n";

void check_loads_and_builds(const std::vector<fs::path>& files) {
  for (const auto& path : files) {
    CAPTURE(path.string());
    const auto config = load_config(path.string());
    CHECK(config.source == path.string());
    CHECK(config.warnings.empty());
    const auto controller = gpmpc::core::make_skill_controller(config.skill);
    CHECK(controller->num_joints() == static_cast<int>(config.skill.q0_rad.size()));
  }
}

}  // namespace

TEST_CASE("every file in config/ loads and builds a controller", "[daemon][config]") {
  const auto files = config_files(false);
  REQUIRE(files.size() >= 3);
  check_loads_and_builds(files);
}

TEST_CASE("every file in config/ learned from LASA loads and builds a controller", "[daemon][config][lasa]") {
  const auto files = config_files(true);
  REQUIRE(!files.empty());
  if (gpmpc::test::skip_without_lasa(gpmpc::test::lasa_directory())) return;
  check_loads_and_builds(files);
}

TEST_CASE("the experiment files are the built-in skills they name", "[daemon][config]") {
  for (const std::string name : {"planar-joint", "planar-task", "planar-task-vel100"}) {
    CAPTURE(name);
    const auto from_file = load_config(std::string(GPMPC_CONFIG_DIR) + "/" + name + ".toml");
    const auto builtin = gpmpc::setup::builtin_config(name);
    // The effective configurations print the same, apart from their source.
    const auto strip_source = [](std::string text) { return text.substr(text.find('\n')); };
    CHECK(strip_source(to_toml(from_file)) == strip_source(to_toml(builtin)));
  }
}

TEST_CASE("built-in configurations by name", "[daemon][config]") {
  const auto names = gpmpc::setup::builtin_config_names();
  REQUIRE(names.size() == 3);
  CHECK(names.front() == gpmpc::setup::kDefaultBuiltinConfig);
  for (const auto& name : names) {
    const auto config = gpmpc::setup::builtin_config(name);
    CHECK(config.source == "builtin:" + name);
    CHECK(config.skill.name == name);
  }
  CHECK(gpmpc::setup::builtin_config("planar-task-vel100").skill.velocity_weight == 100.0);
  CHECK(gpmpc::setup::builtin_config("planar-task-vel100").skill.velocity_weight_outside_limits == 1.0);
  REQUIRE_THROWS_WITH(gpmpc::setup::builtin_config("wam"), Contains("\"wam\"") && Contains("planar-joint"));
}

TEST_CASE("to_toml reads back as the same configuration", "[daemon][config]") {
  auto config = gpmpc::setup::builtin_config("planar-task");
  config.skill.horizon = 45;
  config.skill.period_s = 0.1 + 0.2;  // not a short decimal
  config.skill.qp.time_budget_s = 0.004;
  config.skill.disturbance_observer = true;
  config.world.viscous_friction_nms = {0.1, 0.2};
  config.world.model_error = {0.2, gpmpc::core::ModelErrorPattern::kAlternating};
  config.run.lcm_url = "memq://";
  config.run.state_channel = "MY \"STATE\"";
  config.run.state_timeout_periods = 5;
  const std::string text = to_toml(config);
  const auto again = parse_config(text, "printed.toml");
  CHECK(again.skill.horizon == 45);
  CHECK(again.skill.period_s == config.skill.period_s);
  CHECK(again.skill.qp.time_budget_s == 0.004);
  CHECK(again.skill.disturbance_observer);
  CHECK(again.world.viscous_friction_nms == config.world.viscous_friction_nms);
  CHECK(again.world.model_error.relative_error == 0.2);
  CHECK(again.world.model_error.pattern == gpmpc::core::ModelErrorPattern::kAlternating);
  // The controller's model follows the world's model error: link 1 20 % heavier, link 2 20 % lighter.
  const gpmpc::core::PlanarTwoLinkParameters truth = again.world.planar;
  CHECK(again.skill.model.planar.link1_mass_kg == Approx(1.2 * truth.link1_mass_kg));
  CHECK(again.skill.model.planar.link2_mass_kg == Approx(0.8 * truth.link2_mass_kg));
  CHECK(std::isinf(again.skill.outputs[0].min));
  CHECK(again.skill.outputs[0].max == config.skill.outputs[0].max);
  CHECK(again.skill.joint_max_rad == config.skill.joint_max_rad);
  CHECK(again.run.lcm_url == "memq://");
  CHECK(again.run.state_channel == "MY \"STATE\"");
  CHECK(again.run.state_timeout_periods == 5);
  const auto strip_source = [](std::string s) { return s.substr(s.find('\n')); };
  CHECK(strip_source(to_toml(again)) == strip_source(text));
}

TEST_CASE("to_toml escapes the characters TOML forbids raw, in strings and in comments", "[daemon][config]") {
  // TOML allows neither DEL nor the control characters but tab unescaped,
  // in a string or a comment; a name read from "\u007f" must print back as
  // an escape, and a source named with a newline must not end its comment.
  auto config = gpmpc::setup::parse_config(
      "config_version = 1\n[skill]\nbase = \"planar-joint\"\nname = \"a\\u007fb\\u0001c\\td\"\n"
      "[run]\nstatus_channel = \"S\\u007f\"\n",
      "odd.toml");
  CHECK(config.skill.name == "a\177b\001c\td");
  config.source = "two\nlines\x7f";
  const std::string text = to_toml(config);
  CHECK(text.find('\x7f') == std::string::npos);
  CHECK(text.find('\x01') == std::string::npos);
  const auto again = parse_config(text, "printed.toml");
  CHECK(again.skill.name == config.skill.name);
  CHECK(again.run.status_channel == "S\x7f");
  CHECK_THAT(text, StartsWith("# Effective configuration (source: two\\nlines\\u007f)\n"));
}

TEST_CASE("limits that conversions and the arm need: counts, timeouts, transports, actuator torques",
          "[daemon][config]") {
  SECTION("a skill too long to count in periods") {
    // 42949673.95 s at 10 ms wrapped the step count to a 1 s schedule.
    const auto m = error_of(std::string(kHeader) + "duration_s = 42949673.95\n");
    CHECK_THAT(m, Contains("broken.toml:4") && Contains("skill.duration_s") && Contains("control periods") &&
                      Contains("at most 1000000"));
    CHECK_THAT(error_of(std::string(kHeader) + "period_s = 1e-300\n"), Contains("skill.period_s"));
    CHECK_THAT(error_of(std::string(kHeader) + "period_s = 2.0\n"),
               Contains("skill.period_s") && Contains("at most 1"));
  }
  SECTION("a state timeout beyond 10 s") {
    // 1e300 periods overflowed the conversion to nanoseconds.
    const auto m = error_of(std::string(kHeader) + "[run]\nstate_timeout_periods = 1e300\n");
    CHECK_THAT(m, Contains("broken.toml:5") && Contains("run.state_timeout_periods") && Contains("at most 10 s"));
    CHECK_THAT(error_of(std::string(kHeader) + "[run]\nstate_timeout_periods = 1001\n"),
               Contains("run.state_timeout_periods"));
    CHECK(parse_config(std::string(kHeader) + "[run]\nstate_timeout_periods = 1000\n", "ok.toml")
              .run.state_timeout_periods == 1000);
  }
  SECTION("other timeouts beyond 10 s") {
    CHECK_THAT(error_of(std::string(kHeader) + "[run]\ncommand_timeout_s = 11\n"),
               Contains("run.command_timeout_s") && Contains("at most 10 s"));
    CHECK_THAT(error_of(std::string(kHeader) + "[run]\nmax_time_jump_s = 1e12\n"), Contains("run.max_time_jump_s"));
  }
  SECTION("a transport the arm is not driven over") {
    // A file:// URL with mode=w would overwrite the file in place of a bus.
    const auto m = error_of(std::string(kHeader) + "[run]\nlcm_url = \"file:///tmp/x.log?mode=w\"\n");
    CHECK_THAT(m, Contains("broken.toml:5") && Contains("run.lcm_url") && Contains("udpm:// or memq://"));
    CHECK_THAT(error_of(std::string(kHeader) + "[run]\nlcm_url = \"tcpq://localhost:7700\"\n"),
               Contains("run.lcm_url"));
    CHECK(parse_config(std::string(kHeader) + "[run]\nlcm_url = \"memq://\"\n", "ok.toml").run.lcm_url == "memq://");
    CHECK(gpmpc::setup::control_lcm_url_problem("udpm://239.255.76.67:7667?ttl=0").empty());
  }
  SECTION("torque limits beyond the arm's actuators") {
    const std::string limits = std::string(kHeader) + "[skill.limits]\ntorque_min_nm = [-1e308, -40]\n";
    const auto m = error_of(limits);
    CHECK_THAT(m, Contains("broken.toml:5") && Contains("skill.limits.torque_min_nm") && Contains("joint 0") &&
                      Contains("planar2 actuator's 40") && Contains("beyond_actuator_limits = true"));
    CHECK_THAT(error_of(std::string(kHeader) + "[skill.limits]\ntorque_max_nm = [40, 40.5]\n"),
               Contains("torque_max_nm") && Contains("joint 1"));
    // Said explicitly, they are meant; the flag prints and reads back.
    const auto meant = parse_config(limits + "beyond_actuator_limits = true\n", "meant.toml");
    CHECK(meant.beyond_actuator_limits);
    CHECK(meant.skill.torque_min_nm[0] == -1e308);
    const auto again = parse_config(to_toml(meant), "printed.toml");
    CHECK(again.beyond_actuator_limits);
    CHECK(again.skill.torque_min_nm == meant.skill.torque_min_nm);
    // Every built-in skill is within its arm's actuators.
    for (const auto& name : gpmpc::setup::builtin_config_names()) {
      CAPTURE(name);
      const auto config = gpmpc::setup::builtin_config(name);
      CHECK_FALSE(config.beyond_actuator_limits);
      CHECK_NOTHROW(parse_config(to_toml(config), "printed.toml"));
    }
  }
}

TEST_CASE("a control period below the default integrator step integrates once per period", "[daemon][config]") {
  // Only period_s is set: the default 1 ms step would exceed the period,
  // which a written step_s may not, so the step follows the period and the
  // printed file reads back.
  const auto config =
      parse_config("config_version = 1\n[skill]\nbase = \"planar-joint\"\nperiod_s = 0.0002\n", "fast.toml");
  CHECK(config.world.sim_step_s == 0.0002);
  const auto again = parse_config(to_toml(config), "printed.toml");
  CHECK(again.world.sim_step_s == 0.0002);
  CHECK(again.skill.period_s == 0.0002);
  // A step the file gives is still held to the period.
  REQUIRE_THROWS_WITH(parse_config("config_version = 1\n[skill]\nbase = \"planar-joint\"\nperiod_s = 0.0002\n"
                                   "[skill.sim]\nstep_s = 0.001\n",
                                   "fast.toml"),
                      Contains("skill.sim.step_s") && Contains("at most the control period"));
  // A period above the default keeps the default step.
  CHECK(parse_config("config_version = 1\n[skill]\nbase = \"planar-joint\"\nperiod_s = 0.02\n", "slow.toml")
            .world.sim_step_s == 0.001);
}

TEST_CASE("a skill learned from demonstrations: built from a CSV file beside the configuration", "[daemon][config]") {
  // Three demos of a small arc in the dataset's units (0.004 m each after
  // the mapping), ending at the goal (0, 0) like every LASA shape.
  TempFile file(
      "config_version = 1\n[skill]\nbase = \"lasa-wam4\"\n[skill.observer]\nenabled = false\n"
      "[demonstrations]\nfile = \"demos.csv\"\nalignment = \"dtw\"\nlasa_run = \"zero-torque-cost\"\n");
  {
    std::ofstream csv(file.dir / "demos.csv");
    csv << "demo,time_s,x,y\n";
    for (int d = 0; d < 3; ++d)
      for (int k = 0; k <= 40; ++k) {
        const double s = 1.0 - k / 40.0;
        csv << d << ',' << 0.05 * k * (1.0 + 0.1 * d) << ',' << -20.0 * s << ',' << 5.0 * std::sin(3.0 * s) + d << '\n';
      }
  }
  const auto config = load_config(file.path.string());
  CHECK(config.from_demonstrations);
  CHECK(config.skill_base == "lasa-wam4");
  CHECK(config.demonstrations.resolved_file == (file.dir / "demos.csv").lexically_normal().string());
  CHECK(config.demonstrations.alignment == gpmpc::core::TimeAlignment::kDynamicTimeWarping);
  CHECK(config.demonstrations.lasa_run == gpmpc::core::LasaRun::kZeroTorqueCost);
  CHECK(config.world.arm == gpmpc::core::ArmKind::kWam4);
  CHECK(config.skill.model.kind == gpmpc::core::ArmKind::kWam4);
  CHECK(config.skill.outputs.size() == 3);
  CHECK(config.skill.horizon == 45);
  for (double r : config.skill.torque_weight) CHECK(r == 0.0);  // zero torque cost
  CHECK_FALSE(config.skill.disturbance_observer);               // [skill.observer] overrides the setting's
  // The printed configuration loads again as the same one.
  const std::string text = to_toml(config);
  CHECK_THAT(text, Contains("[demonstrations]") && Contains("demos.csv") && Contains("zero-torque-cost"));
  const auto again = parse_config(text, (file.dir / "printed.toml").string());
  const auto strip_source = [](std::string t) { return t.substr(t.find('\n')); };
  CHECK(strip_source(to_toml(again)) == strip_source(text));
  const auto controller = gpmpc::core::make_skill_controller(config.skill);
  CHECK(controller->num_joints() == 4);
}

TEST_CASE("overrides reach the skill and the run settings", "[daemon][config]") {
  const auto config = parse_config(std::string(kHeader) +
                                       "horizon = 45\ncovariance = \"diagonal\"\n"
                                       "[skill.weights]\ntorque = [0.01, 2]\n"
                                       "[skill.start]\nq_rad = [0.5, -0.25]\n"
                                       "[skill.gp]\nlength_scale_s = 0.3\n"
                                       "[run]\nstate_channel = \"S\"\nhold_damping_nms = 4\n",
                                   "inline.toml");
  CHECK(config.skill.horizon == 45);
  CHECK(config.skill.covariance == gpmpc::core::HorizonCovariance::kDiagonal);
  CHECK(config.skill.torque_weight == std::vector<double>{0.01, 2.0});
  CHECK(config.skill.q0_rad == std::vector<double>{0.5, -0.25});
  for (const auto& o : config.skill.outputs) CHECK(o.gp.length_scale_s == 0.3);
  CHECK(config.run.state_channel == "S");
  CHECK(config.run.hold_damping_nms == 4.0);
  CHECK(config.run.command_channel == "ARM_COMMAND");
}

TEST_CASE("the torque-rate, adaptive-model and random model-error keys reach the skill and print back",
          "[daemon][config]") {
  const auto config = parse_config(std::string(kHeader) +
                                       "[skill.weights]\ntorque_rate = [0.1, 0.2]\n"
                                       "[skill.limits]\ntorque_rate_nmps = [500, inf]\n"
                                       "[skill.model_error]\nrelative_error = 0.2\npattern = \"random\"\nseed = 7\n"
                                       "[skill.adaptive]\nenabled = true\nforgetting = 0.99\nestimate_friction = true\n"
                                       "warm_up_updates = 10\n",
                                   "inline.toml");
  CHECK(config.skill.torque_rate_weight == std::vector<double>{0.1, 0.2});
  REQUIRE(config.skill.torque_rate_limit_nmps.size() == 2);
  CHECK(config.skill.torque_rate_limit_nmps[0] == 500.0);
  CHECK(std::isinf(config.skill.torque_rate_limit_nmps[1]));
  CHECK(config.world.model_error.pattern == gpmpc::core::ModelErrorPattern::kRandom);
  CHECK(config.world.model_error.seed == 7u);
  CHECK(config.skill.adaptive_model);
  CHECK(config.skill.adaptive.forgetting == 0.99);
  CHECK(config.skill.adaptive.estimate_friction);
  CHECK(config.skill.adaptive.warm_up_updates == 10);
  // The model follows the seeded draw.
  gpmpc::core::ModelErrorSettings drawn{0.2, gpmpc::core::ModelErrorPattern::kRandom, 7};
  CHECK(config.skill.model.planar.link2_mass_kg ==
        Approx(gpmpc::core::model_error_factor(drawn, 2) * config.world.planar.link2_mass_kg));
  const auto again = parse_config(to_toml(config), "printed.toml");
  CHECK(again.skill.torque_rate_weight == config.skill.torque_rate_weight);
  CHECK(again.skill.torque_rate_limit_nmps[0] == 500.0);
  CHECK(again.world.model_error.seed == 7u);
  CHECK(again.skill.adaptive_model);
  CHECK(again.skill.adaptive.forgetting == 0.99);
  // A planar skill with the adaptive model runs as the chain form, which has a parameter vector.
  const auto controller = gpmpc::core::make_skill_controller(again.skill);
  CHECK(controller->adaptive_model().counters != nullptr);
  CHECK(controller->adaptive_model().estimate.size() == 26);
  const auto plain = gpmpc::core::make_skill_controller(gpmpc::setup::builtin_config("planar-joint").skill);
  CHECK(plain->adaptive_model().counters == nullptr);

  CHECK(config.warnings.empty());
  const auto both = parse_config(
      std::string(kHeader) + "[skill.adaptive]\nenabled = true\n[skill.observer]\nenabled = true\n", "both.toml");
  REQUIRE(both.warnings.size() == 1);
  CHECK_THAT(both.warnings[0], Contains("[skill.adaptive]") && Contains("observer") && Contains("interfere"));

  CHECK_THAT(error_of(std::string(kHeader) + "[skill.adaptive]\nforgetting = 1.5\n"),
             Contains("skill.adaptive.forgetting") && Contains("(0, 1]"));
  CHECK_THAT(error_of(std::string(kHeader) + "[skill.limits]\ntorque_rate_nmps = [0, 1]\n"),
             Contains("skill.limits.torque_rate_nmps") && Contains("positive"));
  CHECK_THAT(error_of(std::string(kHeader) + "[skill.model_error]\nseed = -1\n"), Contains("skill.model_error.seed"));
  CHECK_THAT(error_of(std::string(kHeader) + "[skill.adaptive]\nenable = true\n"), Contains("skill.adaptive.enable"));
}

TEST_CASE("each kind of error names the file, the key and the expected form", "[daemon][config]") {
  SECTION("file missing") {
    const std::string path = "/nonexistent/gpmpc/none.toml";
    REQUIRE_THROWS_WITH(load_config(path), Contains(path) && Contains("cannot open"));
  }
  SECTION("not TOML") {
    const auto m = error_of("config_version = 1\n[skill\nbase = 3\n");
    CHECK_THAT(m, Contains("broken.toml:2") && Contains("not valid TOML"));
  }
  SECTION("missing version") {
    const auto m = error_of("[skill]\nbase = \"planar-joint\"\n");
    CHECK_THAT(m, Contains("broken.toml") && Contains("missing key config_version") && Contains("config_version = 1"));
  }
  SECTION("missing base") {
    const auto m = error_of("config_version = 1\n[skill]\nhorizon = 20\n");
    CHECK_THAT(m, Contains("broken.toml") && Contains("missing key skill.base") && Contains("planar-joint"));
  }
  SECTION("bad version") {
    const auto m = error_of("config_version = 2\n[skill]\nbase = \"planar-joint\"\n");
    CHECK_THAT(m, Contains("broken.toml:1") && Contains("config_version") && Contains("version 1"));
  }
  SECTION("unknown base") {
    const auto m = error_of("config_version = 1\n[skill]\nbase = \"planar\"\n");
    CHECK_THAT(m, Contains("broken.toml:3") && Contains("skill.base") && Contains("planar-task-vel100"));
  }
  SECTION("wrong type") {
    const auto m = error_of(std::string(kHeader) + "horizon = \"twenty\"\n");
    CHECK_THAT(m, Contains("broken.toml:4") && Contains("skill.horizon") && Contains("an integer") &&
                      Contains("got a string"));
  }
  SECTION("wrong type in an array") {
    const auto m = error_of(std::string(kHeader) + "[skill.limits]\ntorque_max_nm = [40, \"40\"]\n");
    CHECK_THAT(m, Contains("broken.toml:5") && Contains("skill.limits.torque_max_nm") && Contains("a number"));
  }
  SECTION("wrong array length") {
    const auto m = error_of(std::string(kHeader) + "[skill.limits]\ntorque_max_nm = [40, 40, 40]\n");
    CHECK_THAT(m, Contains("broken.toml:5") && Contains("skill.limits.torque_max_nm") &&
                      Contains("an array of 2 numbers") && Contains("got 3 entries"));
  }
  SECTION("out of range") {
    const auto m = error_of(std::string(kHeader) + "period_s = -0.01\n");
    CHECK_THAT(m, Contains("broken.toml:4") && Contains("skill.period_s") && Contains("positive"));
  }
  SECTION("out of range in [run]") {
    const auto m = error_of(std::string(kHeader) + "[run]\nstate_timeout_periods = 0.5\n");
    CHECK_THAT(m, Contains("broken.toml:5") && Contains("run.state_timeout_periods") && Contains(">= 1"));
  }
  SECTION("limits out of order") {
    const auto m = error_of(std::string(kHeader) + "[skill.limits]\ntorque_min_nm = [50, -40]\n");
    CHECK_THAT(m, Contains("skill.limits.torque_min_nm") && Contains("joint 0"));
  }
  SECTION("unknown key") {
    const auto m = error_of(std::string(kHeader) + "[skill.weights]\ntorqeu = [1, 1]\n");
    CHECK_THAT(m, Contains("broken.toml:5") && Contains("unknown key skill.weights.torqeu") && Contains("torque"));
  }
  SECTION("unknown table") {
    const auto m = error_of(std::string(kHeader) + "[runn]\nlcm_url = \"memq://\"\n");
    CHECK_THAT(m, Contains("broken.toml") && Contains("unknown key runn") && Contains("run"));
  }
  SECTION("bad choice") {
    const auto m = error_of(std::string(kHeader) + "covariance = \"dense\"\n");
    CHECK_THAT(m, Contains("broken.toml:4") && Contains("skill.covariance") && Contains("\"diagonal\""));
  }
  SECTION("nan") {
    const auto m = error_of(std::string(kHeader) + "[skill.weights]\nposition = nan\n");
    CHECK_THAT(m, Contains("skill.weights.position") && Contains("nan"));
  }
  SECTION("demonstrations go with the LASA base only") {
    const auto m = error_of(std::string(kHeader) + "[demonstrations]\nlasa_shape = \"GShape\"\n");
    CHECK_THAT(m, Contains("broken.toml:3") && Contains("skill.base") && Contains("lasa-wam4"));
  }
  SECTION("the LASA base needs demonstrations") {
    const auto m = error_of("config_version = 1\n[skill]\nbase = \"lasa-wam4\"\n");
    CHECK_THAT(m, Contains("broken.toml:3") && Contains("[demonstrations]"));
  }
  SECTION("a demonstration file that is not there") {
    const auto m = error_of(
        "config_version = 1\n[skill]\nbase = \"lasa-wam4\"\n[demonstrations]\n"
        "file = \"no-such-demos.csv\"\n");
    CHECK_THAT(m, Contains("broken.toml:5") && Contains("demonstrations.file") && Contains("no-such-demos.csv"));
  }
  SECTION("lasa_shape and file together") {
    const auto m = error_of(
        "config_version = 1\n[skill]\nbase = \"lasa-wam4\"\n[demonstrations]\n"
        "lasa_shape = \"GShape\"\nfile = \"a.csv\"\n");
    CHECK_THAT(m, Contains("demonstrations.file") && Contains("not both"));
  }
  SECTION("an unknown LASA setting") {
    const auto m = error_of(
        "config_version = 1\n[skill]\nbase = \"lasa-wam4\"\n[demonstrations]\n"
        "file = \"a.csv\"\nlasa_run = \"fast\"\n");
    CHECK_THAT(m, Contains("demonstrations.lasa_run") && Contains("\"fast\"") && Contains("torque-cost"));
  }
}

TEST_CASE("a horizon the controller is not built for is refused at load, naming the built shapes", "[daemon][config]") {
  const auto m = error_of(std::string(kHeader) + "horizon = 30\n");
  CHECK_THAT(m, Contains("broken.toml:4") && Contains("skill.horizon") && Contains("N = 30") &&
                    Contains("no controller is built for planar2") &&
                    Contains("2 joints with 2 outputs: N = 20, 45 or 90") && Contains("GPMPC_CONTROLLER_SHAPES"));
  // A built one loads.
  CHECK(parse_config(std::string(kHeader) + "horizon = 45\n", "ok.toml").skill.horizon == 45);
}

TEST_CASE("GP settings per output: one value for all, or an array with one per output", "[daemon][config]") {
  SECTION("arrays reach each output and print back as arrays; equal values print as one") {
    const auto config = parse_config(std::string(kHeader) +
                                         "[skill.gp]\nsigma_f = 20\nprior_mean = [0.25, -0.5]\n"
                                         "length_scale_s = [0.2, 0.2]\n"
                                         "extrapolation = [\"hold_last\", \"revert_to_prior\"]\n",
                                     "per-output.toml");
    const auto& o = config.skill.outputs;
    CHECK(o[0].gp.sigma_f == 20.0);
    CHECK(o[1].gp.sigma_f == 20.0);
    CHECK(o[0].gp.prior_mean == 0.25);
    CHECK(o[1].gp.prior_mean == -0.5);
    CHECK(o[0].gp.extrapolation == gpmpc::core::GpExtrapolation::kHoldLast);
    CHECK(o[1].gp.extrapolation == gpmpc::core::GpExtrapolation::kRevertToPrior);
    const std::string text = to_toml(config);
    CHECK_THAT(text, Contains("sigma_f = 20.0") && Contains("prior_mean = [0.25, -0.5]") &&
                         Contains("length_scale_s = 0.2") &&
                         Contains("extrapolation = [\"hold_last\", \"revert_to_prior\"]"));
    const auto again = parse_config(text, "printed.toml");
    for (std::size_t i = 0; i < 2; ++i) {
      CHECK(again.skill.outputs[i].gp.prior_mean == o[i].gp.prior_mean);
      CHECK(again.skill.outputs[i].gp.extrapolation == o[i].gp.extrapolation);
    }
  }
  SECTION("an array of the wrong length") {
    const auto m = error_of(std::string(kHeader) + "[skill.gp]\nprior_mean = [1, 2, 3]\n");
    CHECK_THAT(m, Contains("broken.toml:5") && Contains("skill.gp.prior_mean") && Contains("an array of 2 numbers"));
  }
  SECTION("neither a number nor an array") {
    const auto m = error_of(std::string(kHeader) + "[skill.gp]\nsigma_f = \"big\"\n");
    CHECK_THAT(m, Contains("skill.gp.sigma_f") && Contains("or an array of 2 numbers") && Contains("got a string"));
  }
  SECTION("an entry out of range") {
    const auto m = error_of(std::string(kHeader) + "[skill.gp]\nlength_scale_s = [0.2, -1]\n");
    CHECK_THAT(m, Contains("skill.gp.length_scale_s") && Contains("positive"));
  }
  SECTION("an unknown extrapolation in an array") {
    const auto m = error_of(std::string(kHeader) + "[skill.gp]\nextrapolation = [\"hold_last\", \"guess\"]\n");
    CHECK_THAT(m, Contains("skill.gp.extrapolation") && Contains("\"guess\"") && Contains("revert_to_prior"));
  }
}

TEST_CASE("a start state outside the limits loads with a warning", "[daemon][config]") {
  SECTION("outside a joint limit") {
    const auto config = parse_config(std::string(kHeader) +
                                         "[skill.limits]\njoint_min_rad = [-3, -1]\njoint_max_rad = [3, 1]\n"
                                         "[skill.start]\nq_rad = [0.5, 1.5]\n",
                                     "start.toml");
    REQUIRE(config.warnings.size() == 1);
    CHECK_THAT(config.warnings[0], Contains("q_rad[1] = 1.5") && Contains("above joint_max_rad[1] = 1.0 rad"));
    CHECK_THAT(to_toml(config), Contains("# warning: [skill.start] q_rad[1]"));
  }
  SECTION("its tool point outside a task-space limit") {
    const auto config = parse_config(
        "config_version = 1\n[skill]\nbase = \"planar-task\"\n"
        "[skill.outputs]\nmax = [0.3, inf]\n",
        "task.toml");
    REQUIRE(config.warnings.size() == 1);
    CHECK_THAT(config.warnings[0], Contains("output y") && Contains("above [skill.outputs] max[0] = 0.3 m"));
  }
  SECTION("none for the built-in configurations and the files of config/") {
    for (const auto& name : gpmpc::setup::builtin_config_names()) {
      CAPTURE(name);
      CHECK(gpmpc::setup::builtin_config(name).warnings.empty());
    }
    for (const auto& path : config_files()) {
      CAPTURE(path.string());
      if (learned_from_lasa(path)) continue;  // with the dataset, in its own case
      CHECK(load_config(path.string()).warnings.empty());
    }
  }
}

TEST_CASE("[skill.placement] moves planar-task's path, limits and start, and prints back", "[daemon][config]") {
  const auto config = parse_config(
      "config_version = 1\n[skill]\nbase = \"planar-task\"\n"
      "[skill.placement]\nscale = 0.4\nbase_y_m = 0.5\n",
      "placed.toml");
  CHECK(config.placement.scale == 0.4);
  CHECK(config.placement.base_y_m == 0.5);
  CHECK(config.placement.base_z_m == 0.0);
  const auto& s = config.skill;
  // The printed y <= 1.6 m and z >= 0.8 m, and the path's start (1, 1), placed.
  CHECK(s.outputs[0].max == Approx(0.4 * (1.6 - 0.5)));
  CHECK(s.outputs[1].min == Approx(0.4 * 0.8));
  CHECK(s.outputs[0].training.targets.front() == Approx(0.4 * 0.5));
  CHECK(s.outputs[1].training.targets.front() == Approx(0.4));
  CHECK(s.outputs[0].training.noise_variances.front() == Approx(0.02 * 0.02));
  CHECK(s.velocity_weight == 1.0);
  // The rest of the file applies on top of the placed skill.
  CHECK(parse_config("config_version = 1\n[skill]\nbase = \"planar-task-vel100\"\n[skill.placement]\nscale = 0.4\n"
                     "[skill.outputs]\nmax = [0.5, inf]\n",
                     "placed-vel.toml")
            .skill.outputs[0]
            .max == 0.5);
  CHECK(parse_config("config_version = 1\n[skill]\nbase = \"planar-task-vel100\"\n[skill.placement]\nscale = 0.4\n",
                     "placed-vel100.toml")
            .skill.velocity_weight == 100.0);

  const auto again = parse_config(gpmpc::setup::to_toml(config), "again.toml");
  CHECK(again.placement.scale == 0.4);
  CHECK(again.placement.base_y_m == 0.5);
  CHECK(again.skill.outputs[0].training.targets == s.outputs[0].training.targets);
  CHECK(again.skill.q0_rad == s.q0_rad);

  // Only for the planar task bases, and with sane numbers.
  CHECK_THAT(error_of(std::string(kHeader) + "[skill.placement]\nscale = 0.4\n"),
             Contains("skill.placement") && Contains("planar-task"));
  CHECK_THAT(error_of("config_version = 1\n[skill]\nbase = \"planar-task\"\n[skill.placement]\nscale = -1\n"),
             Contains("skill.placement.scale"));
  CHECK_THAT(error_of("config_version = 1\n[skill]\nbase = \"planar-task\"\n[skill.placement]\nbase_z_m = inf\n"),
             Contains("skill.placement.base_z_m"));
  CHECK_THAT(error_of("config_version = 1\n[skill]\nbase = \"planar-task\"\n[skill.placement]\nshift = 1\n"),
             Contains("shift"));
}
