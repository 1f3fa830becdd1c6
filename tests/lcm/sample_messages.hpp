// One message of each gpmpc LCM type with every field set to a distinct,
// non-default value, so that a field lost or swapped in transit shows up.
#pragma once

#include <cstdint>
#include <vector>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>
#include <gpmpc/skill_command_t.hpp>

namespace gpmpc::test {

// The channel each type travels on (lcmtypes/README.md).
inline constexpr const char* kArmStateChannel = "ARM_STATE";
inline constexpr const char* kArmCommandChannel = "ARM_COMMAND";
inline constexpr const char* kControllerStatusChannel = "CONTROLLER_STATUS";
inline constexpr const char* kSkillCommandChannel = "SKILL_COMMAND";

inline gpmpc::arm_state_t sample_arm_state() {
  gpmpc::arm_state_t m{};
  m.utime = 1'700'000'000'123'456;
  m.seq = 41;
  m.num_joints = 4;
  for (int j = 0; j < 8; ++j) {
    const bool live = j < m.num_joints;
    // The product first, on its own: a compiler that fuses a * b - c into
    // one rounding (clang's default contraction with FMA) would give other
    // bits than the checks' own arithmetic.
    const double position = live ? 0.1 * (j + 1) : 0.0;
    m.q[j] = live ? position - 0.25 : 0.0;
    m.qd[j] = live ? -0.5 * (j + 1) : 0.0;
    m.tau_measured[j] = live ? 3.0 + j : 0.0;
  }
  m.flags = gpmpc::arm_state_t::FLAG_TORQUE_SATURATED | gpmpc::arm_state_t::FLAG_LOCK_STEP;
  m.session_id = 0x1234'5678'9abc;
  m.lease_session_id = 0x2345'6789'abcd;
  return m;
}

inline gpmpc::arm_command_t sample_arm_command() {
  gpmpc::arm_command_t m{};
  m.utime = 1'700'000'000'125'000;
  m.seq = 40;
  m.state_seq = 41;
  m.state_utime = 1'700'000'000'123'456;
  m.num_joints = 4;
  for (int j = 0; j < 8; ++j) {
    m.tau[j] = j < m.num_joints ? -12.5 + 2.0 * j : 0.0;
  }
  m.mode = gpmpc::controller_status_t::MODE_RUNNING_SKILL;
  m.flags = gpmpc::arm_command_t::FLAG_TORQUE_CLIPPED;
  m.session_id = 0x2345'6789'abcd;
  m.state_session_id = 0x1234'5678'9abc;
  return m;
}

inline gpmpc::controller_status_t sample_controller_status() {
  gpmpc::controller_status_t m{};
  m.utime = 1'700'000'000'126'000;
  m.seq = 39;
  m.state_seq = 41;
  m.state_utime = 1'700'000'000'123'456;
  m.mode = gpmpc::controller_status_t::MODE_SAFE_HOLD;
  m.qp_status = gpmpc::controller_status_t::QP_ITERATION_LIMIT;
  m.qp_iterations = 17;
  m.active_set_size = 5;
  m.flags = gpmpc::controller_status_t::FLAG_FALLBACK | gpmpc::controller_status_t::FLAG_REALTIME;
  m.step_count = 123'456;
  m.step_time_us = 812.5;
  m.compute_window_steps = 1000;
  m.step_time_p50_us = 640.25;
  m.step_time_p99_us = 1210.75;
  m.step_time_max_us = 2933.0;
  m.deadline_misses = 3;
  for (int i = 0; i < 8; ++i) {
    m.rejected[i] = i == 7 ? 0 : 100 + i;
  }
  m.num_tracked = 3;
  for (int i = 0; i < 8; ++i) {
    const bool live = i < m.num_tracked;
    m.tracking_error[i] = live ? 0.001 * (i + 1) : 0.0;
    const double offset = live ? 0.1 * i : 0.0;  // on its own, as q above
    m.gp_mean[i] = live ? 0.4 - offset : 0.0;
    m.gp_std[i] = live ? 0.02 * (i + 1) : 0.0;
  }
  m.skill_time_s = 2.75;
  m.session_id = 0x2345'6789'abcd;
  m.active_skill = "reach-left";  // within std::string's short-string buffer: decoding it allocates nothing
  m.skill_progress = 0.6875;
  m.loaded_skills = 2;
  m.request_id = 1'700'000'000'120'000;
  m.request_result = gpmpc::controller_status_t::REQUEST_UNKNOWN_SKILL;
  m.requests_refused = 4;
  m.skill_switches = 6;
  for (int i = 0; i < 6; ++i) m.adaptive[i] = 1000 + 10 * i;  // 6 and 7 reserved, zero
  m.adaptive[6] = m.adaptive[7] = 0;
  return m;
}

inline gpmpc::skill_command_t sample_skill_command() {
  gpmpc::skill_command_t m{};
  m.utime = 1'700'000'000'119'000;
  m.seq = 5;
  m.request_id = 1'700'000'000'120'000;
  m.action = gpmpc::skill_command_t::ACTION_LOAD;
  m.skill = "reach-right";
  m.path = "/var/lib/gpmpc/skills/reach-right.gpskill";
  return m;
}

// Encodes into a buffer of exactly the encoded size (setup code: allocates).
template <class Message>
std::vector<std::uint8_t> encode_to_bytes(const Message& m) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(m.getEncodedSize()));
  const int written = m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  if (written != static_cast<int>(bytes.size())) {
    bytes.clear();
  }
  return bytes;
}

}  // namespace gpmpc::test
