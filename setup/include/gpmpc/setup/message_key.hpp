// The bus key's file: 64 hexadecimal digits (32 bytes), one line, readable
// by its owner only. gpmpc-keygen writes one; the daemon and the simulator
// read it at start-up ([run] key_file, --key-file). docs/threat-model.md
// describes the key's life.
#pragma once

#include <string>

#include "gpmpc/lcm/message_auth.hpp"

namespace gpmpc::setup {

// Reads the key; throws ConfigError naming the file and the problem (not
// found, not a regular file, readable or writable by group or others, not
// 64 hex digits). The message never shows the file's content.
protocol::MessageKey read_message_key(const std::string& path);

// The authenticator for a key file: keyless (a trusted bus) when path is
// empty. Throws as read_message_key.
protocol::MessageAuthenticator bus_authenticator(const std::string& path);

// Writes a fresh random key to a new file with mode 0600; throws
// ConfigError if the file exists or cannot be written (nothing is
// overwritten).
void write_new_message_key(const std::string& path);

}  // namespace gpmpc::setup
