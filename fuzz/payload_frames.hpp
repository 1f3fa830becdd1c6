// The fuzz input of the message targets: a sequence of frames, each a
// 2-byte little-endian length and that many payload bytes (the last frame
// takes what is left when the input ends early). A sequence, rather than one
// payload, lets the fuzzer reach the checks that compare a message with the
// ones before it (seq order, re-publishes, time jumps).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace gpmpc::fuzz {

// The sessions the message seeds carry: the command target's simulator
// runs as kArmSession, so that a seed's commands answer it.
inline constexpr std::int64_t kArmSession = 0x5eed;
inline constexpr std::int64_t kControllerSession = 0xc0de;

// Calls on_payload(data, size) for every frame of the input, in order.
template <typename OnPayload>
void for_each_frame(const std::uint8_t* data, std::size_t size, OnPayload&& on_payload) {
  std::size_t at = 0;
  while (size - at >= 2) {
    std::size_t length = static_cast<std::size_t>(data[at]) | (static_cast<std::size_t>(data[at + 1]) << 8);
    at += 2;
    if (length > size - at) length = size - at;
    on_payload(data + at, static_cast<int>(length));
    at += length;
  }
}

// The inverse, for the seed generator.
inline void append_frame(std::vector<std::uint8_t>& out, const std::uint8_t* payload, std::size_t size) {
  out.push_back(static_cast<std::uint8_t>(size & 0xff));
  out.push_back(static_cast<std::uint8_t>((size >> 8) & 0xff));
  out.insert(out.end(), payload, payload + size);
}

}  // namespace gpmpc::fuzz
