// Authentication of the encoded messages of lcmtypes/ under a shared bus
// key, with libsodium's crypto_auth (HMAC-SHA-512-256). Every message type
// ends in `byte mac[32]`: the MAC of the encoded bytes before it. A receiver
// checks the size and the MAC before it decodes anything, so a forged
// message costs one MAC and is dropped. Without a key (a trusted bus) the
// MAC is all zero and nothing is checked. docs/threat-model.md says what
// this protects against and what it does not.
#pragma once

#include <array>
#include <cstdint>

namespace gpmpc::protocol {

inline constexpr int kMacBytes = 32;  // crypto_auth_BYTES
inline constexpr int kKeyBytes = 32;  // crypto_auth_KEYBYTES
using MessageKey = std::array<std::uint8_t, kKeyBytes>;

class MessageAuthenticator {
 public:
  // No key: sign() leaves the MAC zero, verify() accepts everything.
  MessageAuthenticator() noexcept = default;
  explicit MessageAuthenticator(const MessageKey& key);
  MessageAuthenticator(const MessageAuthenticator& other) noexcept = default;
  MessageAuthenticator& operator=(const MessageAuthenticator& other) noexcept = default;
  ~MessageAuthenticator();  // wipes the key

  bool has_key() const noexcept { return has_key_; }

  // An encoded message of `size` bytes whose last kMacBytes are its mac
  // field: writes the MAC of the bytes before it there (zeros without a
  // key). Allocation-free.
  void sign(std::uint8_t* message, int size) const noexcept;

  // Whether the message's last kMacBytes are the MAC of the bytes before
  // them (in constant time); true without a key. Allocation-free.
  bool verify(const void* message, int size) const noexcept;

 private:
  MessageKey key_{};
  bool has_key_ = false;
};

// A fresh session id: random, positive (so never 0, which means "none").
std::int64_t new_session_id();

// A fresh random key, for a new key file.
MessageKey new_message_key();

}  // namespace gpmpc::protocol
