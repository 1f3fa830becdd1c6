// One LCM payload of the project's types, decoded into a flat list of named
// fields in the order of its .lcm file, for gpmpc-lcm-echo to print as
// text, JSON or CSV. The type is recognised by the payload's first 8 bytes,
// LCM's fingerprint (lcmtypes/README.md, "Fingerprints"): the channel name
// plays no part, so a message on an unexpected channel is still decoded.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "gpmpc/lcm/message_auth.hpp"

namespace gpmpc::tools {

// One field of a message. Scalars are arrays of one entry (array == false).
struct Field {
  enum class Kind { kInteger, kReal, kText, kMac };

  std::string name;
  Kind kind = Kind::kInteger;
  bool array = false;
  std::vector<std::int64_t> integers;                   // kInteger: every entry of the array
  std::vector<double> reals;                            // kReal: every entry of the array
  std::string text;                                     // kText
  std::array<std::uint8_t, protocol::kMacBytes> mac{};  // kMac

  // Entries that mean something: an array sized by a count field
  // (num_joints, num_tracked) has that many, clamped to its capacity; any
  // other field has all of its entries.
  std::size_t live_entries = 1;
  // The field that sizes it ("num_joints"), or empty.
  std::string count_field;

  std::size_t size() const { return kind == Kind::kReal ? reals.size() : kind == Kind::kInteger ? integers.size() : 1; }
};

struct DecodedMessage {
  enum class Outcome {
    kDecoded,       // a project type, decoded: fields is set
    kUnknownType,   // no project type has this fingerprint (or it is shorter than one)
    kDecodeFailed,  // a project type's fingerprint, but the payload does not decode: error says why
  };

  Outcome outcome = Outcome::kUnknownType;
  std::string type;  // "arm_state_t"; empty for kUnknownType
  std::vector<Field> fields;
  std::string error;
  std::uint64_t fingerprint = 0;  // the payload's first 8 bytes (0 if it is shorter)

  bool mac_is_zero() const;
};

// The project's type names, in the order of lcmtypes/CMakeLists.txt.
const std::vector<std::string>& gpmpc_type_names();

// Decodes `size` bytes. Never throws for any content.
DecodedMessage decode_gpmpc_message(const void* data, int size);

}  // namespace gpmpc::tools
