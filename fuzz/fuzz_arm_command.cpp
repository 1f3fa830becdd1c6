// gpmpc-fuzz-arm-command: raw ARM_COMMAND payloads through the simulator's
// acceptance rules (Simulator::on_command) on the planar arm. The first
// input byte picks the mode (bit 0 clear: lock-step, set: realtime) and,
// with bit 1, the authenticated framing; the rest is a sequence of payloads
// (payload_frames.hpp). With the framing, each payload is also signed with
// the key (a valid MAC, garbage inside): a simulator with the key must give
// it the verdict a keyless one gives, and must refuse the payload as given
// (a garbage MAC). After each payload the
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

#include <array>

#include "gpmpc/core/skill/paper_skills.hpp"
#include "bus_key.hpp"
#include "gpmpc/lcm/message_auth.hpp"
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
  settings.session_id = gpmpc::fuzz::kArmSession;
  const bool framed = (data[0] & 2) != 0;
  SimulatorSettings keyed_settings = settings;
  keyed_settings.authenticator = gpmpc::fuzz::bus_key();
  CheckingPublisher publisher, keyed_publisher;
  Simulator sim(world, spec, settings, publisher);
  Simulator keyed(world, spec, keyed_settings, keyed_publisher);
  double now_s = 0.0;
  sim.start(now_s);
  keyed.start(now_s);
  std::array<std::uint8_t, 1024> signed_copy{};
  const int command_size = gpmpc::arm_command_t{}.getEncodedSize();

  gpmpc::fuzz::for_each_frame(data + 1, size - 1, [&](const std::uint8_t* frame, int frame_size) {
    const std::uint8_t* payload = frame;
    int payload_size = frame_size;
    if (framed) {
      if (keyed.on_command(frame, frame_size, now_s) != CommandVerdict::kUnauthenticated) __builtin_trap();
      if (frame_size >= gpmpc::protocol::kMacBytes && frame_size <= static_cast<int>(signed_copy.size())) {
        std::memcpy(signed_copy.data(), frame, static_cast<std::size_t>(frame_size));
        gpmpc::fuzz::bus_key().sign(signed_copy.data(), frame_size);
        payload = signed_copy.data();
      }
    }
    const std::int64_t latest = sim.seq();
    const std::int64_t last_answered = sim.last_accepted_state_seq();
    const CommandVerdict verdict = sim.on_command(payload, payload_size, now_s);
    if (framed && payload != frame) {
      const CommandVerdict with_key = keyed.on_command(payload, payload_size, now_s);
      if (payload_size == command_size ? with_key != verdict : with_key != CommandVerdict::kUnauthenticated)
        __builtin_trap();
    }
    if (verdict == CommandVerdict::kAccepted) {
      gpmpc::arm_command_t command;
      if (command.decode(payload, 0, payload_size) < 0) __builtin_trap();
      if (command.num_joints != sim.num_joints()) __builtin_trap();
      for (int j = 0; j < sim.num_joints(); ++j)
        if (!std::isfinite(command.tau[j])) __builtin_trap();
      if (command.state_seq > latest || command.state_seq <= last_answered ||
          command.state_seq <= latest - settings.recent_states)
        __builtin_trap();
      if (command.state_session_id != gpmpc::fuzz::kArmSession || command.session_id == 0) __builtin_trap();
      if ((command.flags & gpmpc::arm_command_t::FLAG_RELEASE_LEASE) != 0) __builtin_trap();
    }
    if (settings.mode == SimMode::kLockstep) {
      now_s += settings.control_period_s;
      sim.lockstep_step(now_s);
      keyed.lockstep_step(now_s);
    } else {
      for (int i = 0; i < sim.substeps_per_period(); ++i) {
        now_s += sim.substep_s();
        sim.realtime_substep(now_s);
        keyed.realtime_substep(now_s);
      }
    }
    // The keyed simulator was given what the keyless one was, signed: the same arm.
    if (framed && (keyed.seq() != sim.seq() || keyed.holding() != sim.holding())) __builtin_trap();
  });
  return 0;
}
