// The bus key of the message targets' authenticated framing: fixed, so that
// a finding replays.
#pragma once

#include <cstddef>
#include <cstdint>

#include "gpmpc/lcm/message_auth.hpp"

namespace gpmpc::fuzz {

inline const protocol::MessageAuthenticator& bus_key() {
  static const protocol::MessageAuthenticator key = [] {
    protocol::MessageKey k{};
    for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<std::uint8_t>(0x5a ^ i);
    return protocol::MessageAuthenticator(k);
  }();
  return key;
}

}  // namespace gpmpc::fuzz
