// Decoding a received payload without trusting its string lengths.
//
// lcm-gen 1.3.1's C++ decode of a `string` field reads the 32-bit length L
// and assigns L - 1 bytes before it checks L >= 1: a length of 0 or below
// throws std::length_error, and L = INT32_MIN overflows `int` (undefined
// behaviour). checked_decode() reads every string length of the message
// itself first and refuses a malformed one, so the generated decode never
// sees it. Every receiver of a type with strings decodes through here.
#pragma once

#include <cstdint>

#include <gpmpc/controller_status_t.hpp>
#include <gpmpc/skill_command_t.hpp>

namespace gpmpc::protocol {

// Byte offset of the first string's length in each type's encoding: the
// 8-byte fingerprint plus the fixed-size fields before it (tests/lcm checks
// both against encoded messages, so a change of the .lcm file that moves
// them fails there).
// skill_command_t: utime, seq, request_id (int64), action (int32); then
// skill and path, back to back.
inline constexpr int kSkillCommandFirstStringOffset = 8 + 3 * 8 + 4;
inline constexpr int kSkillCommandStringCount = 2;
// controller_status_t: utime, seq, state_seq, state_utime; mode, qp_status,
// qp_iterations, active_set_size, flags; step_count, step_time_us;
// compute_window_steps; step_time p50, p99, max; deadline_misses;
// rejected[12]; num_tracked (int8); tracking_error, gp_mean, gp_std [8];
// skill_time_s, session_id; then active_skill.
inline constexpr int kControllerStatusFirstStringOffset =
    8 + 4 * 8 + 5 * 4 + 2 * 8 + 4 + 3 * 8 + 8 + 12 * 8 + 1 + 3 * 8 * 8 + 2 * 8;
inline constexpr int kControllerStatusStringCount = 1;

// True if `count` strings start at `offset` of the `size` bytes and each
// length L is at least 1 (its terminating zero) and fits in what follows.
// A payload too short to hold them is not well formed either.
inline bool strings_well_formed(const void* data, int size, int offset, int count) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (int i = 0; i < count; ++i) {
    if (offset < 0 || size - offset < 4) return false;
    // LCM writes it big-endian; built unsigned so no shift overflows.
    const std::uint32_t raw = (std::uint32_t{bytes[offset]} << 24) | (std::uint32_t{bytes[offset + 1]} << 16) |
                              (std::uint32_t{bytes[offset + 2]} << 8) | std::uint32_t{bytes[offset + 3]};
    offset += 4;
    if (raw < 1 || raw > 0x7fffffffU || raw > static_cast<std::uint32_t>(size - offset)) return false;
    offset += static_cast<int>(raw);
  }
  return true;
}

inline bool strings_well_formed(const skill_command_t&, const void* data, int size) {
  return strings_well_formed(data, size, kSkillCommandFirstStringOffset, kSkillCommandStringCount);
}
inline bool strings_well_formed(const controller_status_t&, const void* data, int size) {
  return strings_well_formed(data, size, kControllerStatusFirstStringOffset, kControllerStatusStringCount);
}
// Types without strings (arm_state_t, arm_command_t): nothing to check.
template <class Message>
bool strings_well_formed(const Message&, const void*, int) {
  return true;
}

// decode()'s result (bytes read, or negative), or -1 without calling it
// when a string length is malformed. Only a message with the payload's
// fingerprint has its strings checked: another type's bytes fail decode()
// on the fingerprint.
template <class Message>
int checked_decode(Message& message, const void* data, int size) {
  if (data == nullptr || size < 8) return -1;
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::uint64_t fingerprint = 0;
  for (int i = 0; i < 8; ++i) fingerprint = (fingerprint << 8) | bytes[i];
  if (fingerprint != static_cast<std::uint64_t>(Message::getHash())) return -1;
  if (!strings_well_formed(message, data, size)) return -1;
  return message.decode(data, 0, size);
}

}  // namespace gpmpc::protocol
