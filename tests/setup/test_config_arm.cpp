// [skill] arm, tool_link, tool_offset_m and base = "joint-waypoints": an
// arm file read into the world and the skill's model, the waypoint skill
// built on it, the text --print-config writes, and every refusal.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/core/skill/waypoint_skill.hpp"
#include "gpmpc/setup/config.hpp"

namespace core = gpmpc::core;
namespace setup = gpmpc::setup;
using Catch::Matchers::Contains;

namespace {

const std::string kThreeLinkArm = std::string(GPMPC_OWN_ARM_DIR) + "/three-link-arm.urdf";
const std::string kWamFile = std::string(GPMPC_ARMS_DIR) + "/wam4.urdf";

std::string waypoint_config(const std::string& arm, const std::string& extra = "") {
  return "config_version = 1\n[skill]\nbase = \"joint-waypoints\"\narm = \"" + arm + "\"\n" + extra +
         "[skill.waypoints]\ntime_s = [0.0, 1.0, 2.0]\n"
         "q_rad = [[0.0, 0.3, 0.6], [0.5, 0.6, 0.9], [0.0, 0.3, 0.6]]\n"
         "noise_std_rad = [0.02, 0.3, 0.02]\n";
}

}  // namespace

TEST_CASE("an arm file and waypoints make a skill of the file's arm", "[config]") {
  const setup::SystemConfig config = setup::parse_config(waypoint_config(kThreeLinkArm), "own.toml");
  CHECK(config.world.arm == core::ArmKind::kChain);
  CHECK(config.world.chain.num_joints() == 3);
  CHECK(config.skill.model.kind == core::ArmKind::kChain);
  // The controller's model is the file's arm, 10 % heavier (the default model error).
  CHECK(config.skill.model.chain.joints[0].link.mass_kg == Approx(1.1 * config.world.chain.joints[0].link.mass_kg));
  CHECK(config.skill.outputs.size() == 3);
  CHECK(config.skill.horizon == 20);
  CHECK(config.skill.duration_s == Approx(2.0 + core::kWaypointHoldAfterLastS));
  // Limits from the file: effort and position.
  CHECK(config.skill.torque_max_nm == std::vector<double>{60.0, 60.0, 30.0});
  CHECK(config.skill.torque_min_nm == std::vector<double>{-60.0, -60.0, -30.0});
  CHECK(config.skill.joint_max_rad == std::vector<double>{2.6, 2.0, 2.4});
  CHECK(config.skill.q0_rad == std::vector<double>{0.0, 0.3, 0.6});
  // The GP passes through the waypoints, closely where the noise is small.
  const auto controller = core::make_skill_controller(config.skill);
  CHECK(controller->num_joints() == 3);
  CHECK(std::abs(controller->gp(0).mean(0.0) - 0.0) < 0.02);
  CHECK(std::abs(controller->gp(2).mean(2.0) - 0.6) < 0.02);
  CHECK(std::sqrt(controller->gp(0).variance(1.0)) > 5.0 * std::sqrt(controller->gp(0).variance(2.0)));
}

TEST_CASE("the waypoint path blends at rest between the waypoints", "[config]") {
  core::JointWaypoints w;
  w.times_s = {0.0, 1.0, 3.0};
  w.q_rad = {{0.0, 0.0}, {1.0, -1.0}, {0.5, 0.5}};
  w.noise_std_rad = {0.1, 0.1, 0.1};
  CHECK(core::waypoint_path(w, -1.0) == std::vector<double>{0.0, 0.0});
  CHECK(core::waypoint_path(w, 1.0) == std::vector<double>{1.0, -1.0});
  CHECK(core::waypoint_path(w, 9.0) == std::vector<double>{0.5, 0.5});
  CHECK(core::waypoint_path(w, 0.5)[0] == Approx(0.5));  // the minimum-jerk midpoint
  // At rest at a waypoint: the path's slope vanishes there.
  const double slope = (core::waypoint_path(w, 1.0 + 1e-4)[0] - core::waypoint_path(w, 1.0 - 1e-4)[0]) / 2e-4;
  CHECK(std::abs(slope) < 1e-6);
}

