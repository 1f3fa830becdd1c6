// gpmpc-fuzz-arm-state: raw ARM_STATE payloads through the daemon's
// StateValidator, the check every received state passes before it reaches
// the controller. The input is a sequence of payloads (payload_frames.hpp);
// an empty one stands for the watchdog declaring the sender lost (rearm()).
// Beyond crashes and undefined behaviour, the target traps on any accepted
// state that breaks a promise of state_validator.hpp. The authenticated
// framing is fuzzed beside it: each payload as it is (a garbage MAC) must
// never pass a validator with a bus key, and each payload signed with the
// key (a valid MAC, garbage inside) must get the verdict a keyless
// validator gives the same bytes.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <gpmpc/arm_state_t.hpp>

#include <array>
#include <cstring>

#include "gpmpc/daemon/state_validator.hpp"
#include "bus_key.hpp"
#include "gpmpc/lcm/message_auth.hpp"
#include "payload_frames.hpp"

namespace {

using gpmpc::daemon::StateLimits;
using gpmpc::daemon::StateValidator;
using gpmpc::daemon::StateVerdict;

// The WAM's joint count: the seeds are the 4-joint sample states.
StateLimits fuzz_limits() {
  StateLimits limits;
  limits.num_joints = 4;
  return limits;
}

void check_accepted(const gpmpc::arm_state_t& state, const StateLimits& limits, bool had_baseline,
                    std::int64_t previous_seq) {
  if (state.num_joints != limits.num_joints) __builtin_trap();
  for (int j = 0; j < 8; ++j) {
    if (!std::isfinite(state.q[j]) || !std::isfinite(state.qd[j]) || !std::isfinite(state.tau_measured[j]))
      __builtin_trap();
    if (std::fabs(state.q[j]) > limits.max_abs_position_rad) __builtin_trap();
    if (std::fabs(state.qd[j]) > limits.max_abs_velocity_radps) __builtin_trap();
  }
  // Within a session, an accepted state is always newer.
  if (had_baseline && state.seq <= previous_seq) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const StateLimits limits = fuzz_limits();
  StateValidator validator(limits);
  StateValidator keyed_unsigned(limits, gpmpc::fuzz::bus_key()), keyed_signed(limits, gpmpc::fuzz::bus_key()),
      keyless_signed(limits);
  gpmpc::arm_state_t state{}, signed_state{};
  std::array<std::uint8_t, StateValidator::kMaxPayloadBytes> copy{};
  std::int64_t receive_ns = 0;
  gpmpc::fuzz::for_each_frame(data, size, [&](const std::uint8_t* payload, int payload_size) {
    if (payload_size == 0) {
      validator.rearm();
      keyed_unsigned.rearm();
      keyed_signed.rearm();
      keyless_signed.rearm();
      return;
    }
    // Its MAC is whatever the input holds: nothing gets through.
    if (keyed_unsigned.check(payload, payload_size, state, receive_ns + 10'000'000) != StateVerdict::kRejected)
      __builtin_trap();
    if (payload_size >= gpmpc::protocol::kMacBytes && payload_size <= static_cast<int>(copy.size())) {
      std::memcpy(copy.data(), payload, static_cast<std::size_t>(payload_size));
      gpmpc::fuzz::bus_key().sign(copy.data(), payload_size);
      const StateVerdict with_key =
          keyed_signed.check(copy.data(), payload_size, signed_state, receive_ns + 10'000'000);
      const StateVerdict without = keyless_signed.check(copy.data(), payload_size, state, receive_ns + 10'000'000);
      const bool right_size = payload_size == signed_state.getEncodedSize();
      if (right_size ? with_key != without : with_key != StateVerdict::kRejected) __builtin_trap();
      if (with_key == StateVerdict::kAccepted) check_accepted(signed_state, limits, false, 0);
    }
    const bool had_baseline = validator.has_accepted();
    const std::int64_t previous_seq = validator.last_seq();
    // Each frame 10 ms after the last, as states come at 100 Hz.
    receive_ns += 10'000'000;
    if (validator.check(payload, payload_size, state, receive_ns) == StateVerdict::kAccepted)
      check_accepted(state, limits, had_baseline, previous_seq);
  });
  return 0;
}
