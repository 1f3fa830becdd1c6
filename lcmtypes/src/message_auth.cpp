#include "gpmpc/lcm/message_auth.hpp"

#include <sodium.h>

#include <stdexcept>

namespace gpmpc::protocol {
namespace {

static_assert(kMacBytes == crypto_auth_BYTES, "the mac field's size is crypto_auth's");
static_assert(kKeyBytes == crypto_auth_KEYBYTES, "the key's size is crypto_auth's");

void initialise_sodium() {
  // Idempotent and thread-safe; needed before randombytes and crypto_auth.
  if (sodium_init() < 0) throw std::runtime_error("libsodium cannot be initialised");
}

}  // namespace

MessageAuthenticator::MessageAuthenticator(const MessageKey& key) : key_(key), has_key_(true) { initialise_sodium(); }

MessageAuthenticator::~MessageAuthenticator() { sodium_memzero(key_.data(), key_.size()); }

void MessageAuthenticator::sign(std::uint8_t* message, int size) const noexcept {
  if (message == nullptr || size < kMacBytes) return;
  std::uint8_t* mac = message + size - kMacBytes;
  if (!has_key_) {
    sodium_memzero(mac, kMacBytes);
    return;
  }
  crypto_auth(mac, message, static_cast<unsigned long long>(size - kMacBytes), key_.data());
}

bool MessageAuthenticator::verify(const void* message, int size) const noexcept {
  if (!has_key_) return true;
  if (message == nullptr || size < kMacBytes) return false;
  const auto* bytes = static_cast<const std::uint8_t*>(message);
  return crypto_auth_verify(bytes + size - kMacBytes, bytes, static_cast<unsigned long long>(size - kMacBytes),
                            key_.data()) == 0;
}

std::int64_t new_session_id() {
  initialise_sodium();
  std::uint64_t bits = 0;
  while ((bits & 0x7fffffffffffffffULL) == 0) randombytes_buf(&bits, sizeof bits);
  return static_cast<std::int64_t>(bits & 0x7fffffffffffffffULL);
}

MessageKey new_message_key() {
  initialise_sodium();
  MessageKey key{};
  crypto_auth_keygen(key.data());
  return key;
}

}  // namespace gpmpc::protocol
