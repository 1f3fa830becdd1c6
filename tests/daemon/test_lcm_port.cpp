#include <catch2/catch.hpp>

#include <lcm/lcm-cpp.hpp>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/daemon/lcm_port.hpp"

using namespace gpmpc::daemon;
using gpmpc::setup::builtin_config;
using gpmpc::setup::SystemConfig;

namespace {

struct Listener {
  void on_command(const lcm::ReceiveBuffer*, const std::string&, const gpmpc::arm_command_t* c) {
    last_command = *c;
    ++commands;
  }
  void on_status(const lcm::ReceiveBuffer*, const std::string&, const gpmpc::controller_status_t* s) {
    last_status = *s;
    ++statuses;
  }
  gpmpc::arm_command_t last_command{};
  gpmpc::controller_status_t last_status{};
  int commands = 0, statuses = 0;
};

}  // namespace

TEST_CASE("over LCM (memq): raw state in, command and status out on the configured channels", "[daemon]") {
  SystemConfig config = builtin_config("planar-joint");
  config.run.state_channel = "S";
  config.run.command_channel = "C";
  config.run.status_channel = "ST";
  LcmPort port("memq://");
  ManualClock clock;
  ControlLoop loop(config, gpmpc::core::make_skill_controller(config.skill), port, clock, LoopOptions{});
  port.subscribe_states("S", loop);
  loop.warm_up();
  Listener listener;
  port.lcm().subscribe("C", &Listener::on_command, &listener);
  port.lcm().subscribe("ST", &Listener::on_status, &listener);

  gpmpc::arm_state_t state{};
  state.seq = 7;
  state.utime = 70'000;
  state.num_joints = 2;
  state.q[0] = 1.05;
  state.q[1] = 1.2;
  // A payload of another type on the state channel is a decode failure:
  // the step holds, though a valid state followed (see test_control_loop).
  gpmpc::arm_command_t wrong{};
  port.lcm().publish("S", &wrong);
  port.lcm().publish("S", &state);
  CHECK(port.drain() == 2);
  loop.step();
  CHECK(port.drain() == 2);  // the command and the status
  REQUIRE(listener.commands == 1);
  CHECK(listener.last_command.state_seq == 7);
  CHECK(listener.last_command.state_utime == 70'000);
  CHECK(listener.last_command.mode == gpmpc::controller_status_t::MODE_SAFE_HOLD);
  REQUIRE(listener.statuses == 1);
  CHECK(listener.last_status.rejected[gpmpc::controller_status_t::REJECT_DECODE_FAILURE] == 1);
  CHECK(port.drain() == 0);
}

TEST_CASE("LcmPort refuses a URL LCM cannot open", "[daemon]") {
  REQUIRE_THROWS_AS(LcmPort("nosuchprovider://"), std::runtime_error);
}
