// What the messages of lcmtypes/ fix for every program that speaks them:
// the capacity of their per-joint and per-output arrays, and the default
// channel names ([run] in config/README.md overrides the channels). The
// generated types are checked against the capacities where both are seen
// (tests/lcm/test_lcmtypes.cpp, the daemon and the simulator).
#pragma once

namespace gpmpc::protocol {

// arm_state_t q, qd, tau_measured; arm_command_t tau.
inline constexpr int kMaxJoints = 8;
// controller_status_t tracking_error, gp_mean, gp_std.
inline constexpr int kMaxTrackedOutputs = 8;

inline constexpr const char* kStateChannel = "ARM_STATE";
inline constexpr const char* kCommandChannel = "ARM_COMMAND";
inline constexpr const char* kStatusChannel = "CONTROLLER_STATUS";
inline constexpr const char* kSkillCommandChannel = "SKILL_COMMAND";

// skill_command_t skill and controller_status_t active_skill; skill_command_t path.
inline constexpr int kMaxSkillNameBytes = 63;
inline constexpr int kMaxSkillPathBytes = 4095;

}  // namespace gpmpc::protocol
