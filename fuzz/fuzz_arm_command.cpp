// gpmpc-fuzz-arm-command: raw ARM_COMMAND payloads through the simulator's
// acceptance rules (Simulator::on_command) on the planar arm. The first
// input byte picks the mode (even: lock-step, odd: realtime); the rest is a
// sequence of payloads (payload_frames.hpp). After each payload the
// simulator advances as gpmpc-sim would: lock-step steps when a command is
// pending, realtime integrates one period substep by substep on a clock
// that advances one substep each. Beyond crashes and undefined behaviour, the target
// traps on an accepted command that breaks a rule of simulator.hpp, or on a
// published state that is not finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>

#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/sim/simulator.hpp"
#include "payload_frames.hpp"

namespace {

using gpmpc::sim::CommandVerdict;
using gpmpc::sim::SimMode;
using gpmpc::sim::Simulator;
using gpmpc::sim::SimulatorSettings;

class CheckingPublisher final : public gpmpc::sim::StatePublisher {
 public:
  void publish_state(const std::uint8_t* data, int size) noexcept override {
    gpmpc::arm_state_t state;
    if (state.decode(data, 0, size) != size) __builtin_trap();
    for (int j = 0; j < 8; ++j)
      if (!std::isfinite(state.q[j]) || !std::isfinite(state.qd[j])) __builtin_trap();
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const gpmpc::core::World world = gpmpc::core::planar_paper_world();
  static const gpmpc::core::SkillSpec spec = gpmpc::core::planar_joint_skill(world);
  SimulatorSettings settings;
  settings.mode = (data[0] & 1) == 0 ? SimMode::kLockstep : SimMode::kRealtime;
  CheckingPublisher publisher;
  Simulator sim(world, spec, settings, publisher);
  double now_s = 0.0;
  sim.start(now_s);

  gpmpc::fuzz::for_each_frame(data + 1, size - 1, [&](const std::uint8_t* payload, int payload_size) {
    const std::int64_t latest = sim.seq();
    const std::int64_t last_answered = sim.last_accepted_state_seq();
    if (sim.on_command(payload, payload_size, now_s) == CommandVerdict::kAccepted) {
      gpmpc::arm_command_t command;
      if (command.decode(payload, 0, payload_size) < 0) __builtin_trap();
      if (command.num_joints != sim.num_joints()) __builtin_trap();
      for (int j = 0; j < sim.num_joints(); ++j)
        if (!std::isfinite(command.tau[j])) __builtin_trap();
      if (command.state_seq > latest || command.state_seq <= last_answered ||
          command.state_seq <= latest - settings.recent_states)
        __builtin_trap();
    }
    if (settings.mode == SimMode::kLockstep) {
      now_s += settings.control_period_s;
      sim.lockstep_step(now_s);
    } else {
      for (int i = 0; i < sim.substeps_per_period(); ++i) sim.realtime_substep(now_s += sim.substep_s());
    }
  });
  return 0;
}
