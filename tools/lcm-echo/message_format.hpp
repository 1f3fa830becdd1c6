// How gpmpc-lcm-echo writes a decoded message (message_fields.hpp):
//   text  one line, "CHANNEL type field=value ...": arrays as [a,b,...]
//         trimmed to their live entries (num_joints, num_tracked), strings
//         quoted, the MAC as mac=<zero> or mac=<set>;
//   JSON  one object per line, every field and every array entry, plus
//         channel, type and receive_utime (and event, for a log);
//   CSV   one row per message of one type, arrays flattened to
//         name_0..name_{n-1} (CsvLayout fixes n from the first message).
// Reals are written in their shortest form that reads back to the same
// double; NaN and infinities as nan, inf, -inf (JSON: as those strings,
// JSON having no such numbers). The MAC in JSON and CSV: 64 hex digits.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "message_fields.hpp"

namespace gpmpc::tools {

// Where and when a message arrived, and whether its MAC verified (when a
// key was given).
struct Arrival {
  std::string channel;
  std::int64_t receive_utime = 0;     // LCM's receive time (a log's event timestamp), us
  std::optional<std::int64_t> event;  // the log's event number
  std::optional<bool> mac_verified;   // only with a key
  int size = 0;                       // payload bytes
};

std::string format_real(double value);

std::string text_line(const Arrival& arrival, const DecodedMessage& message);
std::string json_line(const Arrival& arrival, const DecodedMessage& message);

// The columns of a CSV of one message type, fixed by its first message.
class CsvLayout {
 public:
  CsvLayout(const DecodedMessage& first, bool with_mac_verified);

  const std::string& type() const { return type_; }
  std::string header() const;
  // The row of a message of the same type; empty with `problem` set when
  // the message does not fit the columns (its count field is larger than
  // the first message's: entries would be lost).
  std::string row(const Arrival& arrival, const DecodedMessage& message, std::string& problem) const;

 private:
  std::string type_;
  std::vector<std::string> names_;          // field names, .lcm order
  std::vector<std::size_t> array_columns_;  // entries written per field (1 for scalars)
  std::vector<bool> is_array_;
  bool with_mac_verified_;
};

}  // namespace gpmpc::tools
