#include "message_format.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

namespace gpmpc::tools {
namespace {

std::string hex_bytes(const std::array<std::uint8_t, protocol::kMacBytes>& bytes) {
  static const char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * bytes.size());
  for (const std::uint8_t b : bytes) {
    out += kDigits[b >> 4];
    out += kDigits[b & 15];
  }
  return out;
}

std::string hex_fingerprint(std::uint64_t fingerprint) {
  char buffer[24];
  std::snprintf(buffer, sizeof buffer, "0x%016llx", static_cast<unsigned long long>(fingerprint));
  return buffer;
}

// A string on one text line: quoted, with quotes, backslashes and control
// or non-ASCII bytes escaped.
std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (byte < 0x20 || byte >= 0x7f) {
      char buffer[8];
      std::snprintf(buffer, sizeof buffer, "\\x%02x", byte);
      out += buffer;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// A CSV cell, quoted only when it must be (RFC 4180).
std::string csv_cell(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string entry_text(const Field& f, std::size_t i) {
  return f.kind == Field::Kind::kReal ? format_real(f.reals[i]) : std::to_string(f.integers[i]);
}

nlohmann::ordered_json json_real(double value) {
  if (std::isfinite(value)) return value;
  return format_real(value);
}

nlohmann::ordered_json json_entry(const Field& f, std::size_t i) {
  if (f.kind == Field::Kind::kReal) return json_real(f.reals[i]);
  return f.integers[i];
}

nlohmann::ordered_json json_header(const Arrival& arrival) {
  nlohmann::ordered_json j;
  j["channel"] = arrival.channel;
  if (arrival.event) j["event"] = *arrival.event;
  j["receive_utime"] = arrival.receive_utime;
  return j;
}

std::string dump(const nlohmann::ordered_json& j) {
  // Strings that are not UTF-8 are written with U+FFFD in place of the bad
  // bytes rather than failing the line (the text form escapes them).
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

}  // namespace

std::string format_real(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

std::string text_line(const Arrival& arrival, const DecodedMessage& message) {
  switch (message.outcome) {
    case DecodedMessage::Outcome::kUnknownType:
      return arrival.channel + ": " + std::to_string(arrival.size) + " bytes, not a gpmpc type (" +
             (message.fingerprint == 0 && arrival.size < 8 ? message.error
                                                           : "fingerprint " + hex_fingerprint(message.fingerprint)) +
             ")";
    case DecodedMessage::Outcome::kDecodeFailed: return arrival.channel + " " + message.type + ": " + message.error;
    case DecodedMessage::Outcome::kDecoded: break;
  }
  std::string line = arrival.channel + " " + message.type;
  for (const Field& f : message.fields) {
    line += ' ';
    line += f.name;
    line += '=';
    switch (f.kind) {
      case Field::Kind::kText: line += quoted(f.text); break;
      case Field::Kind::kMac: line += message.mac_is_zero() ? "<zero>" : "<set>"; break;
      case Field::Kind::kInteger:
      case Field::Kind::kReal:
        if (!f.array) {
          line += entry_text(f, 0);
          break;
        }
        line += '[';
        for (std::size_t i = 0; i < f.live_entries; ++i) {
          if (i > 0) line += ',';
          line += entry_text(f, i);
        }
        line += ']';
        break;
    }
  }
  if (arrival.mac_verified) line += *arrival.mac_verified ? " mac_verified=yes" : " mac_verified=no";
  return line;
}

std::string json_line(const Arrival& arrival, const DecodedMessage& message) {
  nlohmann::ordered_json j = json_header(arrival);
  j["size"] = arrival.size;
  if (message.outcome != DecodedMessage::Outcome::kDecoded) {
    j["type"] = message.type.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(message.type);
    if (arrival.size >= 8) j["fingerprint"] = hex_fingerprint(message.fingerprint);
    j["error"] =
        message.outcome == DecodedMessage::Outcome::kUnknownType ? "not a gpmpc type: " + message.error : message.error;
    return dump(j);
  }
  j["type"] = message.type;
  for (const Field& f : message.fields) {
    switch (f.kind) {
      case Field::Kind::kText: j[f.name] = f.text; break;
      case Field::Kind::kMac: j[f.name] = hex_bytes(f.mac); break;
      case Field::Kind::kInteger:
      case Field::Kind::kReal:
        if (!f.array) {
          j[f.name] = json_entry(f, 0);
          break;
        }
        j[f.name] = nlohmann::ordered_json::array();
        for (std::size_t i = 0; i < f.size(); ++i) j[f.name].push_back(json_entry(f, i));
        break;
    }
  }
  if (arrival.mac_verified) j["mac_verified"] = *arrival.mac_verified;
  return dump(j);
}

CsvLayout::CsvLayout(const DecodedMessage& first, bool with_mac_verified)
    : type_(first.type), with_mac_verified_(with_mac_verified) {
  for (const Field& f : first.fields) {
    names_.push_back(f.name);
    is_array_.push_back(f.array);
    array_columns_.push_back(f.array ? f.live_entries : 1);
  }
}

std::string CsvLayout::header() const {
  std::string line = "event,receive_utime";
  for (std::size_t k = 0; k < names_.size(); ++k) {
    if (!is_array_[k]) {
      line += ',' + names_[k];
      continue;
    }
    for (std::size_t i = 0; i < array_columns_[k]; ++i) line += ',' + names_[k] + '_' + std::to_string(i);
  }
  if (with_mac_verified_) line += ",mac_verified";
  return line;
}

std::string CsvLayout::row(const Arrival& arrival, const DecodedMessage& message, std::string& problem) const {
  problem.clear();
  std::string line = std::to_string(arrival.event.value_or(-1)) + ',' + std::to_string(arrival.receive_utime);
  for (std::size_t k = 0; k < message.fields.size() && k < names_.size(); ++k) {
    const Field& f = message.fields[k];
    if (f.kind == Field::Kind::kText) {
      line += ',' + csv_cell(f.text);
    } else if (f.kind == Field::Kind::kMac) {
      line += ',' + hex_bytes(f.mac);
    } else if (!f.array) {
      line += ',' + entry_text(f, 0);
    } else {
      if (f.live_entries > array_columns_[k]) {
        problem = f.count_field + " is " + std::to_string(f.live_entries) + ", but the first message's gave " + f.name +
                  " only " + std::to_string(array_columns_[k]) + " columns";
        return {};
      }
      for (std::size_t i = 0; i < array_columns_[k]; ++i) line += ',' + entry_text(f, i);
    }
  }
  if (with_mac_verified_) line += arrival.mac_verified.value_or(false) ? ",yes" : ",no";
  return line;
}

}  // namespace gpmpc::tools