TEST_CASE("print-config names the arm file and reads back as the same configuration", "[config]") {
  const setup::SystemConfig config =
      setup::parse_config(waypoint_config(kThreeLinkArm, "tool_offset_m = [0.0, 0.0, 0.05]\n"), "own.toml");
  const std::string text = setup::to_toml(config);
  CHECK_THAT(text, Contains("arm = \"" + kThreeLinkArm + "\"") && Contains("[skill.waypoints]") &&
                       Contains("tool_offset_m = [0.0, 0.0, 0.05]"));
  const setup::SystemConfig again = setup::parse_config(text, "printed.toml");
  const auto body = [](const std::string& t) { return t.substr(t.find('\n')); };  // past the source line
  CHECK(body(setup::to_toml(again)) == body(text));
  CHECK((again.world.chain.tool_point_m - config.world.chain.tool_point_m).norm() == 0.0);
  // The offset moved the tool point 5 cm along the forearm's end frame.
  const setup::SystemConfig plain = setup::parse_config(waypoint_config(kThreeLinkArm), "own.toml");
  CHECK((config.world.chain.tool_point_m - plain.world.chain.tool_point_m).norm() == Approx(0.05));
}

TEST_CASE("arm and waypoint mistakes are refused, naming the key", "[config]") {
  const auto refuses = [](const std::string& text, const std::string& what) {
    CAPTURE(text);
    CHECK_THROWS_WITH(setup::parse_config(text, "bad.toml"), Contains(what));
  };
  // A built-in base keeps its arm.
  refuses("config_version = 1\n[skill]\nbase = \"planar-joint\"\narm = \"" + kThreeLinkArm + "\"\n",
          "skill.arm: base = \"planar-joint\" runs on the built-in planar2");
  refuses("config_version = 1\n[skill]\nbase = \"planar-joint\"\ntool_link = \"tool\"\n",
          "skill.tool_link: goes with arm = \"FILE.urdf\"");
  refuses("config_version = 1\n[skill]\nbase = \"joint-waypoints\"\n[skill.waypoints]\ntime_s = [0.0]\n",
          "missing key skill.arm");
  refuses("config_version = 1\n[skill]\nbase = \"joint-waypoints\"\narm = \"" + kThreeLinkArm + "\"\n",
          "missing key skill.waypoints");
  refuses(waypoint_config("no-such-arm.urdf"), "no-such-arm.urdf");
  refuses(waypoint_config(kThreeLinkArm, "tool_link = \"no_such_link\"\n"), "no_such_link");
  // Poses of the wrong size, times out of order.
  refuses("config_version = 1\n[skill]\nbase = \"joint-waypoints\"\narm = \"" + kThreeLinkArm +
              "\"\n[skill.waypoints]\ntime_s = [0.0, 1.0]\nq_rad = [[0.0, 0.3, 0.6], [0.5, 0.6]]\n",
          "skill.waypoints.q_rad: expected an array of arrays of 3 numbers");
  refuses("config_version = 1\n[skill]\nbase = \"joint-waypoints\"\narm = \"" + kThreeLinkArm +
              "\"\n[skill.waypoints]\ntime_s = [1.0, 1.0]\nq_rad = [[0.0, 0.3, 0.6], [0.5, 0.6, 0.7]]\n",
          "times must increase strictly");
  refuses("config_version = 1\n[skill]\nbase = \"planar-joint\"\n[skill.waypoints]\ntime_s = [0.0]\n",
          "[skill.waypoints] goes with base = \"joint-waypoints\"");
  // A shape the build lacks, for the file's arm.
  refuses(waypoint_config(kThreeLinkArm, "horizon = 21\n"), "no controller is built for arm 'three_link_arm'");
}

TEST_CASE("a WAM file with waypoints takes the built 4-joint horizon", "[config]") {
  const std::string text = "config_version = 1\n[skill]\nbase = \"joint-waypoints\"\narm = \"" + kWamFile +
                           "\"\n[skill.waypoints]\ntime_s = [0.0, 1.0]\n"
                           "q_rad = [[0.0, 0.8, 0.0, 1.6], [0.2, 0.8, 0.0, 1.4]]\n";
  const setup::SystemConfig config = setup::parse_config(text, "wam.toml");
  CHECK(config.skill.outputs.size() == 4);
  CHECK(core::controller_shape_built(4, config.skill.horizon, 4));
}
